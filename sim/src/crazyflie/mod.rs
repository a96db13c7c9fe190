//! A simulated Crazyflie: the stock firmware's supervisor, commander and high-level
//! commander as state machines over typed commands, driving a body with a credible flight
//! response.
//!
//! Sans-IO and deterministic: every input carries `now` (time since boot, virtual), and
//! [`SimCrazyflie::advance`] integrates the body up to a given time in fixed 2 ms steps.
//! [`SimCrazyflie`] knows the firmware's behaviour, not its wire format: [`firmware`] is its
//! CRTP interface (rpf-link's codec; handshake, log and param tables of contents in [`toc`]),
//! which the transports ([`crate::loopback`], [`crate::udp`]) feed with bytes.
//!
//! What it models, each part from the firmware's source (docs/simulators.md, "The firmware
//! model"):
//! - [`supervisor`]: the supervisor's state machine at 25 Hz, arming (auto-arming or
//!   arming-required builds), is-flying with its 2 s thrust hysteresis, the commander
//!   watchdog (level out after 500 ms, free fall into `Locked` after 2 s in flight), the
//!   emergency stop and its watchdog, crash, pre-flight and landing timeouts, and
//!   `supervisor.info` as `updateLogData` computes it.
//! - The commander's setpoint priorities (`commander.c`, `commanderSetSetpoint`): a
//!   streamed setpoint outranks the high-level commander and disables it; notify-setpoint-
//!   stop relaxes the priority, and the high-level commander's next setpoint takes over.
//!   Low-level setpoints are refused while the supervisor does not let the motors run.
//! - [`high_level`]: the planner's state (idle, flying, landing, disabled) and its take-off,
//!   land, go-to and stop ([`plan`]); a finished landing idles the planner, which stops the
//!   motors wherever the drone is.
//! - [`release`]: which release the drone runs ([`FirmwareRelease`]), which decides its
//!   protocol version, ports, log groups and a few supervisor rules.
//! - External poses pull the state estimate towards the measurement; the controller acts
//!   on the estimate ([`dynamics`], [`estimator`]). With
//!   [`CrazyflieConfig::onboard_positioning`] a simulated deck gives the filter the body's
//!   own position at 100 Hz instead, as CrazySim's firmware has it.
//! - Faults a station must handle ([`SupervisorFault`]) and a discharging battery
//!   ([`battery`]).

pub mod battery;
mod command;
pub mod dynamics;
pub mod estimator;
pub mod firmware;
pub mod high_level;
mod lock_text;
pub mod plan;
pub mod release;
pub mod supervisor;
pub mod toc;

use std::time::Duration;

use nalgebra::Vector3;

use battery::{Battery, BatteryConfig, PowerState};
pub use command::FirmwareCommand;
use dynamics::{Body, Drive};
use estimator::{Estimator, EstimatorFault};
use high_level::{From, HighLevelCommander, HighLevelOutput, PlannerState, ret};
pub use release::{Arming, FirmwareBuild, FirmwareRelease, UnknownFirmware};
pub use supervisor::FirmwareSupervisorState;
use supervisor::{FirmwareSupervisor, FreeFallCause, Inputs};

/// Setpoint age after which the firmware levels out (`COMMANDER_WDT_TIMEOUT_STABILIZE`).
pub const LEVEL_OUT_AFTER: Duration = Duration::from_millis(500);
/// Setpoint age after which the firmware cuts the motors and locks
/// (`COMMANDER_WDT_TIMEOUT_SHUTDOWN`).
pub const SHUTDOWN_AFTER: Duration = Duration::from_millis(2000);
/// Keepalive period the emergency-stop watchdog demands once started.
pub const EMERGENCY_STOP_WATCHDOG: Duration = Duration::from_millis(1000);
/// Share of the innovation an external pose corrects in the estimate. The firmware's
/// Kalman filter trusts mocap strongly (`locSrv.extPosStdDev` 0.01 m); one half per
/// measurement converges within a few frames at 100 Hz without modelling the filter.
pub const EXTERNAL_POSE_GAIN: f64 = 0.5;

/// The drone's flight, coarsely: what the body and motors do. The supervisor's own state
/// is [`SimCrazyflie::supervisor_state`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FlightState {
    /// Disarmed: motors cannot spin.
    Idle,
    /// Armed, motors off (on the ground, or falling).
    Armed,
    /// Running a high-level take-off.
    TakingOff,
    /// Motors running under high-level or streamed control.
    Flying,
    /// Running a high-level landing.
    Landing,
    /// Motors off until reboot (emergency stop, setpoint watchdog, or on old releases a
    /// disarm in flight).
    Locked,
    /// Crashed (tumbled in flight): motors off until a crash-recovery request.
    Crashed,
}

/// Why a drone locked itself.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LockReason {
    /// An emergency stop was received (packet or param).
    EmergencyStop,
    /// The emergency-stop watchdog missed its keepalive.
    EmergencyStopWatchdog,
    /// Streamed setpoints stopped for 2 s in flight.
    SetpointTimeout,
    /// Tumbled while levelling out, or disarmed in flight on a release before 2025.02.
    FreeFall,
}

/// Settings of one simulated drone; the default is a stock Crazyflie 2.1 on firmware
/// 2026.08, on a full cell.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct CrazyflieConfig {
    /// Whether the drone must be armed before flying (Kconfig `MOTORS_REQUIRE_ARMING`;
    /// `false` on a stock Crazyflie 2.1, which then arms itself).
    pub requires_arming: bool,
    /// The firmware release it runs.
    pub release: FirmwareRelease,
    /// Battery settings.
    pub battery: BatteryConfig,
    /// A fault of the position estimator.
    pub estimator: EstimatorFault,
    /// A supervisor fault present from boot.
    pub supervisor: Option<SupervisorFault>,
    /// An on-board positioning system (a Lighthouse deck, Loco anchors, CrazySim's own
    /// pose): the estimator measures the body's position itself every
    /// [`ONBOARD_FIX_STEPS`] integration steps, so the drone flies without external poses
    /// (`[mocap] source = "onboard"`). External poses are still fused when they come.
    pub onboard_positioning: bool,
}

impl CrazyflieConfig {
    /// The default drone running `build`.
    pub fn with_firmware(build: FirmwareBuild) -> Self {
        Self { requires_arming: build.arming == Arming::Required, release: build.release, ..Self::default() }
    }

    /// The build this drone runs.
    pub fn firmware(&self) -> FirmwareBuild {
        let build = FirmwareBuild::new(self.release);
        if self.requires_arming { build.arming_required() } else { build }
    }
}

/// Integration steps between two fixes of the on-board positioning system: 5 × 2 ms, a
/// 100 Hz fix, about the rate a Lighthouse deck's sweeps give the filter.
pub const ONBOARD_FIX_STEPS: u32 = 5;

/// A drone the station must handle with care.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SupervisorFault {
    /// Upside down or on its side: the tumble condition holds, so the pre-flight checks
    /// never pass (`supervisor.info` 0x20), arming and flying are refused.
    Tumbled,
    /// Locked by an emergency stop before this boot's station connected, until rebooted.
    Locked,
    /// Crashed before the station connected (state `Crashed`, 0x80): flies again only after
    /// a crash-recovery request.
    Crashed,
    /// Its emergency stop does nothing: packets (port 9, port 6), the param
    /// `stabilizer.stop` and the emergency-stop watchdog are all ignored, the motors keep
    /// running (the station's unconfirmed-stop path).
    IgnoresEmergencyStop,
    /// Its emergency-stop packets (port 9 and port 6) are lost, the param
    /// `stabilizer.stop` still stops it (the station's retry by the other means).
    IgnoresEmergencyStopPackets,
}

/// `COMMANDER_PRIORITY_*`: who may replace the commander's setpoint.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Priority {
    /// `COMMANDER_PRIORITY_DISABLE`: after notify-setpoint-stop, anyone may.
    Disable,
    /// `COMMANDER_PRIORITY_HIGHLEVEL`.
    HighLevel,
    /// `COMMANDER_PRIORITY_CRTP`: streamed setpoints.
    Crtp,
}

/// The commander's active setpoint (`commanderSetSetpoint`, `commanderGetSetpoint`).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Setpoint {
    drive: Drive,
    stamp_s: f64,
    priority: Priority,
}

/// One simulated Crazyflie.
#[derive(Clone, Debug)]
pub struct SimCrazyflie {
    config: CrazyflieConfig,
    body: Body,
    estimator: Estimator,
    battery: Battery,
    supervisor: FirmwareSupervisor,
    high_level: HighLevelCommander,
    setpoint: Setpoint,
    /// Height the level-out holds when the setpoint has no absolute height.
    level_out_z: Option<f64>,
    /// Integrated up to here, s since boot.
    time_s: f64,
    boot_position: Vector3<f64>,
    /// Integration steps since the on-board positioning system's last fix.
    steps_since_fix: u32,
}

impl SimCrazyflie {
    /// A drone at rest on the floor below `position`, booted at time 0.
    pub fn new(config: CrazyflieConfig, position: Vector3<f64>) -> Self {
        let boot_position = Vector3::new(position.x, position.y, position.z.max(0.0));
        let arming = if config.requires_arming { Arming::Required } else { Arming::Auto };
        let mut cf = Self {
            config,
            body: Body::at_rest(boot_position, 0.0),
            estimator: Estimator::new(config.estimator),
            battery: Battery::new(config.battery),
            supervisor: FirmwareSupervisor::new(config.release.supervisor_rules(), arming),
            high_level: HighLevelCommander::default(),
            setpoint: Setpoint { drive: Drive::MotorsOff, stamp_s: 0.0, priority: Priority::Disable },
            level_out_z: None,
            time_s: 0.0,
            boot_position,
            steps_since_fix: 0,
        };
        cf.boot();
        match config.supervisor {
            Some(SupervisorFault::Locked) => cf.supervisor.force(FirmwareSupervisorState::Locked),
            Some(SupervisorFault::Crashed) => cf.supervisor.force(FirmwareSupervisorState::Crashed),
            _ => {}
        }
        cf
    }

    /// The firmware's boot: a fresh supervisor, commander and planner, the supervisor run
    /// until it settles (an auto-arming build is armed by the time a client connects).
    fn boot(&mut self) {
        let arming = if self.config.requires_arming { Arming::Required } else { Arming::Auto };
        self.supervisor = FirmwareSupervisor::new(self.config.release.supervisor_rules(), arming);
        self.high_level = HighLevelCommander::default();
        self.setpoint =
            Setpoint { drive: Drive::MotorsOff, stamp_s: self.time_s, priority: Priority::Disable };
        self.level_out_z = None;
        self.estimator = Estimator::new(self.config.estimator);
        let inputs = Inputs { thrust_over_idle: false, tumbled: self.tumbled(), setpoint_age_s: 0.0 };
        self.supervisor.settle_at_boot(inputs);
    }

    /// `kalman.resetEstimation`: the estimate restarts on the origin with the filter's
    /// initial variances ([`estimator`]).
    pub fn reset_estimator(&mut self, now: Duration) {
        self.advance(now);
        self.estimator.reset(self.body.position);
    }

    fn tumbled(&self) -> bool {
        self.config.supervisor == Some(SupervisorFault::Tumbled)
    }

    /// Reboots the drone where it lies: clears a lock or a crash, keeps the battery and the
    /// body.
    pub fn reboot(&mut self, now: Duration) {
        self.advance(now);
        self.boot();
    }

    /// Acts on `command` received at `now` (integrating the body up to `now` first).
    /// Returns whether the firmware accepted it (an arming request's answer, a high-level
    /// command's return code of 0). A command carrying a NaN or an infinity
    /// ([`FirmwareCommand::is_finite`]) is refused and changes nothing.
    pub fn handle(&mut self, now: Duration, command: FirmwareCommand) -> bool {
        match command {
            FirmwareCommand::Takeoff { .. }
            | FirmwareCommand::Land { .. }
            | FirmwareCommand::GoTo { .. }
            | FirmwareCommand::HighLevelStop => self.high_level_command(now, command) == ret::OK,
            _ => self.low_level(now, command),
        }
    }

    fn low_level(&mut self, now: Duration, command: FirmwareCommand) -> bool {
        self.advance(now);
        if !command.is_finite() {
            tracing::debug!(?command, "simulated Crazyflie refuses a non-finite command");
            return false;
        }
        let now_s = self.time_s;
        let deaf = self.config.supervisor == Some(SupervisorFault::IgnoresEmergencyStop);
        let deaf_packets =
            deaf || self.config.supervisor == Some(SupervisorFault::IgnoresEmergencyStopPackets);
        match command {
            FirmwareCommand::Arm(arm) => self.supervisor.request_arming(arm),
            FirmwareCommand::RecoverCrash => self.supervisor.request_crash_recovery(self.tumbled()),
            FirmwareCommand::EmergencyStop if deaf_packets => true,
            FirmwareCommand::EmergencyStop => {
                self.supervisor.emergency_stop();
                true
            }
            FirmwareCommand::StopParam(_) if deaf => true,
            FirmwareCommand::StopParam(stop) => {
                self.supervisor.set_stop_param(stop);
                true
            }
            FirmwareCommand::EmergencyStopKeepalive if deaf => true,
            FirmwareCommand::EmergencyStopKeepalive => {
                self.supervisor.keepalive(now_s);
                true
            }
            FirmwareCommand::ExternalPosition(measured) => {
                self.estimator.measure(self.body.position, measured);
                true
            }
            FirmwareCommand::NotifySetpointsStop => {
                // `commanderRelaxPriority`: the high-level commander may take over.
                self.setpoint.priority = Priority::Disable;
                self.feed_high_level();
                true
            }
            FirmwareCommand::Position { position, yaw } => {
                self.stream(Drive::Position { position, velocity: Vector3::zeros(), yaw })
            }
            FirmwareCommand::Velocity { velocity, yaw_rate } => {
                self.stream(Drive::Velocity { velocity, hold_z: None, yaw_rate })
            }
            FirmwareCommand::Hover { velocity_body: [vx, vy], yaw_rate, height } => {
                let (s, c) = self.body.yaw.sin_cos();
                let velocity = Vector3::new(c * vx - s * vy, s * vx + c * vy, 0.0);
                self.stream(Drive::Velocity { velocity, hold_z: Some(height), yaw_rate })
            }
            FirmwareCommand::StopSetpoint => self.stream(Drive::MotorsOff),
            FirmwareCommand::Takeoff { .. }
            | FirmwareCommand::Land { .. }
            | FirmwareCommand::GoTo { .. }
            | FirmwareCommand::HighLevelStop => false,
        }
    }

    /// A high-level command: its return code as the firmware answers it (0 planned, 1
    /// refused by the planner, `EBUSY` while the supervisor blocks the high-level
    /// commander, `EINVAL` for a non-finite value or a negative duration).
    pub fn high_level_command(&mut self, now: Duration, command: FirmwareCommand) -> u8 {
        const EINVAL: u8 = 22;
        self.advance(now);
        let duration_s = match command {
            FirmwareCommand::Takeoff { duration_s, .. }
            | FirmwareCommand::Land { duration_s, .. }
            | FirmwareCommand::GoTo { duration_s, .. } => duration_s,
            _ => 0.0,
        };
        if !command.is_finite() || duration_s < 0.0 {
            tracing::debug!(?command, "simulated Crazyflie refuses a high-level command");
            return EINVAL;
        }
        if !self.supervisor.motors_allowed() {
            return ret::EBUSY;
        }
        let now_s = self.time_s;
        let state = From { position: self.estimate(), yaw: self.body.yaw };
        let from = self.high_level.start(now_s, state);
        let code = match command {
            FirmwareCommand::Takeoff { height, yaw, duration_s } => {
                self.high_level.takeoff(now_s, from, height, yaw.unwrap_or(from.yaw), duration_s)
            }
            FirmwareCommand::Land { height, yaw, duration_s } => {
                self.high_level.land(now_s, from, height, yaw.unwrap_or(from.yaw), duration_s)
            }
            FirmwareCommand::GoTo { position, yaw, duration_s, relative, linear } => {
                let (to, to_yaw) =
                    if relative { (from.position + position, from.yaw + yaw) } else { (position, yaw) };
                // Finite inputs can still add up to a target beyond f64 (relative go-tos).
                if !to.iter().all(|c| c.is_finite()) || !to_yaw.is_finite() {
                    return EINVAL;
                }
                self.high_level.go_to(now_s, from, to, to_yaw, duration_s, linear)
            }
            FirmwareCommand::HighLevelStop => {
                self.high_level.stop();
                ret::OK
            }
            _ => return EINVAL,
        };
        self.feed_high_level();
        code
    }

    /// A streamed setpoint (`COMMANDER_PRIORITY_CRTP`): refused while the supervisor does
    /// not let the motors run (`crtpCommanderBlock`); otherwise it takes over and disables
    /// the high-level commander (`commanderSetSetpoint`).
    fn stream(&mut self, drive: Drive) -> bool {
        if !self.supervisor.motors_allowed() {
            return false;
        }
        self.setpoint = Setpoint { drive, stamp_s: self.time_s, priority: Priority::Crtp };
        self.level_out_z = None;
        self.high_level.disable();
        true
    }

    /// The high-level commander's setpoint of this instant, as the stabilizer loop hands it
    /// to the commander at `COMMANDER_PRIORITY_HIGHLEVEL` (a streamed setpoint outranks it).
    fn feed_high_level(&mut self) {
        let drive = match self.high_level.output(self.time_s) {
            HighLevelOutput::Nothing => return,
            HighLevelOutput::Null => Drive::MotorsOff,
            HighLevelOutput::Reference(r) => {
                Drive::Position { position: r.position, velocity: r.velocity, yaw: r.yaw }
            }
        };
        if self.setpoint.priority <= Priority::HighLevel {
            self.setpoint = Setpoint { drive, stamp_s: self.time_s, priority: Priority::HighLevel };
        }
    }

    /// Integrates the body and runs the supervisor up to `now`; earlier times are ignored.
    pub fn advance(&mut self, now: Duration) {
        let end = now.as_secs_f64();
        while self.time_s + dynamics::STEP <= end + 1e-9 {
            self.tick();
            self.time_s += dynamics::STEP;
        }
    }

    fn tick(&mut self) {
        self.feed_high_level();
        let inputs = Inputs {
            thrust_over_idle: self.motors_running(),
            tumbled: self.tumbled(),
            setpoint_age_s: self.time_s - self.setpoint.stamp_s,
        };
        self.supervisor.update(self.time_s, inputs);
        let drive = self.drive();
        self.body.step(&drive, self.estimator.offset());
        self.estimator.predict(dynamics::STEP);
        if self.config.onboard_positioning {
            self.steps_since_fix += 1;
            if self.steps_since_fix >= ONBOARD_FIX_STEPS {
                self.steps_since_fix = 0;
                self.estimator.measure(self.body.position, self.body.position);
            }
        }
        self.battery.drain(dynamics::STEP, !matches!(drive, Drive::MotorsOff));
    }

    /// `supervisorOverrideSetpoint`: the setpoint flown in this state.
    fn drive(&mut self) -> Drive {
        match self.supervisor.state() {
            FirmwareSupervisorState::ReadyToFly
            | FirmwareSupervisorState::Flying
            | FirmwareSupervisorState::Landed => {
                self.level_out_z = None;
                self.setpoint.drive
            }
            FirmwareSupervisorState::WarningLevelOut => {
                // Level attitude, "keep Z as it is": the setpoint's height, or the height
                // the level-out began at when the setpoint has none.
                let height = self.estimate().z;
                let hold_z = match self.setpoint.drive {
                    Drive::MotorsOff => return Drive::MotorsOff,
                    Drive::Position { position, .. } => position.z,
                    Drive::Velocity { hold_z: Some(z), .. } | Drive::LevelOut { hold_z: z } => z,
                    Drive::Velocity { hold_z: None, .. } => *self.level_out_z.get_or_insert(height),
                };
                Drive::LevelOut { hold_z }
            }
            _ => Drive::MotorsOff,
        }
    }

    /// Whether a motor runs above idle: the motors are allowed and the setpoint is not the
    /// null one.
    fn motors_running(&self) -> bool {
        let allowed = self.supervisor.motors_allowed();
        allowed && !matches!(self.setpoint.drive, Drive::MotorsOff)
    }

    /// The flight, coarsely ([`FlightState`]).
    pub fn state(&self) -> FlightState {
        match self.supervisor.state() {
            FirmwareSupervisorState::ExceptFreeFall | FirmwareSupervisorState::Locked => {
                return FlightState::Locked;
            }
            FirmwareSupervisorState::Crashed => return FlightState::Crashed,
            _ => {}
        }
        if !self.supervisor.is_armed() {
            return FlightState::Idle;
        }
        let high_level_flies = self.setpoint.priority <= Priority::HighLevel;
        if high_level_flies && self.high_level.is_taking_off(self.time_s) {
            FlightState::TakingOff
        } else if high_level_flies && self.high_level.state() == PlannerState::Landing {
            FlightState::Landing
        } else if self.motors_running() {
            FlightState::Flying
        } else {
            FlightState::Armed
        }
    }

    /// The supervisor's state.
    pub fn supervisor_state(&self) -> FirmwareSupervisorState {
        self.supervisor.state()
    }

    /// The high-level commander's planner state.
    pub fn planner_state(&self) -> PlannerState {
        self.high_level.state()
    }

    /// Why the drone locked, while locked.
    pub fn lock_reason(&self) -> Option<LockReason> {
        if self.state() != FlightState::Locked {
            return None;
        }
        Some(match self.supervisor.free_fall_cause()? {
            FreeFallCause::EmergencyStop => LockReason::EmergencyStop,
            FreeFallCause::EmergencyStopWatchdog => LockReason::EmergencyStopWatchdog,
            FreeFallCause::SetpointTimeout => LockReason::SetpointTimeout,
            FreeFallCause::Tumbled | FreeFallCause::Disarmed => LockReason::FreeFall,
        })
    }

    /// Whether the setpoint watchdog has levelled the drone out.
    pub fn is_leveling_out(&self) -> bool {
        self.supervisor.state() == FirmwareSupervisorState::WarningLevelOut
    }

    /// A gust (or a hand) moves the drone by `displacement` at `now`, instantly. Its state
    /// estimate moves with it (the external poses keep it on the truth), so the controller
    /// then flies it back towards its setpoint, as a real one does.
    pub fn push(&mut self, now: Duration, displacement: Vector3<f64>) {
        self.advance(now);
        if displacement.iter().all(|c| c.is_finite()) {
            self.body.position += displacement;
            self.body.position.z = self.body.position.z.max(0.0);
        }
    }

    /// True position, m.
    pub fn position(&self) -> Vector3<f64> {
        self.body.position
    }

    /// True velocity, m/s.
    pub fn velocity(&self) -> Vector3<f64> {
        self.body.velocity
    }

    /// Yaw, rad.
    pub fn yaw(&self) -> f64 {
        self.body.yaw
    }

    /// The state estimate's position (what `stateEstimate.x/y/z` log), m.
    pub fn estimate(&self) -> Vector3<f64> {
        self.body.position + self.estimator.offset()
    }

    /// The Kalman filter's position variances (what `kalman.varPX/varPY/varPZ` log), m².
    pub fn position_variance_m2(&self) -> [f64; 3] {
        self.estimator.variance_m2()
    }

    /// Where the drone booted.
    pub fn boot_position(&self) -> Vector3<f64> {
        self.boot_position
    }

    /// Integrated up to this time since boot.
    pub fn time(&self) -> Duration {
        Duration::from_secs_f64(self.time_s)
    }

    /// Battery voltage (`pm.vbat`), V.
    pub fn battery_voltage(&self) -> f64 {
        self.battery.voltage()
    }

    /// `pm.state`.
    pub fn power_state(&self) -> PowerState {
        self.battery.state()
    }

    /// The settings it was built with.
    pub fn config(&self) -> &CrazyflieConfig {
        &self.config
    }

    /// `supervisor.info` as the release computes it (`updateLogData`): the high-level
    /// commander's bits only on releases that have them.
    pub fn supervisor_bits(&self) -> u16 {
        let high_level =
            if self.config.release.has_high_level_info() { self.high_level.info(self.time_s) } else { 0 };
        self.supervisor.info(high_level)
    }
}

#[cfg(test)]
mod tests;
