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
    #[command(flatten)]
    faults: FaultSpecs,
    #[command(flatten)]
    served: udp::ServeFlags,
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
        options.stalls = args.faults.stall_loop.clone();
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
        let faults = self.faults.faults().map_err(usage)?;
        let enabled = |name: &str| fleet.enabled().any(|d| d.name == name);
        if let Some((flag, drone)) = faults.drones_named().find(|(_, d)| !enabled(d)) {
            return Err(self.no_drone(flag, drone).into());
        }
        Ok(faults)
    }

    /// `--panic-task`: (drone index, station time) pairs.
    fn panic_tasks(&self, fleet: &Fleet) -> Result<Vec<(usize, f64)>, UsageError> {
        self.faults
            .panic_task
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
    let config = args.served.config();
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
