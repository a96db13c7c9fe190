//! `rpf sim --serve`: the simulated drones of a fleet file on UDP, and a simulated Motive
//! streaming their poses, with no station, so stock cflib scripts and other clients fly
//! them (docs/link.md). The station's own dry run, `rpf sim` without `--serve`, is not
//! built yet.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context as _;
use nalgebra::Vector3;
use rpf_link::loopback::firmware::SimFirmware;
use rpf_link::udp::{self, DEFAULT_BASE_PORT};
use rpf_mocap::motive::{FnScene, MotiveConfig, SceneBody, SimMotive};
use rpf_mocap::natnet::Version;
use rpf_mocap::{Mode, UpAxis};
use rpf_sim::crazyflie::{CrazyflieConfig, SimCrazyflie};
use rpf_station::{Fleet, RigidBody, Transmission};

use crate::UsageError;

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
    /// Stop after this many seconds (default: at Ctrl-C).
    #[arg(long, value_name = "S")]
    duration: Option<f64>,
}

/// Runs `rpf sim`.
pub fn run(args: &SimArgs) -> anyhow::Result<ExitCode> {
    if !args.serve {
        return Err(UsageError(
            "the station's dry run (`rpf sim` without --serve) is not built yet; \
             `rpf sim --serve` serves the simulated drones and Motive for other clients"
                .into(),
        )
        .into());
    }
    let fleet = Fleet::load(&args.file).map_err(|e| UsageError(e.to_string()))?;
    let runtime =
        tokio::runtime::Builder::new_current_thread().enable_all().build().context("tokio runtime")?;
    runtime.block_on(serve(args, &fleet))
}

/// A drone's body in the simulated Motive: its rigid body id and name from the fleet file.
pub fn body_of(index: usize, drone: &rpf_station::Drone) -> (i32, String) {
    let fallback = i32::try_from(index + 1).unwrap_or(i32::MAX);
    match &drone.rigid_body {
        RigidBody::Name(name) => (fallback, name.clone()),
        RigidBody::Id(id) => (*id, drone.name.clone()),
    }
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
            SimFirmware::new(SimCrazyflie::new(CrazyflieConfig::default(), at), d.uri.id())
        })
        .collect();
    let server = Arc::new(udp::serve(firmware, args.base_port).await.context("serving the drones over UDP")?);

    let bodies: Vec<(i32, String)> = drones.iter().enumerate().map(|(i, d)| body_of(i, d)).collect();
    let scene_server = Arc::clone(&server);
    let scene_bodies = bodies.clone();
    let scene = FnScene(move |_t: Duration, out: &mut Vec<SceneBody>| {
        for (n, (id, name)) in scene_bodies.iter().enumerate() {
            if let Some(p) = scene_server.with_drone(n, |f| f.drone().position()) {
                out.push(SceneBody::at(*id, name.clone(), [p.x as f32, p.y as f32, p.z as f32]));
            }
        }
    });
    let mode = match fleet.mocap.transmission {
        Transmission::Multicast => Mode::Multicast,
        Transmission::Unicast => Mode::Unicast,
    };
    let mut config = MotiveConfig::new(Version::V4_1, fleet.mocap.rate_hz, mode);
    config.data_port = fleet.mocap.data_port;
    config.multicast_group = fleet.mocap.multicast_group;
    config.up_axis = match fleet.mocap.up_axis {
        rpf_station::UpAxis::Z => UpAxis::Z,
        rpf_station::UpAxis::Y => UpAxis::Y,
    };
    let motive = SimMotive::spawn(config, scene, args.motive).await.map_err(|e| match e {
        rpf_mocap::Error::Config(why) => anyhow::Error::new(UsageError(why)),
        other => {
            anyhow::Error::new(other).context(format!("starting the simulated Motive on {}", args.motive))
        }
    })?;

    println!("simulated Motive on {} (NatNet 4.1, {} Hz)", motive.command_addr(), fleet.mocap.rate_hz);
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
