//! What the simulated firmware acts on.

use nalgebra::Vector3;

/// A command the firmware acts on, in SI units (yaw in radians) and the world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FirmwareCommand {
    /// Arm or disarm (supervisor).
    Arm(bool),
    /// Emergency stop by packet (supervisor port 9 `[0x03]` or localization port 6 type 3):
    /// motors off, locked until reboot.
    EmergencyStop,
    /// Param `stabilizer.stop` written: nonzero is an emergency stop as long as it stays so.
    StopParam(bool),
    /// Crash recovery request (supervisor `[0x02]` or platform `[0x02]`).
    RecoverCrash,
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
    /// High-level stop: the planner idles, motors off.
    HighLevelStop,
    /// External position (mocap).
    ExternalPosition(Vector3<f64>),
}

impl FirmwareCommand {
    /// Whether every number the command carries is finite (a `None` yaw carries none).
    /// [`super::SimCrazyflie::handle`] refuses a command that is not, so a NaN or an
    /// infinity never reaches the drone's state.
    pub fn is_finite(&self) -> bool {
        let all = |v: &Vector3<f64>| v.iter().all(|c| c.is_finite());
        let yaw_ok = |yaw: Option<f64>| yaw.is_none_or(f64::is_finite);
        match *self {
            FirmwareCommand::Arm(_)
            | FirmwareCommand::StopParam(_)
            | FirmwareCommand::RecoverCrash
            | FirmwareCommand::EmergencyStop
            | FirmwareCommand::EmergencyStopKeepalive
            | FirmwareCommand::StopSetpoint
            | FirmwareCommand::NotifySetpointsStop
            | FirmwareCommand::HighLevelStop => true,
            FirmwareCommand::Position { position, yaw } => all(&position) && yaw.is_finite(),
            FirmwareCommand::Velocity { velocity, yaw_rate } => all(&velocity) && yaw_rate.is_finite(),
            FirmwareCommand::Hover { velocity_body: [vx, vy], yaw_rate, height } => {
                [vx, vy, yaw_rate, height].iter().all(|c| c.is_finite())
            }
            FirmwareCommand::Takeoff { height, yaw, duration_s }
            | FirmwareCommand::Land { height, yaw, duration_s } => {
                height.is_finite() && yaw_ok(yaw) && duration_s.is_finite()
            }
            FirmwareCommand::GoTo { position, yaw, duration_s, .. } => {
                all(&position) && yaw.is_finite() && duration_s.is_finite()
            }
            FirmwareCommand::ExternalPosition(position) => all(&position),
        }
    }
}
