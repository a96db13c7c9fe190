//! `rpf sim`: the dry run. The station flies the fleet file's drones as simulated
//! Crazyflies behind loopback radios, through crazyflie-lib, while a simulated Motive
//! streams their poses over NatNet on loopback: the same station code as `rpf fly`, with
//! faults to inject (docs/failsafes.md).
//!
//! `rpf sim --serve`: the simulated drones on UDP and the simulated Motive, with no
//! station, so stock cflib scripts and other clients fly them (docs/link.md).

use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context as _;
use nalgebra::Vector3;
use rpf::dryrun::{Faults, body_of};
use rpf::runtime::Poses;
use rpf_mocap::natnet::Version;
use rpf_sim::crazyflie::firmware::SimFirmware;
use rpf_sim::crazyflie::{CrazyflieConfig, SimCrazyflie};
use rpf_sim::motive::{FnScene, MotiveConfig, SceneBody, SimMotive};
use rpf_sim::udp::{self, DEFAULT_BASE_PORT};
use rpf_station::Fleet;

use crate::station_run::{self, RunArgs};
use crate::{UsageError, bounds};

/// Arguments of `rpf sim`.
#[derive(Debug, clap::Args)]
pub struct SimArgs {
    /// The fleet file.
    #[arg(default_value = "fleet.toml")]
    file: PathBuf,
    /// Serve the fleet's enabled drones as simulated Crazyflies over UDP (drone n, in file
    /// order, on 127.0.0.1 port BASE + n; cflib URI `udp://127.0.0.1:PORT`) and stream their
    /// poses from a simulated Motive, without a station.
    #[arg(long)]
    serve: bool,
    /// UDP port of the first drone.
    #[arg(long, default_value_t = DEFAULT_BASE_PORT, value_name = "BASE")]
    base_port: u16,
    /// The simulated Motive's command address (its data port is the fleet's `data_port`).
    #[arg(long, default_value = "127.0.0.1:1510")]
    motive: SocketAddr,
    /// With --serve: stop after this many seconds (default: at Ctrl-C); at most a day.
    #[arg(long, value_name = "S", value_parser = bounds::seconds())]
    duration: Option<f64>,
    /// Run the simulated drones, their radios, Motive and the station's clock this many times
    /// faster than real time: the same flight, sooner over (1 = real time). At most 20, and
    /// at most pose_stale_s / 5 ms: the machine's own delays do not shrink with the speed.
    #[arg(long, value_name = "X", default_value_t = 1.0)]
    speed: f64,
    /// Probability that a mocap frame is lost.
    #[arg(long, value_name = "P", default_value_t = 0.0, value_parser = bounds::probability())]
    mocap_loss: f64,
    /// Probability that a radio packet is lost (each try; the radio retries).
    #[arg(long, value_name = "P", default_value_t = 0.0, value_parser = bounds::probability())]
    radio_loss: f64,
    /// Hide a drone from the cameras from T0 to T1 seconds (repeatable).
    #[arg(long, value_name = "DRONE:T0-T1")]
    occlude: Vec<String>,
    /// Cut a drone's radio link at T seconds (repeatable).
    #[arg(long, value_name = "DRONE:T")]
    kill_link: Vec<String>,
    /// A gust moves a drone by DX, DY metres at T seconds (repeatable).
    #[arg(long, value_name = "DRONE:T:DX,DY", allow_hyphen_values = true)]
    gust: Vec<String>,
    /// A full battery of this drone lasts S seconds of flight (repeatable; a real one lasts
    /// about 420 s), so it runs low during the run.
    #[arg(long, value_name = "DRONE:S")]
    battery_life: Vec<String>,
    /// Make the station's task for a drone panic at T seconds (repeatable): tests that a
    /// panic is caught, reported and handled as a lost link (docs/failsafes.md).
    #[arg(long, value_name = "DRONE:T")]
    panic_task: Vec<String>,
    /// The drone's simulated firmware has no log memory free, so its telemetry (battery,
    /// supervisor) cannot start: the station must refuse it before arming (repeatable).
    #[arg(long, value_name = "DRONE")]
    no_telemetry: Vec<String>,
    /// The drone's Kalman filter never hears the external poses, so its variances never
    /// settle: the estimator gate must refuse it (repeatable).
    #[arg(long, value_name = "DRONE")]
    no_poses: Vec<String>,
    /// The drone's filter converges DX, DY metres from Motive's pose (a swapped rigid body):
    /// the estimate gate must refuse it (repeatable).
    #[arg(long, value_name = "DRONE:DX,DY", allow_hyphen_values = true)]
    estimate_bias: Vec<String>,
    /// The drone's battery boots at this state of charge, 0 to 1 (repeatable); below about
    /// 0.75 the battery gate refuses it.
    #[arg(long, value_name = "DRONE:CHARGE")]
    battery_charge: Vec<String>,
    /// The drone boots tumbled: the supervisor gate must refuse it (repeatable).
    #[arg(long, value_name = "DRONE")]
    tumbled: Vec<String>,
    /// The drone boots locked, as after an emergency stop: the supervisor gate must refuse
    /// it (repeatable).
    #[arg(long, value_name = "DRONE")]
    locked: Vec<String>,
    /// Measure the station's latency from a NatNet datagram to the CRTP packets it causes,
    /// with rings of simulated drones flying the fleet file's planner, and print p50/p99.
    #[arg(long)]
    bench: bool,
    /// Fleet sizes for --bench, 1 to 1000 each.
    #[arg(
        long,
        value_name = "N",
        value_delimiter = ',',
        default_value = "10,50",
        requires = "bench",
        value_parser = bounds::count(1, 1000)
    )]
    bench_drones: Vec<usize>,
    /// How long each --bench fleet flies, s (at most an hour).
    #[arg(long, value_name = "S", default_value_t = 10.0, requires = "bench", value_parser = bounds::f64_above(0.0, 3600.0))]
    bench_seconds: f64,
    #[command(flatten)]
    run: RunArgs,
}

/// Runs `rpf sim`.
pub fn run(args: &SimArgs) -> anyhow::Result<ExitCode> {
    let fleet = Fleet::load(&args.file).map_err(|e| UsageError(e.to_string()))?;
    if args.bench {
        return crate::sim_bench::run(&fleet, &args.bench_drones, args.bench_seconds);
    }
    if !args.serve {
        let faults = args.faults(&fleet)?;
        rpf::dryrun::check_speed(&fleet, args.speed).map_err(UsageError)?;
        let mut options = args.run.options("sim", fleet.clone(), &args.file, false)?;
        options.speed = args.speed;
        options.panic_tasks = args.panic_tasks(&fleet)?;
        // One clock for the whole world and the station: a stall of the machine stops it.
        let clock = rpf::dryrun::DryRunClock::new(args.speed);
        options.clock = clock.mocap();
        let planning = station_run::planning(&fleet)?;
        let runtime = station_run::runtime()?;
        let outcome = runtime.block_on(async {
            let (world, connectors, client) = rpf::dryrun::start(&fleet, &faults, args.speed, &clock).await?;
            let signals = station_run::signals();
            let outcome = rpf::runtime::run(
                options,
                planning,
                // Drones that position themselves fly without the simulated Motive's frames.
                if fleet.mocap.onboard() { Poses::Onboard } else { Poses::Live(Box::new(client)) },
                connectors,
                vec![],
                signals,
            )
            .await;
            drop(world);
            Ok::<_, anyhow::Error>(outcome?)
        })?;
        return args.run.report(&outcome);
    }
    let runtime =
        tokio::runtime::Builder::new_current_thread().enable_all().build().context("tokio runtime")?;
    runtime.block_on(serve(args, &fleet))
}

impl SimArgs {
    fn faults(&self, fleet: &Fleet) -> anyhow::Result<Faults> {
        let probability = |flag: &str, p: f64| {
            if (0.0..=1.0).contains(&p) {
                Ok(p)
            } else {
                Err(UsageError(format!("{flag} {p}: a probability is between 0 and 1")))
            }
        };
        let mut faults = Faults {
            mocap_loss: probability("--mocap-loss", self.mocap_loss)?,
            radio_loss: probability("--radio-loss", self.radio_loss)?,
            ..Faults::default()
        };
        for o in &self.occlude {
            let (drone, span) = split("--occlude", o, "DRONE:T0-T1")?;
            let (a, b) = span
                .split_once('-')
                .ok_or_else(|| UsageError(format!("--occlude {o}: expected DRONE:T0-T1, e.g. cf2:5-7")))?;
            let (a, b) = (seconds("--occlude", o, a)?, seconds("--occlude", o, b)?);
            if b <= a {
                return Err(UsageError(format!("--occlude {o}: T1 must come after T0")).into());
            }
            faults.occlusions.push((drone, a, b));
        }
        for k in &self.kill_link {
            let (drone, t) = split("--kill-link", k, "DRONE:T")?;
            faults.kill_links.push((drone, seconds("--kill-link", k, &t)?));
        }
        for g in &self.gust {
            let form = "DRONE:T:DX,DY, e.g. cf1:4:0.5,0";
            let mut parts = g.splitn(3, ':');
            let (Some(drone), Some(t), Some(d)) = (parts.next(), parts.next(), parts.next()) else {
                return Err(UsageError(format!("--gust {g}: expected {form}")).into());
            };
            let t = seconds("--gust", g, t)?;
            faults.gusts.push((drone.to_owned(), t, metres_xy("--gust", g, d, form)?));
        }
        for b in &self.estimate_bias {
            let form = "DRONE:DX,DY, e.g. cf1:0.5,0";
            let (drone, d) = split("--estimate-bias", b, form)?;
            faults.estimate_bias.push((drone, metres_xy("--estimate-bias", b, &d, form)?));
        }
        for c in &self.battery_charge {
            let (drone, v) = split("--battery-charge", c, "DRONE:CHARGE, e.g. cf1:0.3")?;
            let charge = bounds::probability().check(&v).map_err(|why| {
                UsageError(format!("--battery-charge {c}: {v:?} is not a charge from 0 to 1: {why}"))
            })?;
            faults.battery_charge.push((drone, charge));
        }
        faults.no_poses.clone_from(&self.no_poses);
        faults.tumbled.clone_from(&self.tumbled);
        faults.locked.clone_from(&self.locked);
        for b in &self.battery_life {
            let (drone, s) = split("--battery-life", b, "DRONE:S")?;
            let life = seconds("--battery-life", b, &s)?;
            if life <= 0.0 {
                return Err(UsageError(format!("--battery-life {b}: a battery lasts more than 0 s")).into());
            }
            faults.battery_life.push((drone, life));
        }
        faults.no_telemetry.clone_from(&self.no_telemetry);
        let enabled = |name: &str| fleet.enabled().any(|d| d.name == name);
        let named = faults
            .occlusions
            .iter()
            .map(|(d, ..)| ("--occlude", d))
            .chain(faults.kill_links.iter().map(|(d, _)| ("--kill-link", d)))
            .chain(faults.gusts.iter().map(|(d, ..)| ("--gust", d)))
            .chain(faults.battery_life.iter().map(|(d, _)| ("--battery-life", d)))
            .chain(faults.no_telemetry.iter().map(|d| ("--no-telemetry", d)))
            .chain(faults.no_poses.iter().map(|d| ("--no-poses", d)))
            .chain(faults.estimate_bias.iter().map(|(d, _)| ("--estimate-bias", d)))
            .chain(faults.battery_charge.iter().map(|(d, _)| ("--battery-charge", d)))
            .chain(faults.tumbled.iter().map(|d| ("--tumbled", d)))
            .chain(faults.locked.iter().map(|d| ("--locked", d)));
        for (flag, drone) in named {
            if !enabled(drone) {
                return Err(UsageError(format!(
                    "{flag}: no enabled drone named {drone:?} in {}",
                    self.file.display()
                ))
                .into());
            }
        }
        Ok(faults)
    }

    /// `--panic-task`: (drone index, station time) pairs.
    fn panic_tasks(&self, fleet: &Fleet) -> Result<Vec<(usize, f64)>, UsageError> {
        self.panic_task
            .iter()
            .map(|p| {
                let (drone, t) = split("--panic-task", p, "DRONE:T")?;
                let t = seconds("--panic-task", p, &t)?;
                let i = fleet.drones.iter().position(|d| d.enabled && d.name == drone).ok_or_else(|| {
                    UsageError(format!(
                        "--panic-task: no enabled drone named {drone:?} in {}",
                        self.file.display()
                    ))
                })?;
                Ok((i, t))
            })
            .collect()
    }
}

fn split(flag: &str, value: &str, form: &str) -> Result<(String, String), UsageError> {
    value
        .split_once(':')
        .map(|(d, rest)| (d.to_owned(), rest.to_owned()))
        .ok_or_else(|| UsageError(format!("{flag} {value}: expected {form}")))
}

/// `DX,DY` in metres in a fault flag: two finite numbers, at most 100 m each.
fn metres_xy(flag: &str, value: &str, d: &str, form: &str) -> Result<[f64; 2], UsageError> {
    let parsed: Result<Vec<f64>, _> = d.split(',').map(|v| v.trim().parse::<f64>()).collect();
    let parsed =
        parsed.map_err(|_| UsageError(format!("{flag} {value}: {d:?} is not DX,DY in metres ({form})")))?;
    let [dx, dy] = parsed[..] else {
        return Err(UsageError(format!("{flag} {value}: expected {form}")));
    };
    if !(dx.abs() <= 100.0 && dy.abs() <= 100.0) {
        return Err(UsageError(format!("{flag} {value}: DX,DY must be finite metres, at most 100 each")));
    }
    Ok([dx, dy])
}

/// A time in a fault flag: finite, from 0 to a day (`bounds::MAX_SECONDS`).
fn seconds(flag: &str, value: &str, s: &str) -> Result<f64, UsageError> {
    bounds::seconds()
        .check(s)
        .map_err(|why| UsageError(format!("{flag} {value}: {s:?} is not a number of seconds: {why}")))
}

async fn serve(args: &SimArgs, fleet: &Fleet) -> anyhow::Result<ExitCode> {
    let drones: Vec<&rpf_station::Drone> = fleet.enabled().collect();
    if drones.is_empty() {
        return Err(UsageError(format!("{}: no enabled [[drone]] to serve", args.file.display())).into());
    }
    let firmware: Vec<SimFirmware> = drones
        .iter()
        .map(|d| {
            let at = Vector3::new(d.start.x, d.start.y, 0.0);
            // Served drones position themselves too (a simulated deck), so a station may fly
            // them on the simulated Motive's poses or on their own estimates (`source`).
            let config = CrazyflieConfig { onboard_positioning: true, ..CrazyflieConfig::default() };
            SimFirmware::new(SimCrazyflie::new(config, at), d.uri.radio_id().unwrap_or(0))
        })
        .collect();
    let server = Arc::new(udp::serve(firmware, args.base_port).await.context("serving the drones over UDP")?);

    let bodies: Vec<(i32, String)> = drones.iter().enumerate().map(|(i, d)| body_of(i, d)).collect();
    // A fleet that positions itself is served without a Motive: nothing streams NatNet.
    let motive = if fleet.mocap.onboard() {
        println!("no simulated Motive: the fleet positions itself ([mocap] source = \"onboard\")");
        None
    } else {
        Some(serve_motive(args, fleet, &server, &bodies).await?)
    };
    for ((drone, addr), (id, name)) in drones.iter().zip(server.addresses()).zip(&bodies) {
        println!(
            "{:<8} udp://{addr}  rigid body {name} ({id})  at ({:.2}, {:.2})",
            drone.name, drone.start.x, drone.start.y
        );
    }
    match args.duration {
        Some(s) => {
            let d = Duration::try_from_secs_f64(s)
                .map_err(|_| UsageError("--duration must be a non-negative number of seconds".into()))?;
            tokio::select! { () = tokio::time::sleep(d) => {}, r = tokio::signal::ctrl_c() => r.context("waiting for Ctrl-C")? }
        }
        None => tokio::signal::ctrl_c().await.context("waiting for Ctrl-C")?,
    }
    drop(motive);
    Ok(ExitCode::SUCCESS)
}

/// The simulated Motive streaming the served drones' bodies, on `args.motive`.
async fn serve_motive(
    args: &SimArgs,
    fleet: &Fleet,
    server: &Arc<udp::UdpServer>,
    bodies: &[(i32, String)],
) -> anyhow::Result<SimMotive> {
    let scene_server = Arc::clone(server);
    let scene_bodies = bodies.to_vec();
    let scene = FnScene(move |_t: Duration, out: &mut Vec<SceneBody>| {
        for (n, (id, name)) in scene_bodies.iter().enumerate() {
            if let Some(p) = scene_server.with_drone(n, |f| f.drone().position()) {
                out.push(SceneBody::at(*id, name.clone(), [p.x as f32, p.y as f32, p.z as f32]));
            }
        }
    });
    let rate_hz = fleet.mocap.motive_rate_hz();
    let mut config = MotiveConfig::new(Version::V4_1, rate_hz, rpf::runtime::mode(fleet));
    config.data_port = fleet.mocap.data_port;
    config.multicast_group = fleet.mocap.multicast_group;
    config.up_axis = rpf::runtime::up_axis(fleet);
    let motive = SimMotive::spawn(config, scene, args.motive).await.map_err(|e| match e {
        rpf_mocap::Error::Config(why) => anyhow::Error::new(UsageError(why)),
        other => {
            anyhow::Error::new(other).context(format!("starting the simulated Motive on {}", args.motive))
        }
    })?;
    println!("simulated Motive on {} (NatNet 4.1, {rate_hz} Hz)", motive.command_addr());
    Ok(motive)
}
