//! The running world of a dry run: the simulated Motive, the loopback radios and drones, and
//! the tasks that inject the timed faults.

use std::net::{Ipv4Addr, SocketAddr};
use std::time::Duration;

use crazyflie_lib::crazyflie_link::Connection;
use nalgebra::Vector3;
use rpf_mocap::Mode;
use rpf_mocap::natnet::Version;

use super::{DryRunClock, Faults};
use crate::crazyflie::estimator::EstimatorFault;
use crate::crazyflie::firmware::SimFirmware;
use crate::crazyflie::{CrazyflieConfig, LockReason, SimCrazyflie, SupervisorFault};
use crate::loopback::connection::{LoopbackDrone, LoopbackRadio};
use crate::loopback::radio::RadioConfig;
use crate::motive::{FnScene, MotiveConfig, Occlusion, SceneBody, SimMotive};

/// One enabled drone of the world, as the fleet file describes it.
#[derive(Clone, Debug, PartialEq)]
pub struct DroneSpec {
    /// Its name, which the faults refer to it by.
    pub name: String,
    /// The index of its radio in [`WorldSpec::radios`].
    pub radio: usize,
    /// Its radio address's last byte, its id in packed pose broadcasts.
    pub radio_id: u8,
    /// Where it stands, on the floor, at the start, m.
    pub start: [f64; 2],
    /// Its rigid body in the simulated Motive: streaming id and name.
    pub body: (i32, String),
}

/// What a dry run's world is made of.
#[derive(Clone, Debug, PartialEq)]
pub struct WorldSpec {
    /// How many radios (one loopback radio each).
    pub radios: usize,
    /// Motive's frame rate, frames per simulated second.
    pub mocap_rate_hz: f64,
    /// The drones in fleet order, `None` for a disabled one (never simulated).
    pub drones: Vec<Option<DroneSpec>>,
    /// The drones position themselves (`[mocap] source = "onboard"`): each carries a
    /// simulated positioning deck ([`CrazyflieConfig::onboard_positioning`]). The simulated
    /// Motive still streams, for a station that listens anyway.
    pub onboard_positioning: bool,
}

/// Why the world did not start.
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    /// A fault names a drone the world does not simulate.
    #[error("{flag}: no enabled drone named {name:?} in the fleet")]
    UnknownDrone {
        /// The fault's flag (`--occlude`, `--kill-link`, `--link-pause`, `--gust`,
        /// `--battery-life`, `--no-telemetry`).
        flag: &'static str,
        /// The name it gave.
        name: String,
    },
    /// A drone's radio is not among the world's radios.
    #[error("drone {name:?}: radio {radio} does not exist ({radios} radios)")]
    NoRadio {
        /// The drone.
        name: String,
        /// Its radio's index.
        radio: usize,
        /// How many radios there are.
        radios: usize,
    },
    /// The simulated Motive did not start.
    #[error("starting the simulated Motive")]
    Motive(#[source] rpf_mocap::MocapError),
}

/// The running world; dropping it stops the simulated Motive, the drones and the faults.
pub struct DryRunWorld {
    /// The simulated Motive.
    pub motive: SimMotive,
    /// The simulated drones (`None` for disabled ones), in fleet order.
    pub drones: Vec<Option<LoopbackDrone>>,
    /// The simulated radios, in the spec's order.
    pub radios: Vec<LoopbackRadio>,
    faults: Vec<tokio::task::JoinHandle<()>>,
}

impl DryRunWorld {
    /// The drones (fleet order index) whose simulated firmware is locked now, and why: the
    /// world's own account of which drones had their motors cut (after the setpoint
    /// watchdog, an emergency stop, or its keepalive), whatever the station believes.
    pub fn locked(&self) -> Vec<(usize, LockReason)> {
        let reason = |d: &LoopbackDrone| d.with(|f| f.drone().lock_reason());
        self.drones.iter().enumerate().filter_map(|(i, d)| Some((i, reason(d.as_ref()?)?))).collect()
    }
}

impl Drop for DryRunWorld {
    fn drop(&mut self) {
        for f in &self.faults {
            f.abort();
        }
    }
}

fn drone_index(spec: &WorldSpec, name: &str, flag: &'static str) -> Result<usize, WorldError> {
    spec.drones
        .iter()
        .position(|d| d.as_ref().is_some_and(|d| d.name == name))
        .ok_or_else(|| WorldError::UnknownDrone { flag, name: name.to_owned() })
}

/// Starts the world of `spec`: its drones on their starts, on the floor, and the simulated
/// Motive streaming NatNet 4.1 by unicast on 127.0.0.1 (a free port:
/// [`SimMotive::command_addr`]). Returns the world and, per drone in fleet order, the
/// crazyflie-link connection to it (`None` for disabled ones), for
/// `Crazyflie::connect_from_link`. Call inside a tokio runtime.
///
/// Every part reads `clock`: the drones' firmware, their radios' airtime, the simulated
/// Motive's frames and the faults' times. On simulated time ([`DryRunClock::simulated`]) the
/// world runs as fast as the machine computes it, and the station that flies it on the same
/// clock sees the flight it would see in real time.
pub async fn start(
    spec: &WorldSpec,
    faults: &Faults,
    clock: &DryRunClock,
) -> Result<(DryRunWorld, Vec<Option<Connection>>), WorldError> {
    let started = clock.now();
    let radios: Vec<LoopbackRadio> = (0..spec.radios)
        .map(|i| {
            LoopbackRadio::new(RadioConfig {
                loss: faults.radio_loss,
                seed: i as u64 + 1,
                ..RadioConfig::default()
            })
            .with_clock(clock.radio())
        })
        .collect();
    let mut drones = Vec::with_capacity(spec.drones.len());
    let mut links = Vec::with_capacity(spec.drones.len());
    for d in &spec.drones {
        let Some(d) = d else {
            drones.push(None);
            links.push(None);
            continue;
        };
        let radio = radios.get(d.radio).ok_or_else(|| WorldError::NoRadio {
            name: d.name.clone(),
            radio: d.radio,
            radios: radios.len(),
        })?;
        let config = drone_config(spec, faults, d);
        let at = Vector3::new(d.start[0], d.start[1], 0.0);
        let mut firmware = SimFirmware::new(SimCrazyflie::new(config, at), d.radio_id);
        if faults.no_telemetry.contains(&d.name) {
            firmware.set_log_memory_full(true);
        }
        let (link, drone) = radio.connect(firmware);
        links.push(Some(link));
        drones.push(Some(drone));
    }

    let motive = spawn_motive(spec, faults, clock, &drones).await?;

    let mut tasks = Vec::new();
    for (name, at) in &faults.kill_links {
        let i = drone_index(spec, name, "--kill-link")?;
        let Some(drone) = drones[i].clone() else { continue };
        let (at, clock) = (*at, clock.clone());
        tasks.push(tokio::spawn(async move {
            clock.sleep_until(started, at).await;
            drone.power_off();
        }));
    }
    for (name, at, seconds) in &faults.link_pauses {
        let paused: Vec<LoopbackDrone> = match name {
            Some(name) => drones[drone_index(spec, name, "--link-pause")?].iter().cloned().collect(),
            None => drones.iter().flatten().cloned().collect(),
        };
        let (at, clock) = (*at, clock.clone());
        let pause = Duration::try_from_secs_f64(*seconds).unwrap_or(Duration::MAX);
        tasks.push(tokio::spawn(async move {
            clock.sleep_until(started, at).await;
            for drone in &paused {
                drone.stall(pause);
            }
        }));
    }
    for (name, at, [dx, dy]) in &faults.gusts {
        let i = drone_index(spec, name, "--gust")?;
        let Some(drone) = drones[i].clone() else { continue };
        let (at, push, clock) = (*at, Vector3::new(*dx, *dy, 0.0), clock.clone());
        tasks.push(tokio::spawn(async move {
            clock.sleep_until(started, at).await;
            drone.with(|f| {
                let now = f.drone().time();
                f.drone_mut().push(now, push);
            });
        }));
    }
    for (name, _) in &faults.battery_life {
        drone_index(spec, name, "--battery-life")?;
    }
    for name in &faults.no_telemetry {
        drone_index(spec, name, "--no-telemetry")?;
    }
    let named = faults.no_poses.iter().map(|n| (n, "--no-poses"));
    let named = named.chain(faults.estimate_bias.iter().map(|(n, _)| (n, "--estimate-bias")));
    let named = named.chain(faults.battery_charge.iter().map(|(n, _)| (n, "--battery-charge")));
    let named = named.chain(faults.tumbled.iter().map(|n| (n, "--tumbled")));
    let named = named.chain(faults.crashed.iter().map(|n| (n, "--crashed")));
    let named = named.chain(faults.ignores_estop.iter().map(|n| (n, "--ignores-estop")));
    let named = named.chain(faults.ignores_estop_packets.iter().map(|n| (n, "--ignores-estop-packets")));
    let named = named.chain(faults.firmware.iter().filter_map(|(n, _)| Some((n.as_ref()?, "--firmware"))));
    for (name, flag) in named.chain(faults.locked.iter().map(|n| (n, "--locked"))) {
        drone_index(spec, name, flag)?;
    }
    Ok((DryRunWorld { motive, drones, radios, faults: tasks }, links))
}

/// The simulated Crazyflie of `d`: its firmware release and the faults the dry run gives it.
fn drone_config(spec: &WorldSpec, faults: &Faults, d: &DroneSpec) -> CrazyflieConfig {
    let build = faults.firmware.iter().rev().find(|(n, _)| n.as_ref().is_none_or(|n| *n == d.name));
    let build = build.map(|(_, b)| *b).unwrap_or_default();
    let mut config = CrazyflieConfig {
        onboard_positioning: spec.onboard_positioning,
        ..CrazyflieConfig::with_firmware(build)
    };
    if let Some((_, s)) = faults.battery_life.iter().find(|(n, _)| *n == d.name) {
        config.battery.flight_s = *s;
    }
    if let Some((_, c)) = faults.battery_charge.iter().find(|(n, _)| *n == d.name) {
        config.battery.initial_charge = *c;
    }
    if faults.no_poses.contains(&d.name) {
        config.estimator = EstimatorFault::NoPoses;
    }
    if let Some((_, [dx, dy])) = faults.estimate_bias.iter().find(|(n, _)| *n == d.name) {
        config.estimator = EstimatorFault::Bias(Vector3::new(*dx, *dy, 0.0));
    }
    if faults.tumbled.contains(&d.name) {
        config.supervisor = Some(SupervisorFault::Tumbled);
    }
    if faults.locked.contains(&d.name) {
        config.supervisor = Some(SupervisorFault::Locked);
    }
    if faults.crashed.contains(&d.name) {
        config.supervisor = Some(SupervisorFault::Crashed);
    }
    if faults.ignores_estop.contains(&d.name) {
        config.supervisor = Some(SupervisorFault::IgnoresEmergencyStop);
    }
    if faults.ignores_estop_packets.contains(&d.name) {
        config.supervisor = Some(SupervisorFault::IgnoresEmergencyStopPackets);
    }
    config
}

/// The simulated Motive of the world: it sees each drone where its firmware flies it, and
/// loses frames and hides bodies as `faults` say.
async fn spawn_motive(
    spec: &WorldSpec,
    faults: &Faults,
    clock: &DryRunClock,
    drones: &[Option<LoopbackDrone>],
) -> Result<SimMotive, WorldError> {
    let bodies: Vec<Option<(i32, String)>> =
        spec.drones.iter().map(|d| d.as_ref().map(|d| d.body.clone())).collect();
    let scene_drones = drones.to_vec();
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
    // Motive runs on the world's clock: rate_hz frames per second of it, as in the lab.
    let mut config = MotiveConfig::new(Version::V4_1, spec.mocap_rate_hz, Mode::Unicast);
    config.impairments.loss = faults.mocap_loss;
    config.impairments.seed = 7;
    let simulated = |s: f64| Duration::try_from_secs_f64(s.max(0.0)).unwrap_or(Duration::MAX);
    for (name, from, until) in &faults.occlusions {
        let i = drone_index(spec, name, "--occlude")?;
        let Some((id, _)) = bodies[i] else { continue };
        config.impairments.occlusions.push(Occlusion {
            id,
            from: simulated(*from),
            until: simulated(*until),
        });
    }
    let localhost = SocketAddr::from((Ipv4Addr::LOCALHOST, 0));
    SimMotive::spawn_with_clock(config, scene, localhost, clock.mocap()).await.map_err(WorldError::Motive)
}
