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
use rpf::dryrun::{Faults, body_of};
use rpf::runtime::Poses;
use rpf_fleet::Fleet;
use rpf_mocap::natnet::Version;
use rpf_sim::dryrun::fault_spec::{self, FaultSpecError, FaultSpecs};
use rpf_sim::motive::{MotiveConfig, SimMotive};
use rpf_sim::standalone_lab;
use rpf_sim::udp::{self, DEFAULT_BASE_PORT};

use rpf::runtime::outln;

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
    /// Simulated seconds per wall second (0.01 to 1000), or `max`: as fast as the machine
    /// goes. The dry run runs in simulated time, so every speed flies the same flight, event
    /// for event (1 = real time, for watching it live).
    #[arg(long, value_name = "X|max", default_value = "1", value_parser = bounds::pace)]
    speed: rpf::runtime::DryRunSpeed,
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
    /// Pause a drone's link (without DRONE, every drone's) at T seconds for S seconds:
    /// nothing gets through either way while the firmware flies on (repeatable). With
    /// --serve, T counts from the start of serving.
    #[arg(long, value_name = "[DRONE:]T:S")]
    link_pause: Vec<String>,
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
    /// Stall the station loop at T seconds for S seconds (repeatable), as a write that blocks
    /// would: tests the loop's tick watch (docs/failsafes.md, "The station loop stalls").
    #[arg(long, value_name = "T:S", value_parser = fault_spec::stall_loop)]
    stall_loop: Vec<(f64, f64)>,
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
    /// The firmware the simulated drones run (with --serve too): 2023.11, 2024.10, 2025.02,
    /// 2025.09, 2025.12.1, 2026.04, 2026.08 or crazysim (the SITL build), with -brushless
    /// for an arming-required build (2.1 Brushless, Bolt); DRONE:BUILD for one drone
    /// (repeatable, later ones win). Default: 2026.08 on a Crazyflie 2.1, auto-arming.
    #[arg(long, value_name = "[DRONE:]BUILD")]
    firmware: Vec<String>,
    /// The drone boots crashed: it flies only after a crash-recovery request (repeatable).
    #[arg(long, value_name = "DRONE")]
    crashed: Vec<String>,
    /// The drone's emergency stop does nothing, by packet, param or watchdog: the station
    /// must report the stop unconfirmed (repeatable).
    #[arg(long, value_name = "DRONE")]
    ignores_estop: Vec<String>,
    /// The drone's emergency-stop packets are lost; the param stabilizer.stop still stops it
    /// (repeatable).
    #[arg(long, value_name = "DRONE")]
    ignores_estop_packets: Vec<String>,
    /// With --serve: answer no null packet, as the bare firmware (and CrazySim's 2024
    /// plugin) do. By default the server answers a lone 0xFF probe itself, as CrazySim's
    /// current plugin does, so that stock cflib's scan_interfaces() finds the drones.
    #[arg(long, requires = "serve")]
    silent_nulls: bool,
    /// With --serve: CrazySim's 2024 handshake: a client is relayed only after it sends a
    /// lone 0xF3, and a lone 0xF4 disconnects it.
    #[arg(long, requires = "serve")]
    crazysim_handshake: bool,
    /// With --serve: lose the first request of each of these kinds, as a full receive queue
    /// loses one (comma-separated: link-source, protocol, firmware-version, toc-info,
    /// toc-item, mem, log-reset, log-create, log-start, param-read, param-write,
    /// high-level, arm; or all).
    #[arg(long, value_name = "KINDS", requires = "serve", value_parser = lose_first)]
    lose_first: Option<rpf_sim::udp::loss::LoseFirst>,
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
        let mut options = args.run.options("sim", fleet.clone(), &args.file, false)?;
        options.panic_tasks = args.panic_tasks(&fleet)?;
        options.stalls = args.stall_loop.clone();
        options.simulated = Some(args.speed);
        let planning = station_run::planning(&fleet)?;
        let runtime = station_run::simulated_runtime()?;
        let outcome = runtime.block_on(async {
            // One clock for the whole world and the station: simulated time.
            let clock = rpf::dryrun::DryRunClock::simulated();
            options.clock = clock.mocap();
            let (world, connectors, client) = rpf::dryrun::start(&fleet, &faults, &clock).await?;
            let signals = rpf::runtime::stop_signals();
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
            report_locks(&world, &fleet);
            drop(world);
            Ok::<_, anyhow::Error>(outcome?)
        })?;
        return args.run.report(&outcome);
    }
    let runtime =
        tokio::runtime::Builder::new_current_thread().enable_all().build().context("tokio runtime")?;
    runtime.block_on(serve(args, &fleet))
}

// The fault specs' times and the flags' own bounds share one ceiling.
const _: () = assert!(rpf_sim::range::MAX_SECONDS == bounds::MAX_SECONDS);

impl SimArgs {
    /// The fault flags as the dry run's schedule, each drone they name one of the fleet's.
    fn faults(&self, fleet: &Fleet) -> anyhow::Result<Faults> {
        let specs = FaultSpecs {
            mocap_loss: self.mocap_loss,
            radio_loss: self.radio_loss,
            occlude: &self.occlude,
            kill_link: &self.kill_link,
            gust: &self.gust,
            estimate_bias: &self.estimate_bias,
            battery_charge: &self.battery_charge,
            battery_life: &self.battery_life,
            no_telemetry: &self.no_telemetry,
            no_poses: &self.no_poses,
            tumbled: &self.tumbled,
            locked: &self.locked,
            link_pause: &self.link_pause,
            firmware: &self.firmware,
            crashed: &self.crashed,
            ignores_estop: &self.ignores_estop,
            ignores_estop_packets: &self.ignores_estop_packets,
        };
        let faults = specs.faults().map_err(usage)?;
        let enabled = |name: &str| fleet.enabled().any(|d| d.name == name);
        if let Some((flag, drone)) = faults.drones_named().find(|(_, d)| !enabled(d)) {
            return Err(self.no_drone(flag, drone).into());
        }
        Ok(faults)
    }

    /// `--panic-task`: (drone index, station time) pairs.
    fn panic_tasks(&self, fleet: &Fleet) -> Result<Vec<(usize, f64)>, UsageError> {
        self.panic_task
            .iter()
            .map(|p| {
                let (drone, t) = fault_spec::panic_task(p).map_err(usage)?;
                let i = fleet
                    .drones
                    .iter()
                    .position(|d| d.enabled && d.name == drone)
                    .ok_or_else(|| self.no_drone("--panic-task", &drone))?;
                Ok((i, t))
            })
            .collect()
    }

    fn no_drone(&self, flag: &str, drone: &str) -> UsageError {
        UsageError(format!("{flag}: no enabled drone named {drone:?} in {}", self.file.display()))
    }
}

/// `--lose-first KINDS`.
fn lose_first(text: &str) -> Result<rpf_sim::udp::loss::LoseFirst, String> {
    text.parse().map_err(|e: rpf_sim::udp::loss::UnknownRequestKind| e.to_string())
}

/// Says which simulated drones ended the run locked, and why: the simulated firmware's
/// own account (its setpoint watchdog cut the motors in the air, an emergency stop),
/// which a dry run can tell and a real flight only learns from the drone's telemetry.
fn report_locks(world: &rpf::dryrun::DryRunWorld, fleet: &Fleet) {
    for (i, reason) in world.locked() {
        let name = fleet.drones.get(i).map_or("?", |d| d.name.as_str());
        tracing::warn!("dry run: {name}'s simulated firmware is locked: {}", reason.explanation());
    }
}

fn usage(e: FaultSpecError) -> UsageError {
    UsageError(e.to_string())
}

async fn serve(args: &SimArgs, fleet: &Fleet) -> anyhow::Result<ExitCode> {
    let drones: Vec<&rpf_fleet::Drone> = fleet.enabled().collect();
    if drones.is_empty() {
        return Err(UsageError(format!("{}: no enabled [[drone]] to serve", args.file.display())).into());
    }
    // The firmware and supervisor faults apply to served drones as to the dry run's.
    let faults = args.faults(fleet)?;
    let to_serve: Vec<_> = drones
        .iter()
        .map(|d| faults.served_drone(&d.name, [d.start.x, d.start.y], d.uri.radio_id().unwrap_or(0)))
        .collect();
    let config = udp::ServeConfig {
        answer_null_probes: !args.silent_nulls,
        crazysim_handshake: args.crazysim_handshake,
        lose_first: args.lose_first.clone().unwrap_or_default(),
        ..udp::ServeConfig::default()
    };
    let server = Arc::new(
        standalone_lab::serve_drones_with(&to_serve, args.base_port, config)
            .await
            .context("serving the drones over UDP")?,
    );

    let bodies: Vec<(i32, String)> = drones.iter().enumerate().map(|(i, d)| body_of(i, d)).collect();
    // A fleet that positions itself is served without a Motive: nothing streams NatNet.
    let motive = if fleet.mocap.onboard() {
        outln!("no simulated Motive: the fleet positions itself ([mocap] source = \"onboard\")");
        None
    } else {
        Some(serve_motive(args, fleet, &server, &bodies).await?)
    };
    for ((drone, addr), (id, name)) in drones.iter().zip(server.addresses()).zip(&bodies) {
        outln!(
            "{:<8} udp://{addr}  rigid body {name} ({id})  at ({:.2}, {:.2})",
            drone.name,
            drone.start.x,
            drone.start.y
        );
    }
    let names: Vec<&str> = drones.iter().map(|d| d.name.as_str()).collect();
    let _pauses = faults.pause_served_links(&server, &names);
    match args.duration {
        Some(s) => {
            let d = Duration::try_from_secs_f64(s)
                .map_err(|_| UsageError("--duration must be a non-negative number of seconds".into()))?;
            tokio::select! { () = tokio::time::sleep(d) => {}, r = tokio::signal::ctrl_c() => r.context("waiting for Ctrl-C")? }
        }
        None => tokio::signal::ctrl_c().await.context("waiting for Ctrl-C")?,
    }
    drop(motive);
    // The served firmware's own account of who had its motors cut, as the dry run gives it.
    for (n, drone) in drones.iter().enumerate() {
        if let Some(Some(reason)) = server.with_drone(n, |f| f.drone().lock_reason()) {
            outln!("served: {}'s simulated firmware is locked: {}", drone.name, reason.explanation());
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// The simulated Motive streaming the served drones' bodies, on `args.motive`.
async fn serve_motive(
    args: &SimArgs,
    fleet: &Fleet,
    server: &Arc<udp::UdpServer>,
    bodies: &[(i32, String)],
) -> anyhow::Result<SimMotive> {
    let scene = standalone_lab::scene(Arc::clone(server), bodies.to_vec());
    let rate_hz = fleet.mocap.motive_rate_hz();
    let mut config = MotiveConfig::new(Version::V4_1, rate_hz, rpf::runtime::mode(fleet));
    config.data_port = fleet.mocap.data_port;
    config.multicast_group = fleet.mocap.multicast_group;
    config.up_axis = rpf::runtime::up_axis(fleet);
    let motive = SimMotive::spawn(config, scene, args.motive)
        .await
        .map_err(|e| crate::mocap::motive_start_error(e, args.motive))?;
    outln!("simulated Motive on {} (NatNet 4.1, {rate_hz} Hz)", motive.command_addr());
    Ok(motive)
}
