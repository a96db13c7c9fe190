//! The high-level commander's planner state, as `planner.c` keeps it, around the plans of
//! [`super::plan`].
//!
//! - `plan_init`: idle, no trajectory (so "finished" is false until a first plan: the
//!   null check PR #1487 added to `plan_is_finished`).
//! - `plan_takeoff` refuses (returns 1) unless idle; `plan_land` refuses only while already
//!   landing; `plan_go_to` always plans, from the current goal when one is being flown and
//!   from the state otherwise (`crtpCommanderHighLevelGetSetpoint` keeps the last setpoint
//!   on the state while disabled or stopped).
//! - `plan_current_goal`: a landing whose plan is over goes idle, and an idle planner
//!   gives the null setpoint, motors off (`crtpCommanderHighLevelGetSetpoint`).
//! - `crtpCommanderHighLevelDisable` (called by the commander when a streamed setpoint of a
//!   higher priority arrives) makes it disabled: it gives no setpoint at all.
//! - `supervisor.info`: 0x100 while flying or landing (`state & FLYING == FLYING`), 0x200
//!   when the last trajectory is finished, 0x400 while disabled (`updateLogData`).

use nalgebra::Vector3;

use super::plan::{Plan, Reference};

/// `enum trajectory_state` (`planner.h`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlannerState {
    /// `TRAJECTORY_STATE_IDLE`: stopped, giving the null setpoint (motors off).
    Idle,
    /// `TRAJECTORY_STATE_FLYING`: flying a take-off, go-to or trajectory.
    Flying,
    /// `TRAJECTORY_STATE_LANDING`: flying a landing; idle once it is over.
    Landing,
    /// `TRAJECTORY_STATE_DISABLED`: streamed setpoints took over; no setpoint at all.
    Disabled,
}

/// What the high-level commander gives the commander at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HighLevelOutput {
    /// Nothing (disabled): the commander keeps whatever setpoint it had.
    Nothing,
    /// The null setpoint (idle): motors off.
    Null,
    /// A reference to fly.
    Reference(Reference),
}

/// A high-level command's return code (the `ret` of its answer).
pub mod ret {
    /// Planned.
    pub const OK: u8 = 0;
    /// `plan_takeoff` when not idle, `plan_land` when already landing.
    pub const REFUSED: u8 = 1;
    /// `EBUSY`: the supervisor blocks the high-level commander (motors not allowed).
    pub const EBUSY: u8 = 16;
}

/// The planner and the last trajectory it flew.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HighLevelCommander {
    state: PlannerState,
    plan: Option<Plan>,
    /// Whether the plan is a take-off (for the model's coarse flight state).
    taking_off: bool,
}

impl Default for HighLevelCommander {
    fn default() -> Self {
        Self { state: PlannerState::Idle, plan: None, taking_off: false }
    }
}

/// Where a new plan starts from and with which yaw.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct From {
    /// Position, m.
    pub position: Vector3<f64>,
    /// Yaw, rad.
    pub yaw: f64,
}

impl HighLevelCommander {
    /// The planner state.
    pub fn state(&self) -> PlannerState {
        self.state
    }

    /// Where a new plan starts: the reference being flown, or `state` when none is
    /// (disabled or idle, the firmware's last setpoint follows the state estimate).
    pub fn start(&self, now_s: f64, state: From) -> From {
        match (self.state, self.plan) {
            (PlannerState::Flying | PlannerState::Landing, Some(plan)) => {
                let r = plan.at(now_s);
                From { position: r.position, yaw: r.yaw }
            }
            _ => state,
        }
    }

    /// `plan_takeoff`: refused unless idle.
    pub fn takeoff(&mut self, now_s: f64, from: From, height: f64, yaw: f64, duration_s: f64) -> u8 {
        if self.state != PlannerState::Idle {
            return ret::REFUSED;
        }
        let to = Vector3::new(from.position.x, from.position.y, height);
        self.fly(Plan::new(from.position, from.yaw, to, yaw, now_s, duration_s, false), PlannerState::Flying);
        self.taking_off = true;
        ret::OK
    }

    /// `plan_land`: refused while already landing.
    pub fn land(&mut self, now_s: f64, from: From, height: f64, yaw: f64, duration_s: f64) -> u8 {
        if self.state == PlannerState::Landing {
            return ret::REFUSED;
        }
        let to = Vector3::new(from.position.x, from.position.y, height);
        self.fly(
            Plan::new(from.position, from.yaw, to, yaw, now_s, duration_s, false),
            PlannerState::Landing,
        );
        ret::OK
    }

    /// `plan_go_to`: always planned.
    pub fn go_to(
        &mut self,
        now_s: f64,
        from: From,
        to: Vector3<f64>,
        yaw: f64,
        duration_s: f64,
        linear: bool,
    ) -> u8 {
        self.fly(
            Plan::new(from.position, from.yaw, to, yaw, now_s, duration_s, linear),
            PlannerState::Flying,
        );
        ret::OK
    }

    fn fly(&mut self, plan: Plan, state: PlannerState) {
        self.plan = Some(plan);
        self.state = state;
        self.taking_off = false;
    }

    /// `plan_stop` (high-level stop): idle, motors off.
    pub fn stop(&mut self) {
        self.state = PlannerState::Idle;
    }

    /// `plan_disable`: streamed setpoints took over.
    pub fn disable(&mut self) {
        self.state = PlannerState::Disabled;
    }

    /// `plan_current_goal` and `crtpCommanderHighLevelGetSetpoint` at `now_s`.
    pub fn output(&mut self, now_s: f64) -> HighLevelOutput {
        if self.state == PlannerState::Landing && self.is_finished(now_s) {
            // The last point of the landing is given once, then the planner idles.
            self.state = PlannerState::Idle;
            return self.plan.map_or(HighLevelOutput::Null, |p| HighLevelOutput::Reference(p.at(now_s)));
        }
        match (self.state, self.plan) {
            (PlannerState::Flying | PlannerState::Landing, Some(plan)) => {
                HighLevelOutput::Reference(plan.at(now_s))
            }
            (PlannerState::Disabled, _) => HighLevelOutput::Nothing,
            _ => HighLevelOutput::Null,
        }
    }

    /// `plan_is_finished`: false before the first plan.
    pub fn is_finished(&self, now_s: f64) -> bool {
        self.plan.is_some_and(|p| p.finished(now_s))
    }

    /// Whether a take-off is being flown.
    pub fn is_taking_off(&self, now_s: f64) -> bool {
        self.taking_off && self.state == PlannerState::Flying && !self.is_finished(now_s)
    }

    /// The three `supervisor.info` bits of the high-level commander.
    pub fn info(&self, now_s: f64) -> u16 {
        let mut bits = 0;
        if matches!(self.state, PlannerState::Flying | PlannerState::Landing) {
            bits |= 0x0100;
        }
        if self.is_finished(now_s) {
            bits |= 0x0200;
        }
        if self.state == PlannerState::Disabled {
            bits |= 0x0400;
        }
        bits
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GROUND: From = From { position: Vector3::new(0.0, 0.0, 0.0), yaw: 0.0 };

    #[test]
    fn bits_through_take_off_go_to_landing_and_after() {
        let mut hl = HighLevelCommander::default();
        assert_eq!(
            (hl.info(0.0), hl.output(0.0)),
            (0, HighLevelOutput::Null),
            "boot: idle, nothing finished"
        );
        assert_eq!(hl.takeoff(1.0, GROUND, 0.5, 0.0, 2.0), ret::OK);
        assert_eq!(hl.info(2.0), 0x0100);
        assert_eq!(hl.info(3.0), 0x0300, "hovering at the end of the take-off");
        assert_eq!(hl.takeoff(3.0, GROUND, 0.5, 0.0, 2.0), ret::REFUSED, "only from idle");
        let from = hl.start(3.0, GROUND);
        assert_eq!(hl.go_to(3.0, from, Vector3::new(1.0, 0.0, 0.5), 0.0, 2.0, false), ret::OK);
        assert_eq!(hl.info(4.0), 0x0100);
        let from = hl.start(5.0, GROUND);
        assert_eq!(hl.land(5.0, from, 0.0, 0.0, 2.0), ret::OK);
        assert_eq!(hl.land(5.5, from, 0.0, 0.0, 2.0), ret::REFUSED);
        assert_eq!(hl.info(6.0), 0x0100, "landing counts as active");
        assert!(matches!(hl.output(7.0), HighLevelOutput::Reference(r) if r.position.z.abs() < 1e-9));
        assert_eq!((hl.state(), hl.info(7.0)), (PlannerState::Idle, 0x0200), "down: idle, finished");
        assert_eq!(hl.output(7.1), HighLevelOutput::Null, "motors off");
    }

    #[test]
    fn streaming_disables_it_and_a_take_off_then_refuses() {
        let mut hl = HighLevelCommander::default();
        hl.takeoff(0.0, GROUND, 0.5, 0.0, 1.0);
        hl.disable();
        assert_eq!((hl.info(2.0), hl.output(2.0)), (0x0600, HighLevelOutput::Nothing));
        assert_eq!(hl.takeoff(2.0, GROUND, 0.5, 0.0, 1.0), ret::REFUSED);
        let here = From { position: Vector3::new(0.3, 0.0, 0.5), yaw: 0.0 };
        assert_eq!(hl.start(2.0, here), here, "plans from the state when disabled");
        assert_eq!(hl.land(2.0, here, 0.0, 0.0, 1.0), ret::OK);
        assert_eq!(hl.info(2.5), 0x0100);
    }
}
