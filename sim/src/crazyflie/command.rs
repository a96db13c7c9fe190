//! What the simulated firmware acts on.

use nalgebra::Vector3;

/// A command the firmware acts on, in SI units (yaw in radians) and the world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Command {
    /// Arm or disarm (supervisor).
    Arm(bool),
    /// Emergency stop: motors off, locked.
    EmergencyStop,
    /// Emergency-stop watchdog keepalive.
    EmergencyStopKeepalive,
    /// Streamed absolute position and yaw.
    Position {
        /// Position, m.
        position: Vector3<f64>,
        /// Yaw, rad.
        yaw: f64,
    },
    /// Streamed world-frame velocity.
    Velocity {
        /// Velocity, m/s.
        velocity: Vector3<f64>,
        /// Yaw rate, rad/s.
        yaw_rate: f64,
    },
    /// Streamed body-frame horizontal velocity at a height.
    Hover {
        /// Forward and leftward body velocity, m/s.
        velocity_body: [f64; 2],
        /// Yaw rate, rad/s.
        yaw_rate: f64,
        /// Height, m.
        height: f64,
    },
    /// Streamed stop setpoint: motors off.
    StopSetpoint,
    /// Hands control back to the high-level commander.
    NotifySetpointsStop,
    /// High-level take-off to an absolute height.
    Takeoff {
        /// Height, m.
        height: f64,
        /// Yaw, rad; `None` keeps the present yaw.
        yaw: Option<f64>,
        /// Duration, s.
        duration_s: f64,
    },
    /// High-level landing to an absolute height.
    Land {
        /// Height, m.
        height: f64,
        /// Yaw, rad; `None` keeps the present yaw.
        yaw: Option<f64>,
        /// Duration, s.
        duration_s: f64,
    },
    /// High-level go-to.
    GoTo {
        /// Target (or offset when `relative`), m.
        position: Vector3<f64>,
        /// Yaw (or yaw offset), rad.
        yaw: f64,
        /// Duration, s.
        duration_s: f64,
        /// Target relative to the present position.
        relative: bool,
        /// Constant-speed profile.
        linear: bool,
    },
    /// High-level stop: motors off.
    HighLevelStop,
    /// External position (mocap).
    ExternalPosition(Vector3<f64>),
}
