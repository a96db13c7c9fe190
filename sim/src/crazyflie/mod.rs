//! A simulated Crazyflie 2.1: the firmware's commander, supervisor and high-level commander
//! as a state machine over typed commands, driving a body with a credible flight response.
//!
//! Sans-IO and deterministic: every input carries `now` (time since boot, virtual), and
//! [`SimCrazyflie::advance`] integrates the body up to a given time in fixed 2 ms steps.
//! [`SimCrazyflie`] knows the firmware's behaviour, not its wire format: [`firmware`] is its
//! CRTP interface (rpf-link's codec; handshake, log and param tables of contents in [`toc`]),
//! which the transports ([`crate::loopback`], [`crate::udp`]) feed with bytes.
//!
//! What it models (firmware references in `docs/link.md`):
//! - States [`FlightState`]: idle (disarmed), armed, taking off, flying, landing, locked.
//!   With [`CrazyflieConfig::requires_arming`] false (the Crazyflie 2.1 default build) the
//!   drone boots armed.
//! - Commander priorities: a streamed setpoint overrides and disables the high-level
//!   commander until notify-setpoints-stop; high-level commands are ignored meanwhile.
//! - The setpoint watchdog, while airborne on streamed setpoints: after 500 ms without a
//!   setpoint it levels out (attitude level, height held); after 2 s it cuts the motors and
//!   locks until [`SimCrazyflie::reboot`]. Notify-setpoints-stop alone does not stop the
//!   watchdog (the old setpoint stays active), a following high-level command does.
//! - Emergency stop (and the emergency-stop watchdog, armed by its first keepalive and
//!   tripping after 1 s without one): motors off, locked.
//! - The high-level commander's take-off, land, go-to and stop ([`plan`]).
//! - External poses pull the state estimate towards the measurement; the controller acts
//!   on the estimate ([`dynamics`] for the response, its time constant and limits).
//!   `kalman.resetEstimation` puts the estimate on the origin with the filter's initial
//!   variances, which the poses then settle ([`estimator`], faults included). With
//!   [`CrazyflieConfig::onboard_positioning`] a simulated deck (Lighthouse, Loco) gives the
//!   filter the body's own position at 100 Hz instead, as CrazySim's firmware has it.
//! - The supervisor's arming verdict, with the faults a station must refuse to fly: a
//!   tumbled drone, one locked since an earlier emergency stop ([`SupervisorFault`]).
//! - A discharging battery ([`battery`]).

pub mod battery;
mod command;
pub mod dynamics;
pub mod estimator;
pub mod firmware;
pub mod plan;
pub mod toc;

use std::time::Duration;

use nalgebra::Vector3;

use battery::{Battery, BatteryConfig, PowerState};
pub use command::Command;
use dynamics::{Body, Drive};
use estimator::{Estimator, EstimatorFault};
use plan::Plan;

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
/// Height under which a finished landing counts as touched down, m.
const TOUCHDOWN_HEIGHT: f64 = 0.05;

/// The drone's flight state, as the supervisor reports it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FlightState {
    /// Disarmed: motors cannot spin.
    Idle,
    /// Armed on the ground (or falling with the motors off).
    Armed,
    /// Running a high-level take-off.
    TakingOff,
    /// Airborne under high-level or streamed control.
    Flying,
    /// Running a high-level landing.
    Landing,
    /// Motors off until reboot (emergency stop or setpoint watchdog).
    Locked,
}

/// Why a drone locked itself.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LockReason {
    /// An emergency stop was received.
    EmergencyStop,
    /// The emergency-stop watchdog missed its keepalive.
    EmergencyStopWatchdog,
    /// Streamed setpoints stopped for 2 s in flight.
    SetpointTimeout,
}

/// Settings of one simulated drone; the default is a stock Crazyflie 2.1 on a full cell.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct CrazyflieConfig {
    /// Whether the drone must be armed before flying (Kconfig `MOTORS_REQUIRE_ARMING`;
    /// `false` on a stock Crazyflie 2.1, which then arms itself).
    pub requires_arming: bool,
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

/// Integration steps between two fixes of the on-board positioning system: 5 × 2 ms, a
/// 100 Hz fix, about the rate a Lighthouse deck's sweeps give the filter.
pub const ONBOARD_FIX_STEPS: u32 = 5;

/// A state in which the supervisor will not let the drone fly.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SupervisorFault {
    /// Upside down or on its side: `supervisor.info` says tumbled, arming and take-off are
    /// refused.
    Tumbled,
    /// Locked by an emergency stop before this boot's station connected, until rebooted.
    Locked,
}

/// Who feeds the position controller.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Control {
    /// Nobody: motors off.
    None,
    /// The high-level commander, holding the end of its last plan once it finishes.
    HighLevel(Plan),
    /// A streamed setpoint received at the given time (seconds since boot).
    Streamed { drive: Drive, received_s: f64, level_out_z: Option<f64> },
}

/// One simulated Crazyflie.
#[derive(Clone, Debug)]
pub struct SimCrazyflie {
    config: CrazyflieConfig,
    body: Body,
    estimator: Estimator,
    battery: Battery,
    state: FlightState,
    control: Control,
    /// Streamed setpoints disabled the high-level commander (until notify-stop).
    high_level_disabled: bool,
    /// Time of the last emergency-stop keepalive once the watchdog is running.
    keepalive_s: Option<f64>,
    lock_reason: Option<LockReason>,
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
        let mut cf = Self {
            config,
            body: Body::at_rest(boot_position, 0.0),
            estimator: Estimator::new(config.estimator),
            battery: Battery::new(config.battery),
            state: FlightState::Idle,
            control: Control::None,
            high_level_disabled: false,
            keepalive_s: None,
            lock_reason: None,
            time_s: 0.0,
            boot_position,
            steps_since_fix: 0,
        };
        cf.boot();
        cf
    }

    fn boot(&mut self) {
        self.state = if self.config.requires_arming { FlightState::Idle } else { FlightState::Armed };
        self.control = Control::None;
        self.high_level_disabled = false;
        self.keepalive_s = None;
        self.lock_reason = None;
        self.estimator = Estimator::new(self.config.estimator);
        if self.config.supervisor == Some(SupervisorFault::Locked) {
            self.lock(LockReason::EmergencyStop);
        }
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

    /// Reboots the drone where it lies: clears a lock, keeps the battery and the body.
    pub fn reboot(&mut self, now: Duration) {
        self.advance(now);
        self.boot();
    }

    /// Acts on `command` received at `now` (integrating the body up to `now` first).
    /// Returns whether the firmware accepted it (an arming request's answer, a high-level
    /// command's return code). A command carrying a NaN or an infinity
    /// ([`Command::is_finite`]) is refused and changes nothing.
    pub fn handle(&mut self, now: Duration, command: Command) -> bool {
        self.advance(now);
        if !command.is_finite() {
            tracing::debug!(?command, "simulated Crazyflie refuses a non-finite command");
            return false;
        }
        let now_s = self.time_s;
        if self.state == FlightState::Locked {
            // A locked drone ignores everything until it reboots; its estimator runs on.
            if let Command::ExternalPosition(measured) = command {
                self.estimator.measure(self.body.position, measured);
                return true;
            }
            return false;
        }
        match command {
            Command::Arm(arm) => self.arm(arm),
            Command::EmergencyStop => {
                self.lock(LockReason::EmergencyStop);
                true
            }
            Command::EmergencyStopKeepalive => {
                self.keepalive_s = Some(now_s);
                true
            }
            Command::ExternalPosition(measured) => {
                self.estimator.measure(self.body.position, measured);
                true
            }
            Command::NotifySetpointsStop => {
                self.high_level_disabled = false;
                true
            }
            Command::Position { position, yaw } => {
                self.stream(Drive::Position { position, velocity: Vector3::zeros(), yaw }, now_s)
            }
            Command::Velocity { velocity, yaw_rate } => {
                self.stream(Drive::Velocity { velocity, hold_z: None, yaw_rate }, now_s)
            }
            Command::Hover { velocity_body: [vx, vy], yaw_rate, height } => {
                let (s, c) = self.body.yaw.sin_cos();
                let velocity = Vector3::new(c * vx - s * vy, s * vx + c * vy, 0.0);
                self.stream(Drive::Velocity { velocity, hold_z: Some(height), yaw_rate }, now_s)
            }
            Command::StopSetpoint => self.stream(Drive::MotorsOff, now_s),
            Command::Takeoff { height, yaw, duration_s } => {
                if self.state != FlightState::Armed || !self.body.on_floor() || self.tumbled() {
                    return false;
                }
                let from = self.reference_position();
                let to = Vector3::new(from.x, from.y, height);
                self.start_plan(to, yaw.unwrap_or(self.body.yaw), duration_s, false, FlightState::TakingOff)
            }
            Command::Land { height, yaw, duration_s } => {
                if !self.is_flying() {
                    return false;
                }
                let from = self.reference_position();
                let to = Vector3::new(from.x, from.y, height);
                self.start_plan(to, yaw.unwrap_or(self.body.yaw), duration_s, false, FlightState::Landing)
            }
            Command::GoTo { position, yaw, duration_s, relative, linear } => {
                if !self.is_flying() {
                    return false;
                }
                let (to, to_yaw) = if relative {
                    (self.reference_position() + position, self.body.yaw + yaw)
                } else {
                    (position, yaw)
                };
                self.start_plan(to, to_yaw, duration_s, linear, FlightState::Flying)
            }
            Command::HighLevelStop => {
                if self.high_level_disabled {
                    return false;
                }
                self.control = Control::None;
                if self.is_flying() {
                    self.state = FlightState::Armed;
                }
                true
            }
        }
    }

    fn arm(&mut self, arm: bool) -> bool {
        match (arm, self.state) {
            (true, _) if self.tumbled() => false,
            (true, FlightState::Idle) => {
                self.state = FlightState::Armed;
                true
            }
            (true, _) => true,
            (false, FlightState::Idle | FlightState::Armed) => {
                self.state = if self.config.requires_arming { FlightState::Idle } else { FlightState::Armed };
                self.control = Control::None;
                true
            }
            // The firmware refuses to disarm in flight.
            (false, _) => false,
        }
    }

    fn stream(&mut self, drive: Drive, now_s: f64) -> bool {
        if self.state == FlightState::Idle {
            return false;
        }
        self.high_level_disabled = true;
        self.control = Control::Streamed { drive, received_s: now_s, level_out_z: None };
        self.state = match drive {
            Drive::MotorsOff => FlightState::Armed,
            _ => FlightState::Flying,
        };
        true
    }

    fn start_plan(
        &mut self,
        to: Vector3<f64>,
        to_yaw: f64,
        duration_s: f64,
        linear: bool,
        state: FlightState,
    ) -> bool {
        // Finite inputs can still add up to a target beyond f64 (relative go-tos): refused.
        if self.high_level_disabled || !to.iter().all(|c| c.is_finite()) || !to_yaw.is_finite() {
            return false;
        }
        let plan =
            Plan::new(self.reference_position(), self.body.yaw, to, to_yaw, self.time_s, duration_s, linear);
        self.control = Control::HighLevel(plan);
        self.state = state;
        true
    }

    /// Where a new plan starts: the running plan's reference, so plans join smoothly, or
    /// the estimate when streamed setpoints had taken over (the firmware's planner then
    /// starts from the state).
    fn reference_position(&self) -> Vector3<f64> {
        match self.control {
            Control::HighLevel(plan) => plan.at(self.time_s).position,
            _ => self.estimate(),
        }
    }

    fn lock(&mut self, reason: LockReason) {
        self.state = FlightState::Locked;
        self.control = Control::None;
        self.lock_reason = Some(reason);
    }

    /// Integrates the body and runs the watchdogs up to `now`; earlier times are ignored.
    pub fn advance(&mut self, now: Duration) {
        let end = now.as_secs_f64();
        while self.time_s + dynamics::STEP <= end + 1e-9 {
            self.tick();
            self.time_s += dynamics::STEP;
        }
    }

    fn tick(&mut self) {
        let now_s = self.time_s;
        if let Some(last) = self.keepalive_s
            && self.state != FlightState::Locked
            && now_s - last > EMERGENCY_STOP_WATCHDOG.as_secs_f64()
        {
            self.lock(LockReason::EmergencyStopWatchdog);
        }
        let flying = self.is_flying();
        let height = self.estimate().z;
        if let Control::Streamed { received_s, ref mut level_out_z, drive } = self.control
            && flying
            && !matches!(drive, Drive::MotorsOff)
        {
            let age = now_s - received_s;
            if age > SHUTDOWN_AFTER.as_secs_f64() {
                self.lock(LockReason::SetpointTimeout);
            } else if age > LEVEL_OUT_AFTER.as_secs_f64() && level_out_z.is_none() {
                *level_out_z = Some(height);
            }
        }
        let drive = match self.control {
            Control::None => Drive::MotorsOff,
            Control::Streamed { level_out_z: Some(hold_z), .. } => Drive::LevelOut { hold_z },
            Control::Streamed { drive, .. } => drive,
            Control::HighLevel(plan) => {
                let r = plan.at(now_s);
                if plan.finished(now_s) {
                    self.finish_plan(&plan);
                }
                Drive::Position { position: r.position, velocity: r.velocity, yaw: r.yaw }
            }
        };
        let drive = if self.motors_on() { drive } else { Drive::MotorsOff };
        self.body.step(&drive, self.estimator.offset());
        self.estimator.predict(dynamics::STEP);
        if self.config.onboard_positioning {
            self.steps_since_fix += 1;
            if self.steps_since_fix >= ONBOARD_FIX_STEPS {
                self.steps_since_fix = 0;
                self.estimator.measure(self.body.position, self.body.position);
            }
        }
        self.battery.drain(dynamics::STEP, self.motors_on() && !matches!(drive, Drive::MotorsOff));
    }

    fn finish_plan(&mut self, plan: &Plan) {
        match self.state {
            FlightState::TakingOff => self.state = FlightState::Flying,
            FlightState::Landing if plan.target().z <= TOUCHDOWN_HEIGHT => {
                // Touched down: the firmware would idle the motors once landed.
                self.state = FlightState::Armed;
                self.control = Control::None;
            }
            _ => {}
        }
    }

    fn motors_on(&self) -> bool {
        !matches!(self.state, FlightState::Idle | FlightState::Locked)
            && !matches!(self.control, Control::None)
    }

    fn is_flying(&self) -> bool {
        matches!(self.state, FlightState::TakingOff | FlightState::Flying | FlightState::Landing)
    }

    /// The flight state.
    pub fn state(&self) -> FlightState {
        self.state
    }

    /// Why the drone locked, while locked.
    pub fn lock_reason(&self) -> Option<LockReason> {
        self.lock_reason
    }

    /// Whether the setpoint watchdog has levelled the drone out.
    pub fn is_leveling_out(&self) -> bool {
        matches!(self.control, Control::Streamed { level_out_z: Some(_), .. })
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

    /// The supervisor's state bitfield (bit meanings as in rpf-link's
    /// `codec::supervisor_bits`).
    pub fn supervisor_bits(&self) -> u16 {
        let locked = self.state == FlightState::Locked;
        let armed = !matches!(self.state, FlightState::Idle | FlightState::Locked);
        let high_level = matches!(self.control, Control::HighLevel(_));
        let finished = matches!(self.control, Control::HighLevel(p) if p.finished(self.time_s));
        let tumbled = self.tumbled();
        let bits = [
            (!locked && !tumbled, 0),
            (armed, 1),
            (!self.config.requires_arming, 2),
            (armed, 3),
            (self.is_flying(), 4),
            (tumbled, 5),
            (locked, 6),
            (high_level, 8),
            (finished, 9),
            (self.high_level_disabled, 10),
        ];
        bits.iter().filter(|(on, _)| *on).fold(0, |acc, (_, bit)| acc | (1 << bit))
    }
}

#[cfg(test)]
mod tests;
