//! The dry run's world: a simulated Motive streaming NatNet 4.1 over loopback UDP, and one
//! simulated Crazyflie per enabled drone behind a loopback radio per `[[radio]]`, reached
//! through crazyflie-lib exactly like real ones. Motive sees each drone where its simulated
//! firmware flies it; the station cannot tell it from the lab.
//!
//! Faults `rpf sim` can inject, each one a failsafe's trigger (docs/failsafes.md): mocap
//! frame loss, radio packet loss, a drone hidden from the cameras for a while, a drone's
//! radio link cut, a gust that shoves a drone, and a battery that runs down fast.

use std::net::{Ipv4Addr, SocketAddr};
use std::sync::{Arc, Mutex};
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

/// The largest step the dry run's clock takes between two readings, s of simulated time.
/// Every part of the world reads the clock at least every frame (a millisecond or less of
/// real time), so a longer gap means the machine stalled: the world stands still for it
/// instead of jumping ahead, and no stall shows as a Motive gap (`pose_stale_s`, 0.1 s), a
/// late setpoint (the firmware's 0.5 s watchdog) or a late tick.
pub const MAX_CLOCK_STEP_S: f64 = 0.05;

/// The clock of the dry run's world, shared by the simulated Motive, the radios, the
/// drones' firmware and the station: time since the UNIX epoch like the system clock, and
/// advancing with it, except that it takes no step longer than [`MAX_CLOCK_STEP_S`] of
/// simulated time. A sped-up run maps a real millisecond to `speed` simulated ones, so the
/// hundred milliseconds a busy, shared machine sometimes freezes a process for would
/// otherwise be two simulated seconds in which every drone lost its poses and setpoints.
#[derive(Clone)]
pub struct DryRunClock(Option<Arc<Mutex<ClockState>>>);

struct ClockState {
    real: std::time::Instant,
    time: Duration,
    max_step: Duration,
}

impl DryRunClock {
    /// A clock for a world `speed` times faster than real time (positive and finite).
    pub fn new(speed: f64) -> Self {
        let max_step =
            Duration::try_from_secs_f64(MAX_CLOCK_STEP_S / speed).unwrap_or(Duration::from_millis(50));
        let state = ClockState { real: std::time::Instant::now(), time: rpf_mocap::now(), max_step };
        DryRunClock(Some(Arc::new(Mutex::new(state))))
    }

    /// The system clock itself, stalls and all (`rpf sim --bench`, whose latency probe
    /// compares receive times with the system clock).
    pub fn system() -> Self {
        DryRunClock(None)
    }

    /// The time now, since the UNIX epoch; never goes backwards.
    pub fn now(&self) -> Duration {
        let Some(state) = &self.0 else { return rpf_mocap::now() };
        let mut s = state.lock().unwrap_or_else(|p| p.into_inner());
        let real = std::time::Instant::now();
        let step = real.saturating_duration_since(s.real).min(s.max_step);
        s.real = real;
        s.time = s.time.saturating_add(step);
        s.time
    }

    /// Waits until `at` simulated seconds have passed since `start` (a reading of this
    /// clock) in a world `speed` times faster than real time.
    pub async fn sleep_until(&self, start: Duration, at: f64, speed: f64) {
        loop {
            let passed = self.now().saturating_sub(start).as_secs_f64() * speed;
            if passed >= at {
                return;
            }
            let wait = Duration::try_from_secs_f64((at - passed) / speed).unwrap_or(Duration::MAX);
            tokio::time::sleep(wait).await;
        }
    }

    /// The clock for the NatNet client, the simulated Motive and the station.
    pub fn mocap(&self) -> rpf_mocap::Clock {
        let clock = self.clone();
        rpf_mocap::Clock::from_fn(move || clock.now())
    }

    /// The clock for the loopback radios.
    pub fn radio(&self) -> rpf_link::loopback::connection::ClockFn {
        let clock = self.clone();
        Arc::new(move || clock.now())
    }
}

/// The fastest dry run, whatever the fleet file. Tokio's timer and the scheduler work in
/// milliseconds of real time, and at 20× one is 20 ms of simulated time: a fifth of the
/// station's 10 Hz tick and of the default `pose_stale_s`. Faster, the world's frames and
/// ticks would jitter by a good part of a tick, and the world's clock, which takes no step
/// over [`MAX_CLOCK_STEP_S`], would fall behind the speed asked for.
pub const MAX_SPEED: f64 = 20.0;

/// Real time the station may be late by in a dry run, s: five of tokio's timer ticks.
pub const REAL_TIME_SLACK_S: f64 = 0.005;

/// The fastest `--speed` that flies `fleet` as in real time. Every simulated clock runs
/// that many times faster, but the machine's timer granularity does not shrink with it,
/// and the station holds a drone whose Motive pose is older than `pose_stale_s` of
/// simulated time. So `pose_stale_s / speed` must stay above [`REAL_TIME_SLACK_S`]: 20×
/// with the default 0.1 s, and never above [`MAX_SPEED`].
pub fn max_speed(fleet: &Fleet) -> f64 {
    // Rounded to a millionth, so 0.06 s gives 12×, not 11.999999999999998×.
    let max = ((fleet.safety.pose_stale_s / REAL_TIME_SLACK_S) * 1e6).round() / 1e6;
    max.min(MAX_SPEED)
}

/// Why `speed` cannot fly `fleet` as in real time, if it cannot: the sentence names the
/// limit and its reason.
pub fn check_speed(fleet: &Fleet, speed: f64) -> Result<(), String> {
    const MIN: f64 = 0.1;
    let max = max_speed(fleet);
    if !speed.is_finite() || speed < MIN {
        return Err(format!("--speed {speed}: must lie in [{MIN}, {max}]"));
    }
    if speed <= max {
        return Ok(());
    }
    let slack = REAL_TIME_SLACK_S * 1e3;
    let stale = fleet.safety.pose_stale_s;
    let why = if max < MAX_SPEED {
        format!(
            "pose_stale_s = {stale} s of simulated time would be {:.1} ms of real time, within the \
             machine's own timing jitter, and the station would hold its drones for stale poses \
             (pose_stale_s / speed must stay above {slack} ms; raise pose_stale_s or lower --speed)",
            stale / speed * 1e3,
        )
    } else {
        format!(
            "a millisecond of the machine's timer would be {speed} ms of simulated time, more than \
             a fifth of a 10 Hz tick, and the simulated world could no longer keep \
             its clock"
        )
    };
    Err(format!("--speed {speed}: at most {max} with this fleet file: {why}"))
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
/// firmware, their radios' airtime, the simulated Motive's frames and the faults' times
/// (the station's clock must be sped up to match: [`super::Options::speed`]), so the
/// flight is the real-time one, only sooner over ([`max_speed`] bounds it).
pub async fn start(
    fleet: &Fleet,
    faults: &Faults,
    speed: f64,
    clock: &DryRunClock,
) -> anyhow::Result<(World, Vec<Option<Connector>>, LiveClient)> {
    let started = clock.now();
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
            .with_clock(clock.radio())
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
    // Motive runs on the simulated clock: rate_hz frames per simulated second, as in the
    // lab, whatever the speed (rate_hz × speed datagrams a real second on loopback).
    let mut config = MotiveConfig::new(Version::V4_1, fleet.mocap.rate_hz, Mode::Unicast);
    config.speed = speed;
    config.impairments.loss = faults.mocap_loss;
    config.impairments.seed = 7;
    let simulated = |s: f64| Duration::try_from_secs_f64(s.max(0.0)).unwrap_or(Duration::MAX);
    for (name, from, until) in &faults.occlusions {
        let i = drone_index(fleet, name, "--occlude")?;
        let Some((id, _)) = bodies[i] else { continue };
        config.impairments.occlusions.push(Occlusion {
            id,
            from: simulated(*from),
            until: simulated(*until),
        });
    }
    let localhost = SocketAddr::from((Ipv4Addr::LOCALHOST, 0));
    let motive = SimMotive::spawn_with_clock(config, scene, localhost, clock.mocap())
        .await
        .context("starting the simulated Motive")?;
    let mut client_config = ClientConfig::new(motive.command_addr(), Mode::Unicast);
    client_config.local = Ipv4Addr::LOCALHOST.into();
    client_config.clock = clock.mocap();
    // Opened, not connected: the station loop sees (and records) the handshake.
    let client = LiveClient::open(client_config).await.context("opening the NatNet client")?;

    let mut tasks = Vec::new();
    for (name, at) in &faults.kill_links {
        let i = drone_index(fleet, name, "--kill-link")?;
        let Some(drone) = drones[i].clone() else { continue };
        let (at, clock) = (*at, clock.clone());
        tasks.push(tokio::spawn(async move {
            clock.sleep_until(started, at, speed).await;
            drone.power_off();
        }));
    }
    for (name, at, [dx, dy]) in &faults.gusts {
        let i = drone_index(fleet, name, "--gust")?;
        let Some(drone) = drones[i].clone() else { continue };
        let (at, push, clock) = (*at, Vector3::new(*dx, *dy, 0.0), clock.clone());
        tasks.push(tokio::spawn(async move {
            clock.sleep_until(started, at, speed).await;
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
