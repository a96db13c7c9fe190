//! The sans-IO core of the rpf ground station.
//!
//! The fleet file (`fleet.toml`, its checks, the [`Fleet`], the geofence and the radio
//! budget) is rpf-fleet's; the types this crate's users name are re-exported here.
//!
//! - [`PoseStore`]: the latest mocap pose per drone, its age, a velocity estimate.
//! - [`RatePacer`]: which mocap frames a radio forwards, to hold its `pose_rate_hz`.
//! - [`SafetyFilter`]: fly, hold or land for every planned setpoint (docs/failsafes.md).
//! - [`progress`]: whether each flying drone still gets closer to its goal; a stalled one
//!   lands (`[safety] stall_after_s`).
//! - [`Mission`]: one drone's mission from connecting to disarming, as a state machine.
//! - [`duration::bounded`]: the one conversion of computed seconds into a `Duration`,
//!   clamped to the caller's limits, that cannot panic.
//! - [`Flight`]: the whole flight, every drone's mission, the poses, the tick and the
//!   fleet-wide decisions (take off together, land together, stop, emergency stop), fed
//!   mocap frames, link reports and the clock.
//! - [`Planning`]: the 10 Hz planner tick: one snapshot of every drone, the configured
//!   planner, position setpoints, the safety filter, and an [`Action`] per drone
//!   (docs/station.md).
//! - [`bench_fleet`] and [`percentiles`]: the latency bench's ring fleets, built from a
//!   fleet file, and the figures of its samples (`rpf sim --bench`).
//! - [`status`]: the live status table and the safety events as log lines.
//! - [`summary`]: a flight's figures (arrivals, collisions, separation, distance,
//!   smoothness) as text and JSON, and its trajectories as data for rpf-plot to draw
//!   (docs/station.md).
//!
//! What this crate does not do: no networking, no threads, no async, no clock. Time is the
//! station's monotonic clock in seconds, passed into every call, so tests and replay run in
//! virtual time; the tokio runtime in the `rpf` binary feeds these cores and sends what they
//! return.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod bench_fleet;
pub mod duration;
pub mod flight;
pub mod mission;
pub mod percentiles;
pub mod planning;
pub mod pose_store;
pub mod preflight;
pub mod progress;
mod rate_pacer;
mod refusal;
pub mod safety;
pub mod status;
pub mod summary;

pub use flight::pose_conversions;
pub use flight::{
    BodySample, CommandRefused, Flight, FlightEvent, FlightOutput, Forward, LinkCommand, LinkReport,
    OnboardPose, OperatorCommand, StopReport, StopSignal, Via,
};
pub use mission::{Mission, MissionCommand, MissionInput, Phase, Refusal};
pub use planning::{Action, MethodError, Planning, Setpoint, method_with_policy};
pub use pose_store::{
    Freshness, PLAUSIBLE_MARGIN_M, Pose, PoseBounds, PoseRejected, PoseStore, Rejections, Vec3,
};
pub use preflight::{DroneStatus, SupervisorRefusal, SupervisorState};
pub use rate_pacer::RatePacer;
// The fleet file's types that users of the station name with it; the rest are rpf-fleet's.
pub use rpf_fleet::{
    Drone, DroneUri, Fleet, Gains, Geofence, LiveAccess, RigidBody, Transmission, UpAxis, check_str,
};
pub use safety::{DroneTick, HoldReason, LandReason, SafetyEvent, SafetyFilter, SafetyVerdict};
pub use status::{StatusRow, describe_event, render_table};
pub use summary::{DroneSummary, DroneTrajectory, FlightLog, Summary, Trajectories};

/// The fleet file's test fleet and helpers, for this crate's unit tests.
#[cfg(test)]
pub(crate) use rpf_fleet::testkit;
