//! The dry run's world: a simulated Motive streaming NatNet 4.1 over loopback UDP, and one
//! simulated Crazyflie per enabled drone behind a loopback radio per radio of the fleet,
//! reached through crazyflie-lib exactly like real ones. Motive sees each drone where its
//! simulated firmware flies it; the station cannot tell it from the lab.
//!
//! Faults a dry run can inject ([`Faults`]), each one a failsafe's trigger
//! (docs/failsafes.md): mocap frame loss, radio packet loss, a drone hidden from the
//! cameras for a while, a drone's radio link cut or paused, a gust that shoves a drone, a
//! battery that runs down fast, and a drone whose telemetry cannot start.
//!
//! - [`clock`]: [`DryRunClock`], the one clock the whole world and the station read.
//! - [`world`]: [`start`] builds and runs the [`World`] from a [`WorldSpec`] (what the fleet
//!   file says, reduced to what the simulation needs) and schedules the faults.
//! - [`fault_spec`]: `rpf sim`'s fault flags parsed into [`Faults`] ([`FaultSpecs`]).
//! - here: the speed limits of a sped-up run ([`max_speed`], [`check_speed`]).
//!
//! The fleet file, the station's connectors and its NatNet client are not here: the binary
//! (`src/dryrun.rs`) turns a fleet into a [`WorldSpec`] and the links into connectors.

pub mod clock;
pub mod fault_spec;
pub mod world;

pub use clock::{DryRunClock, MAX_CLOCK_STEP_S};
pub use fault_spec::{FaultSpecError, FaultSpecs};
pub use world::{DroneSpec, World, WorldError, WorldSpec, start};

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
    /// Drones whose firmware has no log memory free: creating a log block fails (`ENOMEM`),
    /// so the station's telemetry cannot start.
    pub no_telemetry: Vec<String>,
    /// Drones whose Kalman filter never hears the external poses: its variances never
    /// settle (the station's estimator gate).
    pub no_poses: Vec<String>,
    /// (drone, offset): its filter converges this far from Motive's pose, m (the
    /// estimate gate).
    pub estimate_bias: Vec<(String, [f64; 2])>,
    /// (drone, charge): its battery boots at this state of charge, 0..1 (the battery gate).
    pub battery_charge: Vec<(String, f64)>,
    /// Drones that boot tumbled (the supervisor gate).
    pub tumbled: Vec<String>,
    /// Drones that boot locked, as after an emergency stop (the supervisor gate).
    pub locked: Vec<String>,
    /// (drone, or every drone, at, seconds): the link carries nothing either way for that
    /// long, then resumes (the station's link-silence recovery). The radio's client keeps
    /// what it had to send and sends it after, as crazyflie-link resends until acked; what
    /// the firmware sent meanwhile is lost.
    pub link_pauses: Vec<(Option<String>, f64, f64)>,
    /// (drone, or every drone, build): the firmware the drone runs (`--firmware`; later
    /// entries win). Without one, a Crazyflie 2.1 on 2026.08.
    pub firmware: Vec<(Option<String>, crate::crazyflie::FirmwareBuild)>,
    /// Drones that boot crashed, needing a crash-recovery request (the supervisor gate).
    pub crashed: Vec<String>,
    /// Drones whose emergency stop does nothing, by any means (the unconfirmed-stop path).
    pub ignores_estop: Vec<String>,
    /// Drones whose emergency-stop packets are lost; the param `stabilizer.stop` still
    /// stops them (the stop's retry by the other means).
    pub ignores_estop_packets: Vec<String>,
}

/// The fastest dry run, whatever the fleet file. Tokio's timer and the scheduler work in
/// milliseconds of real time, and at 20× one is 20 ms of simulated time: a fifth of the
/// station's 10 Hz tick and of the default `pose_stale_s`. Faster, the world's frames and
/// ticks would jitter by a good part of a tick, and the world's clock, which takes no step
/// over [`MAX_CLOCK_STEP_S`], would fall behind the speed asked for.
pub const MAX_SPEED: f64 = 20.0;

/// Real time the station may be late by in a dry run, s: five of tokio's timer ticks.
pub const REAL_TIME_SLACK_S: f64 = 0.005;

/// The fastest `--speed` that flies a fleet whose `pose_stale_s` is `pose_stale_s` as in
/// real time. Every simulated clock runs that many times faster, but the machine's timer
/// granularity does not shrink with it, and the station holds a drone whose Motive pose is
/// older than `pose_stale_s` of simulated time. So `pose_stale_s / speed` must stay above
/// [`REAL_TIME_SLACK_S`]: 20× with the default 0.1 s, and never above [`MAX_SPEED`].
pub fn max_speed(pose_stale_s: f64) -> f64 {
    // Rounded to a millionth, so 0.06 s gives 12×, not 11.999999999999998×.
    let max = ((pose_stale_s / REAL_TIME_SLACK_S) * 1e6).round() / 1e6;
    max.min(MAX_SPEED)
}

/// Why `speed` cannot fly a fleet whose `pose_stale_s` is `pose_stale_s` as in real time,
/// if it cannot: the sentence names the limit and its reason.
pub fn check_speed(pose_stale_s: f64, speed: f64) -> Result<(), String> {
    const MIN: f64 = 0.1;
    let max = max_speed(pose_stale_s);
    if !speed.is_finite() || speed < MIN {
        return Err(format!("--speed {speed}: must lie in [{MIN}, {max}]"));
    }
    if speed <= max {
        return Ok(());
    }
    let slack = REAL_TIME_SLACK_S * 1e3;
    let stale = pose_stale_s;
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
