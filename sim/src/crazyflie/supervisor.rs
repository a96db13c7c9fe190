//! The supervisor as the firmware has it: a state machine over condition bits, run at
//! 25 Hz, with the arming and crash flags and the `supervisor.info` bitfield.
//!
//! Written from bitcraze/crazyflie-firmware `src/modules/src/supervisor.c` (conditions in
//! `updateAndPopulateConditions`, the side effects of a transition in
//! `postTransitionActions`, the bitfield in `updateLogData`, motors in
//! `supervisorAreMotorsAllowedToRun`) and `supervisor_state_machine.c` (the transition
//! lists, first match wins; `supervisorStateUpdate`). Rules that changed between releases
//! are [`SupervisorRules`]. Sans-IO: time is seconds since boot, passed in.

use super::release::{Arming, SupervisorRules};

/// The supervisor's period: `RATE_SUPERVISOR` is `RATE_25_HZ`.
pub const UPDATE_PERIOD_S: f64 = 0.04;
/// `IS_FLYING_HYSTERESIS_THRESHOLD`: the drone counts as flying until 2 s after the last
/// motor thrust above idle (`isFlyingCheck`).
pub const IS_FLYING_HYSTERESIS_S: f64 = 2.0;
/// `COMMANDER_WDT_TIMEOUT_STABILIZE`: setpoint age that levels the drone out.
pub const WDT_WARNING_S: f64 = 0.5;
/// `COMMANDER_WDT_TIMEOUT_SHUTDOWN`: setpoint age that cuts the motors in flight.
pub const WDT_TIMEOUT_S: f64 = 2.0;
/// `DEFAULT_EMERGENCY_STOP_WATCHDOG_TIMEOUT`: keepalive period once the watchdog runs.
pub const ESTOP_WATCHDOG_S: f64 = 1.0;
/// `PREFLIGHT_TIMEOUT_MS` (param `supervisor.prefltTimeout`): armed and not flying.
pub const PREFLIGHT_TIMEOUT_S: f64 = 30.0;
/// `LANDING_TIMEOUT_MS` (param `supervisor.landedTimeout`): landed before disarming.
pub const LANDING_TIMEOUT_S: f64 = 3.0;

/// `supervisorState_t`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FirmwareSupervisorState {
    /// Pre-flight checks not passed (tumbled, or just booted or reset).
    PreFlChecksNotPassed,
    /// Pre-flight checks passed: the one state that can be armed.
    PreFlChecksPassed,
    /// Armed, motors allowed, not flying yet.
    ReadyToFly,
    /// Flying: thrust above idle within the last 2 s.
    Flying,
    /// Landed, still armed until the landing timeout.
    Landed,
    /// Disarming, back to the pre-flight checks.
    Reset,
    /// The setpoint is older than 500 ms in flight: level out, hold height.
    WarningLevelOut,
    /// Motors off, on the way to `Locked`.
    ExceptFreeFall,
    /// Motors off until reboot.
    Locked,
    /// Tumbled in flight: motors off until a crash-recovery request.
    Crashed,
}

/// Condition bits (`SUPERVISOR_CB_*`).
pub mod condition {
    /// The drone is armed.
    pub const ARMED: u32 = 1 << 0;
    /// Thrust above idle within the hysteresis.
    pub const IS_FLYING: u32 = 1 << 1;
    /// Tilted or upside down for long enough.
    pub const IS_TUMBLED: u32 = 1 << 2;
    /// Setpoint older than 500 ms.
    pub const WDT_WARNING: u32 = 1 << 3;
    /// Setpoint older than 2 s.
    pub const WDT_TIMEOUT: u32 = 1 << 4;
    /// An emergency stop: packet, param `stabilizer.stop` or the e-stop watchdog.
    pub const EMERGENCY_STOP: u32 = 1 << 5;
    /// The crash flag is set.
    pub const CRASHED: u32 = 1 << 6;
    /// Armed too long without flying.
    pub const PREFLIGHT_TIMEOUT: u32 = 1 << 7;
    /// Landed for longer than the landing timeout.
    pub const LANDING_TIMEOUT: u32 = 1 << 8;
}

use condition::*;

/// `supervisorStateUpdate`: the state after `state` given `conditions`, by the transition
/// lists of `supervisor_state_machine.c` (the first one that matches wins).
pub fn next_state(
    rules: SupervisorRules,
    state: FirmwareSupervisorState,
    conditions: u32,
) -> FirmwareSupervisorState {
    use FirmwareSupervisorState::*;
    let on = |bits: u32| conditions & bits != 0;
    let armed = on(ARMED);
    match state {
        PreFlChecksNotPassed if on(EMERGENCY_STOP) => ExceptFreeFall,
        PreFlChecksNotPassed if !on(IS_TUMBLED) => PreFlChecksPassed,
        PreFlChecksPassed if on(EMERGENCY_STOP) => ExceptFreeFall,
        PreFlChecksPassed if on(IS_TUMBLED) => PreFlChecksNotPassed,
        PreFlChecksPassed if armed => ReadyToFly,
        ReadyToFly if on(EMERGENCY_STOP) => ExceptFreeFall,
        ReadyToFly if on(IS_TUMBLED) => PreFlChecksNotPassed,
        // Before PR #1426 a disarm here went back to the start of the checks.
        ReadyToFly if !armed && !rules.disarm_resets => PreFlChecksNotPassed,
        ReadyToFly if (!armed || on(PREFLIGHT_TIMEOUT)) && rules.disarm_resets => PreFlChecksPassed,
        ReadyToFly if on(IS_FLYING) => Flying,
        // A disarm in flight was an emergency before PR #1426 ("negatedTriggers = ARMED").
        Flying if on(WDT_TIMEOUT | EMERGENCY_STOP) || (!armed && !rules.disarm_resets) => ExceptFreeFall,
        Flying if on(IS_TUMBLED) => Crashed,
        Flying if !armed => Reset,
        Flying if on(WDT_WARNING) => WarningLevelOut,
        Flying if !on(IS_FLYING) => Landed,
        Landed if !rules.landing_timeout || on(LANDING_TIMEOUT) || (!armed && rules.disarm_resets) => Reset,
        Landed if on(IS_FLYING) => Flying,
        Reset => PreFlChecksNotPassed,
        WarningLevelOut
            if on(WDT_TIMEOUT | IS_TUMBLED | EMERGENCY_STOP) || (!armed && !rules.disarm_resets) =>
        {
            ExceptFreeFall
        }
        WarningLevelOut if !armed => Reset,
        WarningLevelOut if !on(WDT_WARNING | WDT_TIMEOUT) => Flying,
        ExceptFreeFall => Locked,
        Crashed if on(EMERGENCY_STOP) => Locked,
        Crashed if !on(CRASHED | IS_TUMBLED) => PreFlChecksNotPassed,
        unchanged => unchanged,
    }
}

/// What the supervisor reads from the rest of the firmware at an update.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inputs {
    /// A motor runs above idle thrust (`isFlyingCheck`).
    pub thrust_over_idle: bool,
    /// The accelerometer says tilted or upside down for long enough (`isTumbledCheck`).
    pub tumbled: bool,
    /// Age of the commander's active setpoint, s.
    pub setpoint_age_s: f64,
}

/// Why the drone went into `ExceptFreeFall`, from the conditions of that update.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FreeFallCause {
    /// An emergency stop packet or the param `stabilizer.stop`.
    EmergencyStop,
    /// The emergency-stop watchdog missed its keepalive.
    EmergencyStopWatchdog,
    /// Streamed setpoints stopped for 2 s in flight (commander watchdog).
    SetpointTimeout,
    /// Tumbled while levelling out.
    Tumbled,
    /// Disarmed in flight, on a release before PR #1426.
    Disarmed,
}

/// The supervisor of one drone.
#[derive(Clone, Debug)]
pub struct FirmwareSupervisor {
    rules: SupervisorRules,
    auto_arming: bool,
    state: FirmwareSupervisorState,
    armed: bool,
    crashed: bool,
    /// An emergency stop packet arrived (latched, as `locSrvIsEmergencyStopRequested`).
    stop_requested: bool,
    /// Param `stabilizer.stop` is nonzero.
    stop_param: bool,
    /// The latest emergency-stop keepalive, once the first has come.
    keepalive_s: Option<f64>,
    latest_thrust_s: Option<f64>,
    latest_arming_s: f64,
    latest_landing_s: Option<f64>,
    conditions: u32,
    free_fall_cause: Option<FreeFallCause>,
    /// The next update is due at this time, s since boot.
    next_update_s: f64,
}

impl FirmwareSupervisor {
    /// A supervisor just booted, in `PreFlChecksNotPassed`; its first update moves it on.
    pub fn new(rules: SupervisorRules, arming: Arming) -> Self {
        Self {
            rules,
            auto_arming: arming == Arming::Auto,
            state: FirmwareSupervisorState::PreFlChecksNotPassed,
            armed: false,
            crashed: false,
            stop_requested: false,
            stop_param: false,
            keepalive_s: None,
            latest_thrust_s: None,
            latest_arming_s: 0.0,
            latest_landing_s: None,
            conditions: 0,
            free_fall_cause: None,
            next_update_s: 0.0,
        }
    }

    /// Puts the supervisor in `state` at boot, as a drone that was already there before its
    /// station connected (a fault: `Locked` after an emergency stop, `Crashed`).
    pub fn force(&mut self, state: FirmwareSupervisorState) {
        self.state = state;
        self.armed = false;
        if state == FirmwareSupervisorState::Crashed {
            self.crashed = true;
        }
        if state == FirmwareSupervisorState::Locked {
            self.free_fall_cause = Some(FreeFallCause::EmergencyStop);
        }
    }

    /// `supervisorRequestArming`: arming succeeds only in `PreFlChecksPassed`; asking for
    /// the state it already has succeeds; a disarm always does.
    pub fn request_arming(&mut self, arm: bool) -> bool {
        if arm == self.armed {
            return true;
        }
        if arm && self.state != FirmwareSupervisorState::PreFlChecksPassed {
            return false;
        }
        self.armed = arm;
        true
    }

    /// `supervisorRequestCrashRecovery(true)`: clears the crash flag unless still tumbled.
    pub fn request_crash_recovery(&mut self, tumbled: bool) -> bool {
        if !self.crashed {
            return true;
        }
        if tumbled {
            return false;
        }
        self.crashed = false;
        true
    }

    /// An emergency stop by packet (latched until reboot).
    pub fn emergency_stop(&mut self) {
        self.stop_requested = true;
    }

    /// Param `stabilizer.stop` written.
    pub fn set_stop_param(&mut self, stop: bool) {
        self.stop_param = stop;
    }

    /// An emergency-stop keepalive at `now_s`: from the first on, the watchdog runs.
    pub fn keepalive(&mut self, now_s: f64) {
        self.keepalive_s = Some(now_s);
    }

    /// Runs the updates a drone makes while it boots, before any client can reach it, until
    /// the state settles (an auto-arming build ends armed in `ReadyToFly`).
    pub fn settle_at_boot(&mut self, inputs: Inputs) {
        for _ in 0..4 {
            self.next_update_s = 0.0;
            self.update(0.0, inputs);
        }
    }

    /// Runs the supervisor's updates due by `now_s` (every [`UPDATE_PERIOD_S`]); returns
    /// whether one ran. `inputs` are taken as they are now.
    pub fn update(&mut self, now_s: f64, inputs: Inputs) -> bool {
        if now_s + 1e-9 < self.next_update_s {
            return false;
        }
        self.next_update_s = now_s + UPDATE_PERIOD_S;
        self.conditions = self.conditions_at(now_s, inputs);
        let next = next_state(self.rules, self.state, self.conditions);
        if next != self.state {
            let previous = self.state;
            self.state = next;
            self.after_transition(previous, now_s);
        }
        true
    }

    /// `updateAndPopulateConditions`.
    fn conditions_at(&mut self, now_s: f64, inputs: Inputs) -> u32 {
        if inputs.thrust_over_idle {
            self.latest_thrust_s = Some(now_s);
        }
        let flying = self.latest_thrust_s.is_some_and(|t| now_s - t < IS_FLYING_HYSTERESIS_S);
        let watchdog_expired = self.keepalive_s.is_some_and(|t| now_s >= t + ESTOP_WATCHDOG_S);
        let preflight = self.rules.preflight_timeout
            && self.state == FirmwareSupervisorState::ReadyToFly
            && now_s - self.latest_arming_s > PREFLIGHT_TIMEOUT_S;
        let landing = self.latest_landing_s.is_some_and(|t| now_s - t > LANDING_TIMEOUT_S);
        [
            (self.armed, ARMED),
            (flying, IS_FLYING),
            (inputs.tumbled, IS_TUMBLED),
            (inputs.setpoint_age_s > WDT_WARNING_S, WDT_WARNING),
            (inputs.setpoint_age_s > WDT_TIMEOUT_S, WDT_TIMEOUT),
            (watchdog_expired || self.stop_requested || self.stop_param, EMERGENCY_STOP),
            (self.crashed, CRASHED),
            (preflight, PREFLIGHT_TIMEOUT),
            (landing, LANDING_TIMEOUT),
        ]
        .iter()
        .filter(|(on, _)| *on)
        .fold(0, |bits, (_, bit)| bits | bit)
    }

    /// `postTransitionActions`.
    fn after_transition(&mut self, previous: FirmwareSupervisorState, now_s: f64) {
        use FirmwareSupervisorState::*;
        match self.state {
            ReadyToFly => self.latest_arming_s = now_s,
            Landed => self.latest_landing_s = Some(now_s),
            Crashed => self.crashed = true,
            ExceptFreeFall => self.free_fall_cause = Some(self.cause(previous)),
            _ => {}
        }
        if !matches!(self.state, ReadyToFly | Flying | WarningLevelOut | Landed) {
            self.request_arming(false);
        }
        if self.auto_arming && self.state == PreFlChecksPassed {
            self.request_arming(true);
        }
    }

    fn cause(&self, previous: FirmwareSupervisorState) -> FreeFallCause {
        let on = |bits: u32| self.conditions & bits != 0;
        if self.stop_requested || self.stop_param {
            FreeFallCause::EmergencyStop
        } else if on(EMERGENCY_STOP) {
            FreeFallCause::EmergencyStopWatchdog
        } else if on(WDT_TIMEOUT) {
            FreeFallCause::SetpointTimeout
        } else if on(IS_TUMBLED) && previous == FirmwareSupervisorState::WarningLevelOut {
            FreeFallCause::Tumbled
        } else {
            FreeFallCause::Disarmed
        }
    }

    /// `supervisorAreMotorsAllowedToRun`, which is also `canFly`.
    pub fn motors_allowed(&self) -> bool {
        matches!(
            self.state,
            FirmwareSupervisorState::ReadyToFly
                | FirmwareSupervisorState::Flying
                | FirmwareSupervisorState::WarningLevelOut
                | FirmwareSupervisorState::Landed
        )
    }

    /// The state.
    pub fn state(&self) -> FirmwareSupervisorState {
        self.state
    }

    /// Whether the drone is armed (`isArmingActivated`).
    pub fn is_armed(&self) -> bool {
        self.armed
    }

    /// Whether the crash flag is set.
    pub fn is_crashed(&self) -> bool {
        self.crashed
    }

    /// Whether the build arms itself.
    pub fn is_auto_arming(&self) -> bool {
        self.auto_arming
    }

    /// The condition bits of the last update.
    pub fn conditions(&self) -> u32 {
        self.conditions
    }

    /// Why the drone free-fell into `Locked`, once it has.
    pub fn free_fall_cause(&self) -> Option<FreeFallCause> {
        self.free_fall_cause
    }

    /// `updateLogData`: the `supervisor.info` bitfield. `high_level` is the high-level
    /// commander's three bits (0x100 active, 0x200 finished, 0x400 disabled), which the
    /// caller leaves zero on a release without them.
    pub fn info(&self, high_level: u16) -> u16 {
        let state = self.state;
        [
            (state == FirmwareSupervisorState::PreFlChecksPassed, 0x0001),
            (self.armed, 0x0002),
            (self.auto_arming, 0x0004),
            (self.motors_allowed(), 0x0008),
            (
                matches!(state, FirmwareSupervisorState::Flying | FirmwareSupervisorState::WarningLevelOut),
                0x0010,
            ),
            (self.conditions & IS_TUMBLED != 0, 0x0020),
            (state == FirmwareSupervisorState::Locked, 0x0040),
            (self.crashed, 0x0080),
        ]
        .iter()
        .filter(|(on, _)| *on)
        .fold(high_level & 0x0700, |bits, (_, bit)| bits | bit)
    }
}

#[cfg(test)]
#[path = "supervisor_tests.rs"]
mod tests;
