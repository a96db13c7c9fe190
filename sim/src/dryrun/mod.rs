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
//! - [`clock`]: [`DryRunClock`], the one clock the whole world and the station read:
//!   simulated time, which passes only when the work due now is done.
//! - [`world`]: [`start`] builds and runs the [`DryRunWorld`] from a [`WorldSpec`] (what the fleet
//!   file says, reduced to what the simulation needs) and schedules the faults.
//! - [`fault_spec`]: `rpf sim`'s fault flags parsed into [`Faults`] ([`FaultSpecs`]).
//!
//! The fleet file, the station's connectors and its NatNet client are not here: the binary
//! (`src/dryrun.rs`) turns a fleet into a [`WorldSpec`] and the links into connectors.

pub mod clock;
pub mod fault_spec;
mod served_faults;
pub mod world;

pub use clock::DryRunClock;
pub use fault_spec::{FaultSpecError, FaultSpecs};
pub use served_faults::LinkPauses;
pub use world::{DroneSpec, DryRunWorld, WorldError, WorldSpec, start};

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
