//! The dry run's world: a simulated Motive streaming NatNet 4.1 over loopback UDP, and one
//! simulated Crazyflie per enabled drone behind a loopback radio per `[[radio]]`, reached
//! through crazyflie-lib exactly like real ones. Motive sees each drone where its simulated
//! firmware flies it; the station cannot tell it from the lab.
//!
//! Faults `rpf sim` can inject, each one a failsafe's trigger (docs/failsafes.md): mocap
//! frame loss, radio packet loss, a drone hidden from the cameras for a while, a drone's
//! radio link cut, a gust that shoves a drone, and a battery that runs down fast.

use std::net::{Ipv4Addr, SocketAddr};
use std::time::Duration;

use anyhow::Context as _;
use nalgebra::Vector3;
use rpf_link::client::{DroneLink, Timeouts};
use rpf_link::loopback::connection::{LoopbackDrone, LoopbackRadio};
use rpf_link::loopback::firmware::SimFirmware;
use rpf_link::loopback::radio::RadioConfig;
use rpf_mocap::motive::{FnScene, MotiveConfig, Occlusion, SceneBody, SimMotive};
use rpf_mocap::natnet::Version;
use rpf_mocap::{ClientConfig, LiveClient, Mode};
use rpf_sim::crazyflie::{CrazyflieConfig, SimCrazyflie};
use rpf_station::{Drone, Fleet, RigidBody};

use super::drone::Connector;

/// The faults to inject; times are seconds from the start of the run.
#[derive(Clone, Debug, Default)]
pub struct Faults {
    /// Probability that a mocap frame is lost.
    pub mocap_loss: f64,
    /// Probability that a radio packet is lost (each try; the radio retries).
    pub radio_loss: f64,
    /// (drone, from, until): the drone is hidden from the cameras.
    pub occlusions: Vec<(String, f64, f64)>,
    /// (drone, at): the drone's radio link is cut for good.
    pub kill_links: Vec<(String, f64)>,
    /// (drone, at, displacement): a gust moves the drone by this much, m.
    pub gusts: Vec<(String, f64, [f64; 2])>,
    /// (drone, seconds): a full battery lasts this long in flight (a Crazyflie 2.1's lasts
    /// about 7 minutes), so it runs low during the run.
    pub battery_life: Vec<(String, f64)>,
}

/// A drone's body in the simulated Motive: its rigid body id and name from the fleet file.
pub fn body_of(index: usize, drone: &Drone) -> (i32, String) {
    let fallback = i32::try_from(index + 1).unwrap_or(i32::MAX);
    match &drone.rigid_body {
        RigidBody::Name(name) => (fallback, name.clone()),
        RigidBody::Id(id) => (*id, drone.name.clone()),
    }
}

/// The running world.
pub struct World {
    /// The simulated Motive.
    pub motive: SimMotive,
    /// The simulated drones (`None` for disabled ones), in fleet order.
    pub drones: Vec<Option<LoopbackDrone>>,
    /// The simulated radios, in `[[radio]]` order.
    pub radios: Vec<LoopbackRadio>,
    faults: Vec<tokio::task::JoinHandle<()>>,
}

impl Drop for World {
    fn drop(&mut self) {
        for f in &self.faults {
            f.abort();
        }
    }
}

fn drone_index(fleet: &Fleet, name: &str, flag: &str) -> anyhow::Result<usize> {
    fleet
        .drones
        .iter()
        .position(|d| d.name == name && d.enabled)
        .ok_or_else(|| anyhow::anyhow!("{flag}: no enabled drone named {name:?} in the fleet"))
}

/// Starts the world for `fleet`: its drones on their starts, on the floor. Returns the
/// world, a connector per drone for the station, and a NatNet client of the simulated
/// Motive, its handshake started.
///
/// With `speed` above 1 the world runs that many times faster than real time: the drones'
/// firmware and the faults' times (the station's clock must be sped
/// up to match: [`super::Options::speed`]).
pub async fn start(
    fleet: &Fleet,
    faults: &Faults,
    speed: f64,
) -> anyhow::Result<(World, Vec<Option<Connector>>, LiveClient)> {
    let real = move |s: f64| Duration::from_secs_f64(s.max(0.0) / speed);
    let radios: Vec<LoopbackRadio> = fleet
        .radios
        .iter()
        .enumerate()
        .map(|(i, _)| {
            LoopbackRadio::new(RadioConfig {
                loss: faults.radio_loss,
                seed: i as u64 + 1,
                ..RadioConfig::default()
            })
            .with_speed(speed)
        })
        .collect();
    let mut drones = Vec::with_capacity(fleet.drones.len());
    let mut connectors: Vec<Option<Connector>> = Vec::with_capacity(fleet.drones.len());
    for (i, d) in fleet.drones.iter().enumerate() {
        if !d.enabled {
            drones.push(None);
            connectors.push(None);
            continue;
        }
        let mut config = CrazyflieConfig::default();
        if let Some((_, s)) = faults.battery_life.iter().find(|(n, _)| *n == d.name) {
            config.battery.flight_s = *s;
        }
        let at = Vector3::new(d.start.x, d.start.y, 0.0);
        let firmware = SimFirmware::new(SimCrazyflie::new(config, at), d.uri.id());
        let (link, drone) = radios[d.radio].connect(firmware);
        let uri = d.uri.to_string();
        connectors.push(Some(Box::new(move || {
            Box::pin(async move {
                DroneLink::connect_from_link(link, &uri, crazyflie_lib::NoTocCache, Timeouts::default()).await
            })
        })));
        drones.push(Some(drone));
        let _ = i;
    }

    let bodies: Vec<Option<(i32, String)>> =
        fleet.drones.iter().enumerate().map(|(i, d)| d.enabled.then(|| body_of(i, d))).collect();
    let scene_drones = drones.clone();
    let scene_bodies = bodies.clone();
    let scene = FnScene(move |_t: Duration, out: &mut Vec<SceneBody>| {
        for (drone, body) in scene_drones.iter().zip(&scene_bodies) {
            if let (Some(drone), Some((id, name))) = (drone, body) {
                let (p, yaw) = drone.with(|f| (f.drone().position(), f.drone().yaw()));
                let (s, c) = ((yaw / 2.0).sin() as f32, (yaw / 2.0).cos() as f32);
                out.push(SceneBody {
                    id: *id,
                    name: name.clone(),
                    position: [p.x as f32, p.y as f32, p.z as f32],
                    orientation: [0.0, 0.0, s, c],
                });
            }
        }
    });
    // Motive keeps its real frame rate (the simulated one accepts camera rates only): a
    // sped-up run sees rate_hz / speed frames per simulated second.
    let mut config = MotiveConfig::new(Version::V4_1, fleet.mocap.rate_hz, Mode::Unicast);
    config.impairments.loss = faults.mocap_loss;
    config.impairments.seed = 7;
    for (name, from, until) in &faults.occlusions {
        let i = drone_index(fleet, name, "--occlude")?;
        let Some((id, _)) = bodies[i] else { continue };
        config.impairments.occlusions.push(Occlusion { id, from: real(*from), until: real(*until) });
    }
    let localhost = SocketAddr::from((Ipv4Addr::LOCALHOST, 0));
    let motive = SimMotive::spawn(config, scene, localhost).await.context("starting the simulated Motive")?;
    let mut client_config = ClientConfig::new(motive.command_addr(), Mode::Unicast);
    client_config.local = Ipv4Addr::LOCALHOST.into();
    // Opened, not connected: the station loop sees (and records) the handshake.
    let client = LiveClient::open(client_config).await.context("opening the NatNet client")?;

    let mut tasks = Vec::new();
    for (name, at) in &faults.kill_links {
        let i = drone_index(fleet, name, "--kill-link")?;
        let Some(drone) = drones[i].clone() else { continue };
        let at = real(*at);
        tasks.push(tokio::spawn(async move {
            tokio::time::sleep(at).await;
            drone.power_off();
        }));
    }
    for (name, at, [dx, dy]) in &faults.gusts {
        let i = drone_index(fleet, name, "--gust")?;
        let Some(drone) = drones[i].clone() else { continue };
        let (at, push) = (real(*at), Vector3::new(*dx, *dy, 0.0));
        tasks.push(tokio::spawn(async move {
            tokio::time::sleep(at).await;
            drone.with(|f| {
                let now = f.drone().time();
                f.drone_mut().push(now, push);
            });
        }));
    }
    for (name, _) in &faults.battery_life {
        drone_index(fleet, name, "--battery-life")?;
    }
    Ok((World { motive, drones, radios, faults: tasks }, connectors, client))
}
