//! What a mission asks of its drone's link, and what the link tells it back: the words
//! between the sans-IO mission and rpf-runtime's task for the drone.

use std::time::Duration;

/// What the runtime must do on the drone's link.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MissionCommand {
    /// Open the link (bounded by `connect_timeout_s`).
    Connect,
    /// Write the parameters: Kalman estimator, high-level commander on, reset the estimator.
    Configure,
    /// Arm the motors.
    Arm,
    /// High-level takeoff.
    Takeoff {
        /// Height, m.
        height: f64,
        /// Duration: the climb at [`TAKEOFF_SPEED`](super::TAKEOFF_SPEED), at least [`MIN_MANOEUVRE_S`](super::MIN_MANOEUVRE_S), at most
        /// `takeoff_timeout_s`.
        duration: Duration,
    },
    /// High-level landing. The link's session hands the commander back from streamed
    /// setpoints first (notify-setpoint-stop, a firmware rule rpf-link owns).
    Land {
        /// Duration: the descent at [`LAND_SPEED`](super::LAND_SPEED), at least [`MIN_MANOEUVRE_S`](super::MIN_MANOEUVRE_S), and with
        /// its [`LAND_GRACE_S`](super::LAND_GRACE_S) within `land_timeout_s`, from any height.
        duration: Duration,
    },
    /// Disarm the motors.
    Disarm,
}

/// What the link reported.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MissionInput {
    /// The link is open.
    Connected,
    /// The parameters are written.
    Configured,
    /// The motors are armed.
    Armed,
    /// The motors are disarmed.
    Disarmed,
    /// The link is lost for good: it could not be opened, its task died, or it stayed
    /// silent past the firmware's setpoint watchdog (the station can no longer catch the
    /// drone).
    LinkLost,
    /// Nothing heard for `link_lost_s`, but the firmware can still be caught (it levels
    /// out at 0.5 s without setpoints and cuts the motors only at 2 s): a drone in the air
    /// lands (the link's session keeps sending the landing while it can), one on the
    /// ground is refused as for a lost link (docs/failsafes.md, "Link silent in flight").
    LinkSilent,
    /// The drone is heard again after [`MissionInput::LinkSilent`]: its own reports
    /// (telemetry) decide the landing from here.
    LinkFound,
    /// The telemetry log block (battery, power and supervisor state, the link-silence
    /// timer's samples) could not be started: the drone would fly without its failsafe
    /// inputs, so it is refused before arming (docs/failsafes.md).
    NoTelemetry,
    /// The telemetry runs, but the drone's firmware logs no battery (no `pm` group: the
    /// firmware as a host process, CrazySim): the battery gate is off for it, and its
    /// battery failsafes never trip (its samples read NaN volts). rpf-runtime warns.
    NoBatteryLog,
}
