//! The payloads of the uplink packets: setpoints, packed poses, high-level, supervisor and
//! log-control commands.

/// Generic-commander setpoints (port 7 channel 0). Only type 7 takes yaw, in degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum CrtpSetpoint {
    /// Type 0: zero setpoint, motors stop.
    Stop,
    /// Type 7: absolute position and yaw, no velocity feed-forward.
    Position {
        /// Position, m.
        position_m: [f32; 3],
        /// Yaw, degrees.
        yaw_deg: f32,
    },
    /// Type 8: world-frame velocity.
    VelocityWorld {
        /// Velocity, m/s.
        velocity_mps: [f32; 3],
        /// Yaw rate, deg/s.
        yaw_rate_deg_s: f32,
    },
    /// Type 10: body-frame horizontal velocity at a height.
    Hover {
        /// Body-frame forward velocity, m/s.
        vx_body_mps: f32,
        /// Body-frame leftward velocity, m/s.
        vy_body_mps: f32,
        /// Yaw rate, deg/s.
        yaw_rate_deg_s: f32,
        /// Height above ground, m.
        z_distance_m: f32,
    },
}

/// One drone's position in a packed broadcast; the firmware keeps the item whose id is the
/// last byte of its radio address and treats the others as peers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PackedPosition {
    /// Last byte of the drone's radio address.
    pub id: u8,
    /// Position, m (millimetre resolution, ±32.767 m on the wire).
    pub position_m: [f32; 3],
}

/// One drone's pose in a packed broadcast.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PackedPose {
    /// Last byte of the drone's radio address.
    pub id: u8,
    /// Position, m (millimetre resolution, ±32.767 m on the wire).
    pub position_m: [f32; 3],
    /// Attitude `[x, y, z, w]`, sent compressed to 32 bits ([`super::quat::compress`]).
    pub quat_xyzw: [f32; 4],
}

/// High-level commander commands (port 8; yaw in radians here). A group mask of 0 means
/// every drone; otherwise the drone acts if it shares a bit with `hlCommander.groupmask`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum HighLevel {
    /// Id 0: set the drone's group mask (deprecated in favour of the param).
    SetGroupMask {
        /// The new mask.
        group_mask: u8,
    },
    /// Id 3: stop the plan, motors off.
    Stop {
        /// Groups addressed.
        group_mask: u8,
    },
    /// Id 7 (TAKEOFF_2): rise to an absolute height.
    Takeoff {
        /// Groups addressed.
        group_mask: u8,
        /// Absolute target height, m.
        height_m: f32,
        /// Target yaw, rad (ignored when `use_current_yaw`).
        yaw_rad: f32,
        /// Keep the present yaw.
        use_current_yaw: bool,
        /// Duration of the manoeuvre, s.
        duration_s: f32,
    },
    /// Id 8 (LAND_2): descend to an absolute height.
    Land {
        /// Groups addressed.
        group_mask: u8,
        /// Absolute target height, m.
        height_m: f32,
        /// Target yaw, rad (ignored when `use_current_yaw`).
        yaw_rad: f32,
        /// Keep the present yaw.
        use_current_yaw: bool,
        /// Duration of the manoeuvre, s.
        duration_s: f32,
    },
    /// Id 12 (GO_TO_2): fly to a point.
    GoTo {
        /// Groups addressed.
        group_mask: u8,
        /// Target relative to the present position.
        relative: bool,
        /// Straight-line (linear) rather than smooth polynomial profile.
        linear: bool,
        /// Target, m.
        position_m: [f32; 3],
        /// Target yaw, rad.
        yaw_rad: f32,
        /// Duration, s.
        duration_s: f32,
    },
}

/// Supervisor commands (port 9 channel 1) and queries (channel 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum SupervisorCommand {
    /// `[0x01, arm]`: arm or disarm; answered with the arming state.
    Arm {
        /// Arm (true) or disarm.
        arm: bool,
    },
    /// `[0x02]`: recover from a crash.
    RecoverCrash,
    /// `[0x03]`: emergency stop; the drone locks until rebooted. The deprecated port 6
    /// channel 1 `[0x03]` is [`super::Uplink::LegacyEmergencyStop`].
    EmergencyStop,
    /// `[0x04]`: emergency-stop watchdog keepalive; after the first, the drone stops itself
    /// when 1000 ms pass without one. Port 6 channel 1 `[0x04]` is
    /// [`super::Uplink::LegacyEmergencyStopWatchdog`].
    EmergencyStopWatchdog,
    /// `[0x0C]` on channel 0: asks for the 16-bit state bitfield.
    GetStateBitfield,
}

/// Log block control (port 5 channel 1); every command is answered with
/// [`super::Downlink::LogControlAck`].
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum LogControl {
    /// `[0x06, block, vars…]`: create a block (crazyflie-lib sends it empty, then appends).
    CreateBlock {
        /// Block id chosen by the host.
        block: u8,
        /// Variables to log.
        variables: heapless::Vec<LogVariable, 9>,
    },
    /// `[0x07, block, vars…]`: add variables to a block.
    AppendBlock {
        /// Block id.
        block: u8,
        /// Variables to add.
        variables: heapless::Vec<LogVariable, 9>,
    },
    /// `[0x02, block]`: delete a block.
    DeleteBlock {
        /// Block id.
        block: u8,
    },
    /// `[0x03, block, period]`: start streaming a block.
    StartBlock {
        /// Block id.
        block: u8,
        /// Period in units of 10 ms.
        period_10ms: u8,
    },
    /// `[0x04, block]`: stop streaming a block.
    StopBlock {
        /// Block id.
        block: u8,
    },
    /// `[0x05]`: delete every block.
    Reset,
}

/// A variable in a log block request: its TOC index and the type byte (low nibble the
/// storage type of the TOC, high nibble an optional type to convert to, 0 = same).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LogVariable {
    /// Type byte as sent.
    pub log_type: u8,
    /// Log TOC index.
    pub id: u16,
}
