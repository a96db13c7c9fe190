//! Why a drone never took off: the mission's end before flight, which the pre-flight gates
//! decide in part (so it lives apart from both, and neither imports the other for it).

/// Why a drone never took off.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Refusal {
    /// The link did not open, or broke before takeoff.
    LinkLost,
    /// Connecting, configuring or arming took longer than `connect_timeout_s`.
    Timeout,
    /// Motive did not track its rigid body within `connect_timeout_s`.
    Untracked,
    /// Motive sees it this far (m) from its start, more than `start_tolerance`.
    NotAtStart(f64),
    /// The runtime asked it to land before takeoff.
    Cancelled,
    /// Its telemetry (battery, supervisor) did not start: no battery failsafe and no
    /// link-silence timer, so it is never armed.
    NoTelemetry,
    /// Its supervisor will not let it fly.
    Supervisor(SupervisorRefusal),
    /// Its battery rests at this voltage (V), below `battery_takeoff_v`.
    BatteryLow(f64),
    /// Its Kalman filter did not settle within `connect_timeout_s`; the largest position
    /// variance of the last sample, m².
    EstimatorUnsettled(f64),
    /// Its own position estimate is this far (m) from Motive's pose, more than
    /// `estimate_tolerance`.
    EstimateOff(f64),
}

/// Why the supervisor will not let a drone fly; the first that applies, worst first.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SupervisorRefusal {
    /// Locked (an earlier emergency stop or watchdog cut): only a reboot recovers.
    Locked,
    /// Crashed: a recovery request is needed.
    Crashed,
    /// Tumbled.
    Tumbled,
    /// Neither armed and able to fly nor ready for an arming request, until
    /// `connect_timeout_s` (pre-flight checks not passed: on its charger, or just reset).
    CannotFly,
    /// Its build requires arming, and it did not report itself armed within
    /// `connect_timeout_s` of the request.
    NotArmed,
}
