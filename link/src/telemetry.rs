//! What a drone reports through its log blocks, as the station reads it: the telemetry
//! block's sample (battery, supervisor, estimate, Kalman variances) and the on-board pose.
//! A module of its own so that the client (which reads the blocks) and the session (which
//! judges the samples) both use it without importing each other.

/// One telemetry sample from the log subsystem.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Telemetry {
    /// Drone time of the sample, ms.
    pub timestamp_ms: u32,
    /// `pm.vbat`, V.
    pub battery_v: f32,
    /// `pm.state` (0 battery, 1 charging, 2 charged, 3 low power, 4 shutdown).
    pub power_state: i8,
    /// `supervisor.info`: bits as in [`crate::codec::supervisor_bits`].
    pub supervisor_bits: u16,
    /// The drone's own position estimate, `stateEstimateZ.x/y/z` (logged in mm), m.
    pub estimate_m: [f32; 3],
    /// The Kalman filter's position variances `kalman.varPX/varPY/varPZ`, m²: they fall
    /// and settle once the filter has converged on the external poses.
    pub position_variance_m2: [f32; 3],
}

impl Telemetry {
    /// What the supervisor says of arming, as [`crate::codec::supervisor_bits`] reads it.
    pub fn supervisor(&self) -> SupervisorInfo {
        use crate::codec::supervisor_bits as b;
        let on = |bit: u16| self.supervisor_bits & bit != 0;
        SupervisorInfo {
            can_be_armed: on(b::CAN_BE_ARMED),
            armed: on(b::IS_ARMED),
            auto_arming: on(b::IS_AUTO_ARMED),
            can_fly: on(b::CAN_FLY),
            flying: on(b::IS_FLYING),
            tumbled: on(b::IS_TUMBLED),
            locked: on(b::IS_LOCKED),
            crashed: on(b::IS_CRASHED),
            high_level_active: on(b::HL_CONTROL_ACTIVE),
            high_level_finished: on(b::HL_TRAJ_FINISHED),
        }
    }
}

/// What the supervisor reports (`supervisor.info`, as the firmware's `updateLogData`
/// computes it; firmware.md has the table).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SupervisorInfo {
    /// 0x0001: only in the state *pre-flight checks passed*, so clear on every armed drone
    /// (an auto-armed Crazyflie 2.1 reads 0x000E idle): it says "waiting for an arming
    /// request", not "able to fly".
    pub can_be_armed: bool,
    /// 0x0002: armed (auto-arming arms at boot).
    pub armed: bool,
    /// 0x0004: the build arms itself (`MOTORS_REQUIRE_ARMING` = n, the Crazyflie 2.1
    /// default).
    pub auto_arming: bool,
    /// 0x0008: the motors may run (ready to fly, flying, levelling out, landed).
    pub can_fly: bool,
    /// 0x0010: flying or levelling out; clears once the thrust has been idle for 2 s.
    pub flying: bool,
    /// The drone is upside down or on its side.
    pub tumbled: bool,
    /// Locked until rebooted (emergency stop, setpoint watchdog).
    pub locked: bool,
    /// Crashed: it needs a recovery request before it flies again.
    pub crashed: bool,
    /// 0x0100: the high-level commander is flying a trajectory (its landing included).
    pub high_level_active: bool,
    /// 0x0200: the high-level commander's trajectory has finished.
    pub high_level_finished: bool,
}

/// Variables of the telemetry block, in [`Telemetry`]'s order: 25 bytes, within the 26 a
/// log packet carries (hence the estimate as `stateEstimateZ`'s int16 millimetres, not
/// `stateEstimate`'s floats, which would need 31).
pub const TELEMETRY_VARIABLES: [&str; 9] = [
    "pm.vbat",
    "pm.state",
    "supervisor.info",
    "stateEstimateZ.x",
    "stateEstimateZ.y",
    "stateEstimateZ.z",
    "kalman.varPX",
    "kalman.varPY",
    "kalman.varPZ",
];

/// The battery's variables of the telemetry block: a firmware without the `pm` group (run as
/// a host process) flies without them (`DroneLink::start_telemetry`).
pub const BATTERY_VARIABLES: [&str; 2] = ["pm.vbat", "pm.state"];

/// Variables of the pose block, in [`PoseLogSample`]'s order.
pub const POSE_VARIABLES: [&str; 4] =
    ["stateEstimate.x", "stateEstimate.y", "stateEstimate.z", "stateEstimate.yaw"];

/// One sample of the drone's own pose estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseLogSample {
    /// Drone time of the sample, ms.
    pub timestamp_ms: u32,
    /// `stateEstimate.x/y/z`, m (NaN if the drone's TOC lacks one).
    pub position_m: [f32; 3],
    /// `stateEstimate.yaw`, converted from the firmware's degrees, rad.
    pub yaw_rad: f32,
}
