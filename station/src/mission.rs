//! One drone's mission as a state machine: connect → configure → pose tracked at its start
//! → pre-flight gates ([`crate::preflight`]) → arm → wait for the fleet's go → take off → fly the planner → arrived: hold → notify
//! setpoint stop → land → disarm.
//!
//! Sans-IO in quinn's shape: the runtime feeds link results with [`Mission::handle_input`],
//! poses with [`Mission::handle_pose`] and the clock with [`Mission::handle_timeout`], and
//! pulls the link commands to send with [`Mission::poll_command`] and the next deadline with
//! [`Mission::poll_timeout`]. Fleet-wide decisions (take off together, land when all have
//! arrived, land all on Ctrl-C) stay with the runtime, which calls [`Mission::take_off`] and
//! [`Mission::land`].

use std::collections::VecDeque;

use rpf_fleet::{Drone, Safety};
use rpf_planner::Vec2;

use crate::duration::{bounded, bounded_secs};

use crate::pose_store::{Freshness, Pose};
use crate::preflight::{
    DroneStatus, GateVerdict, Gates, Passed, Preflight, SupervisorRefusal, SupervisorState,
};
pub use crate::refusal::Refusal;
pub use commands::{MissionCommand, MissionInput};

mod commands;
mod operator;

/// The take-off and landing figures the fleet file's checks share with the mission.
pub use rpf_fleet::manoeuvre::{LAND_CONFIRM_S, LAND_SPEED, LANDED_HEIGHT, TAKEOFF_SPEED, TAKEOFF_TOLERANCE};
/// How fast the planner moves a drone's setpoint to a new leg's height (the operator's
/// `z`), m/s: the take-off's climb rate, which the position controller follows closely.
pub const LEG_CLIMB_SPEED: f64 = TAKEOFF_SPEED;
/// The shortest high-level takeoff or landing, s.
pub const MIN_MANOEUVRE_S: f64 = 1.0;
/// How long after its duration a landing without poses counts as done, s.
pub const LAND_GRACE_S: f64 = 1.0;

/// Where a mission is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Phase {
    /// Waiting for the link.
    Connecting,
    /// Waiting for the parameters to be written.
    Configuring,
    /// Waiting for a fresh pose at the start.
    AwaitingPose,
    /// On its start: waiting for the pre-flight gates (supervisor, battery, estimator).
    Checking,
    /// Waiting for the motors to arm.
    Arming,
    /// Armed on its start, waiting for [`Mission::take_off`].
    Ready,
    /// Climbing to the takeoff height.
    TakingOff,
    /// Flying the planner's setpoints.
    Flying,
    /// Arrived at its leg's goal; holding there until the fleet sends it on
    /// ([`Mission::next_leg`]) or, after its last leg, until [`Mission::land`].
    Holding,
    /// Landing in place.
    Landing,
    /// Landed; waiting for the motors to disarm.
    Disarming,
    /// Landed and disarmed.
    Done,
    /// Never took off.
    Refused(Refusal),
    /// The link broke in flight; the firmware's watchdog takes over (docs/failsafes.md).
    LinkLost,
    /// The landing did not finish within `land_timeout_s`.
    LandTimeout,
    /// The operator's emergency stop for this drone alone: its motors were cut where it
    /// was; it falls, and only a reboot flies it again.
    Stopped,
}

/// One drone's mission.
#[derive(Clone, Debug)]
pub struct Mission {
    phase: Phase,
    since: f64,
    start: Vec2,
    start_tolerance: f64,
    height: f64,
    connect_timeout_s: f64,
    takeoff_timeout_s: f64,
    land_timeout_s: f64,
    land_duration_s: f64,
    commands: VecDeque<MissionCommand>,
    /// `None` once [`Mission::skip_preflight`] turned the gates off (a replay).
    preflight: Option<Preflight>,
    passed: Option<Passed>,
    legs: Vec<Vec2>,
    leg_count: usize,
    leg: usize,
    hold_s: f64,
    arrived_at: f64,
    /// The goal the operator sent ([`Mission::redirect`]): it replaces the current leg's
    /// goal, and is the mission's last.
    redirect: Option<Vec2>,
    /// The height the operator gave that goal (`z`), m; the take-off height if none.
    redirect_z: Option<f64>,
    /// The pose is the drone's own estimate ([`Mission::positioned_on_board`]): the start
    /// is checked once the filter has settled, not on the first pose.
    on_board: bool,
    /// The link is silent ([`MissionInput::LinkSilent`]): neither a pose on the floor nor
    /// a timeout ends the landing, only the drone's own word when it is heard again, or the
    /// link's verdict that it is lost.
    silent: bool,
    /// The supervisor's latest report, and when it came: it decides when a landing is
    /// done and when an arming request was taken.
    supervisor: Option<(f64, SupervisorState)>,
    /// The drone's build requires arming (the gates saw it waiting for the request): it is
    /// disarmed after landing, an auto-armed one is not.
    armed_by_request: bool,
}

impl Mission {
    /// A mission for `drone` starting at `now`; its first command is [`MissionCommand::Connect`].
    pub fn new(drone: &Drone, safety: &Safety, now: f64) -> Self {
        let mut commands = VecDeque::with_capacity(4);
        commands.push_back(MissionCommand::Connect);
        Mission {
            phase: Phase::Connecting,
            since: now,
            start: drone.start,
            start_tolerance: drone.start_tolerance,
            height: drone.takeoff_height,
            connect_timeout_s: safety.connect_timeout_s,
            takeoff_timeout_s: safety.takeoff_timeout_s,
            land_timeout_s: safety.land_timeout_s,
            land_duration_s: 0.0,
            commands,
            preflight: Some(Preflight::new(Gates::new(safety))),
            passed: None,
            legs: if drone.legs.is_empty() { vec![drone.start] } else { drone.legs.clone() },
            leg_count: drone.leg_count().max(1),
            leg: 0,
            hold_s: drone.hold_s,
            arrived_at: now,
            redirect: None,
            redirect_z: None,
            on_board: false,
            supervisor: None,
            armed_by_request: false,
            silent: false,
        }
    }

    /// The drone positions itself (`[mocap] source = "onboard"`): right after the
    /// estimator's reset its pose is the filter's origin, not where it stands, so "on its
    /// start" is judged by the pose that passes the gates (Kalman settled), not the first.
    #[must_use]
    pub fn positioned_on_board(mut self) -> Self {
        self.on_board = true;
        self
    }

    /// Where the mission is.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Whether the runtime streams position setpoints for this drone (flying or holding).
    pub fn streams_setpoints(&self) -> bool {
        matches!(self.phase, Phase::Flying | Phase::Holding)
    }

    /// Whether the drone may be in the air.
    pub fn airborne(&self) -> bool {
        matches!(
            self.phase,
            Phase::TakingOff
                | Phase::Flying
                | Phase::Holding
                | Phase::Landing
                | Phase::LinkLost
                | Phase::LandTimeout
        )
    }

    /// Whether the mission has ended, well or not.
    pub fn finished(&self) -> bool {
        matches!(
            self.phase,
            Phase::Done | Phase::Refused(_) | Phase::LinkLost | Phase::LandTimeout | Phase::Stopped
        )
    }

    fn enter(&mut self, phase: Phase, now: f64) {
        self.phase = phase;
        self.since = now;
    }

    /// A link result.
    pub fn handle_input(&mut self, now: f64, input: MissionInput) {
        match (self.phase, input) {
            (Phase::Connecting, MissionInput::Connected) => {
                self.enter(Phase::Configuring, now);
                self.commands.push_back(MissionCommand::Configure);
            }
            (Phase::Configuring, MissionInput::Configured) => {
                // Configuring reset the estimator: only samples from now on tell whether
                // the filter has converged.
                if let Some(p) = &mut self.preflight {
                    p.restart();
                }
                self.enter(Phase::AwaitingPose, now);
            }
            // With gates, the drone's own report of being armed ends the arming
            // ([`Mission::handle_status`]); without them (a replay) the request's sending does.
            (Phase::Arming, MissionInput::Armed) if self.preflight.is_none() => self.enter(Phase::Ready, now),
            (Phase::Disarming, MissionInput::Disarmed) => self.enter(Phase::Done, now),
            (Phase::Disarming, MissionInput::LinkLost) => self.enter(Phase::Done, now),
            (_, MissionInput::LinkFound) => self.silent = false,
            (_, MissionInput::LinkSilent) if self.finished() => {}
            (Phase::TakingOff | Phase::Flying | Phase::Holding, MissionInput::LinkSilent) => {
                self.land(now, self.height);
                self.silent = true;
            }
            (Phase::Landing | Phase::Disarming, MissionInput::LinkSilent) => {
                self.silent = true;
            }
            (_, MissionInput::LinkSilent) => {
                // On the ground: as before, a silent link refuses the drone.
                self.commands.clear();
                self.enter(Phase::Refused(Refusal::LinkLost), now);
            }
            (_, MissionInput::LinkLost) if self.finished() => {}
            (_, MissionInput::LinkLost) if self.airborne() => {
                self.commands.clear();
                self.enter(Phase::LinkLost, now);
            }
            (_, MissionInput::LinkLost) => {
                self.commands.clear();
                self.enter(Phase::Refused(Refusal::LinkLost), now);
            }
            (_, MissionInput::NoTelemetry) if self.finished() => {}
            (_, MissionInput::NoTelemetry) if self.airborne() => {
                // The runtime only reports it before arming; should one come in the air,
                // the drone has lost its failsafe inputs: land it.
                self.land(now, self.height);
            }
            (Phase::Ready, MissionInput::NoTelemetry) => {
                self.commands.clear();
                self.commands.push_back(MissionCommand::Disarm);
                self.enter(Phase::Refused(Refusal::NoTelemetry), now);
            }
            (_, MissionInput::NoTelemetry) => {
                self.commands.clear();
                self.enter(Phase::Refused(Refusal::NoTelemetry), now);
            }
            (_, MissionInput::NoBatteryLog) => {
                if let Some(p) = &mut self.preflight {
                    p.without_battery();
                }
            }
            // A late or repeated report changes nothing.
            _ => {}
        }
    }

    /// The drone's latest pose and how fresh it is: decides the takeoff permit, the end of
    /// the takeoff and the end of the landing.
    pub fn handle_pose(&mut self, now: f64, pose: Option<&Pose>, freshness: Freshness) {
        let fresh = if freshness == Freshness::Fresh { pose } else { None };
        match (self.phase, fresh) {
            (Phase::AwaitingPose, Some(p)) if self.on_board && self.preflight.is_some() => {
                self.enter(Phase::Checking, now);
                self.check(now, Some(p));
            }
            (Phase::AwaitingPose, Some(p)) => {
                let off = (p.position.xy() - self.start).norm();
                if off > self.start_tolerance {
                    self.enter(Phase::Refused(Refusal::NotAtStart(off)), now);
                } else if self.preflight.is_none() {
                    self.enter(Phase::Arming, now);
                    self.commands.push_back(MissionCommand::Arm);
                } else {
                    self.enter(Phase::Checking, now);
                    self.check(now, Some(p));
                }
            }
            (Phase::Checking, p) => self.check(now, p),
            (Phase::TakingOff, Some(p)) if (p.position.z - self.height).abs() <= TAKEOFF_TOLERANCE => {
                self.enter(Phase::Flying, now);
            }
            // A drone that reports its supervisor lands when it says so (handle_status).
            (Phase::Landing, Some(p))
                if p.position.z <= LANDED_HEIGHT && !self.reports_supervisor() && !self.silent =>
            {
                self.landed(now)
            }
            _ => {}
        }
    }

    /// What a landing's duration leaves of `land_timeout_s`: the time the firmware takes to
    /// report it down, or, without its reports, the grace after which it counts as down.
    fn land_margin_s(&self) -> f64 {
        if self.reports_supervisor() { LAND_CONFIRM_S } else { LAND_GRACE_S }
    }

    /// The drone reports its supervisor state (its telemetry runs): its own word, not a
    /// height, ends its landing.
    ///
    /// Not in a replay ([`Mission::skip_preflight`]): its drones are not the ones its
    /// Motive recorded, and they run on their own clock, so the recorded poses end it.
    fn reports_supervisor(&self) -> bool {
        self.preflight.is_some() && self.supervisor.is_some()
    }

    /// A telemetry sample (battery, supervisor, estimate): the pre-flight gates read it.
    pub fn handle_status(&mut self, now: f64, status: &DroneStatus) {
        if let Some(p) = &mut self.preflight {
            p.handle_status(now, status);
        }
        let supervisor = status.supervisor;
        if supervisor.locked && self.airborne() && !self.finished() {
            // The firmware cut its motors in the air (its setpoint watchdog after a silent
            // link, or an emergency stop): it fell; nothing the station sends is taken
            // until a reboot. Not a landing, whatever height it now shows.
            self.commands.clear();
            self.enter(Phase::LinkLost, now);
            return;
        }
        self.supervisor = Some((now, supervisor));
        match self.phase {
            Phase::Arming if supervisor.armed && supervisor.can_fly => self.enter(Phase::Ready, now),
            // Down by the firmware's word, with the estimate low as a cross-check (a drone
            // set down on a table by a hand is not "landed" where the mission put it).
            Phase::Landing
                if self.reports_supervisor() && supervisor.down() && status.estimate.z <= LANDED_HEIGHT =>
            {
                self.landed(now)
            }
            _ => {}
        }
    }

    /// Turns the pre-flight gates off: a drone on its start is armed at once, as before the
    /// gates existed. For `rpf replay` only, whose drones are simulated or never armed (bench
    /// mode) and whose Motive is a recording: the gates' verdict there would compare a drone
    /// with poses of the past, and the recorded flight's own gates already passed.
    pub fn skip_preflight(&mut self) {
        self.preflight = None;
    }

    /// The gates' figures, once the drone passed them.
    pub fn preflight_passed(&self) -> Option<Passed> {
        self.passed
    }

    fn check(&mut self, now: f64, motive: Option<&Pose>) {
        let Some(preflight) = &self.preflight else { return };
        match preflight.verdict(now, motive.map(|p| p.position)) {
            GateVerdict::Wait => {}
            GateVerdict::Pass(passed) => {
                let off = motive.map_or(0.0, |p| (p.position.xy() - self.start).norm());
                if self.on_board && off > self.start_tolerance {
                    self.enter(Phase::Refused(Refusal::NotAtStart(off)), now);
                    return;
                }
                self.passed = Some(passed);
                if passed.needs_arming {
                    self.armed_by_request = true;
                    self.enter(Phase::Arming, now);
                    self.commands.push_back(MissionCommand::Arm);
                } else {
                    // Armed already (auto-arming): an arming request would change nothing.
                    self.enter(Phase::Ready, now);
                }
            }
            GateVerdict::Refuse(why) => self.enter(Phase::Refused(why), now),
        }
    }

    /// The landing is done: a drone armed by request is disarmed (never before the firmware
    /// says it is down: a disarm while flying cuts the motors at any height); an auto-armed
    /// one re-arms itself on the firmware's way back to *ready to fly*, so it is left alone.
    fn landed(&mut self, now: f64) {
        if self.armed_by_request || !self.reports_supervisor() {
            self.enter(Phase::Disarming, now);
            self.commands.push_back(MissionCommand::Disarm);
        } else {
            self.enter(Phase::Done, now);
        }
    }

    /// The fleet's go: a `Ready` drone takes off (other phases ignore it).
    pub fn take_off(&mut self, now: f64) {
        if self.phase == Phase::Ready {
            let duration = bounded(self.height / TAKEOFF_SPEED, MIN_MANOEUVRE_S, self.takeoff_timeout_s);
            self.commands.push_back(MissionCommand::Takeoff { height: self.height, duration });
            self.enter(Phase::TakingOff, now);
        }
    }

    /// The planner reports the drone within r of its goal: hold there.
    pub fn arrived(&mut self, now: f64) {
        if self.phase == Phase::Flying {
            self.arrived_at = now;
            self.enter(Phase::Holding, now);
        }
    }

    /// The goal of the leg it flies (or holds at) now, m.
    pub fn goal(&self) -> Vec2 {
        self.redirect.unwrap_or_else(|| self.leg_goal(self.leg))
    }

    /// Leg `leg`'s goal as the fleet file gives it (`goals`, repeated).
    fn leg_goal(&self, leg: usize) -> Vec2 {
        self.legs.get(leg % self.legs.len().max(1)).copied().unwrap_or(self.start)
    }

    /// Where the mission ends: its last leg's goal, or the operator's ([`Mission::redirect`]).
    /// Other goals must keep clear of it.
    pub fn final_goal(&self) -> Vec2 {
        self.redirect.unwrap_or_else(|| self.leg_goal(self.leg_count.saturating_sub(1)))
    }

    /// The goal of leg `leg` (0-based; a repeated list comes round again; the leg flown now
    /// has the operator's goal if it sent one), m; `None` past the last leg. The live view
    /// draws the legs still to fly.
    pub fn goal_of_leg(&self, leg: usize) -> Option<Vec2> {
        if leg >= self.leg_count {
            return None;
        }
        Some(if leg == self.leg { self.goal() } else { self.leg_goal(leg) })
    }

    /// The leg it flies now, 0-based, of [`Mission::leg_count`].
    pub fn leg(&self) -> usize {
        self.leg
    }

    /// How many legs it flies in all.
    pub fn leg_count(&self) -> usize {
        self.leg_count
    }

    /// Whether it is on its last leg (or its only one).
    pub fn last_leg(&self) -> bool {
        self.leg + 1 >= self.leg_count
    }

    /// Whether it has arrived at a leg that is not its last and held there for `hold_s`:
    /// it may go on ([`Mission::next_leg`]).
    pub fn leg_done(&self, now: f64) -> bool {
        self.phase == Phase::Holding && !self.last_leg() && now - self.arrived_at >= self.hold_s
    }

    /// Sends a drone that [`Mission::leg_done`] on to its next leg; anything else is ignored.
    /// Returns whether it went.
    pub fn next_leg(&mut self, now: f64) -> bool {
        if !self.leg_done(now) {
            return false;
        }
        self.leg += 1;
        self.enter(Phase::Flying, now);
        true
    }

    /// Land in place (arrival of the fleet, a failsafe, Ctrl-C). A drone still on the
    /// ground ends its mission instead.
    pub fn land(&mut self, now: f64, height: f64) {
        match self.phase {
            Phase::Flying | Phase::Holding | Phase::TakingOff => {
                // A glitched or spoofed height (1e25 m) still lands within the timeout.
                let limit = (self.land_timeout_s - self.land_margin_s()).max(MIN_MANOEUVRE_S);
                let descent = height.max(0.0) / LAND_SPEED;
                self.land_duration_s = bounded_secs(descent, MIN_MANOEUVRE_S, limit);
                let duration = bounded(descent, MIN_MANOEUVRE_S, limit);
                self.commands.push_back(MissionCommand::Land { duration });
                self.enter(Phase::Landing, now);
            }
            Phase::Ready => {
                self.commands.push_back(MissionCommand::Disarm);
                self.enter(Phase::Refused(Refusal::Cancelled), now);
            }
            Phase::Connecting
            | Phase::Configuring
            | Phase::AwaitingPose
            | Phase::Checking
            | Phase::Arming => {
                self.commands.clear();
                self.enter(Phase::Refused(Refusal::Cancelled), now);
            }
            _ => {}
        }
    }

    /// The next command to send on the link.
    pub fn poll_command(&mut self) -> Option<MissionCommand> {
        self.commands.pop_front()
    }

    /// When [`Mission::handle_timeout`] must be called next, if anything waits on time.
    pub fn poll_timeout(&self) -> Option<f64> {
        let after = match self.phase {
            Phase::Connecting
            | Phase::Configuring
            | Phase::AwaitingPose
            | Phase::Checking
            | Phase::Arming
            | Phase::Disarming => self.connect_timeout_s,
            Phase::TakingOff => self.takeoff_timeout_s,
            Phase::Landing if self.reports_supervisor() => self.land_timeout_s,
            Phase::Landing => self.land_timeout_s.min(self.land_duration_s + LAND_GRACE_S),
            _ => return None,
        };
        Some(self.since + after)
    }

    /// Time has passed: phases that waited too long move on. Without a fresh pose a landing
    /// is taken as finished one second after its duration (the high-level commander lands on
    /// board); with poses still showing it airborne at `land_timeout_s`, it is reported.
    pub fn handle_timeout(&mut self, now: f64, freshness: Freshness, height: Option<f64>) {
        let Some(deadline) = self.poll_timeout() else { return };
        if self.silent && self.phase == Phase::Landing {
            // The link decides: heard again, or lost once the firmware is out of reach.
            return;
        }
        if now < deadline {
            return;
        }
        match self.phase {
            Phase::AwaitingPose => self.enter(Phase::Refused(Refusal::Untracked), now),
            Phase::Checking => {
                let why = self.preflight.as_ref().map_or(Refusal::Timeout, Preflight::timed_out);
                self.enter(Phase::Refused(why), now);
            }
            Phase::Arming if self.preflight.is_some() => {
                // The request went out; the drone never said it was armed.
                self.commands.clear();
                self.enter(Phase::Refused(Refusal::Supervisor(SupervisorRefusal::NotArmed)), now);
            }
            Phase::Connecting | Phase::Configuring | Phase::Arming => {
                self.commands.clear();
                self.enter(Phase::Refused(Refusal::Timeout), now);
            }
            Phase::Disarming => self.enter(Phase::Done, now),
            Phase::TakingOff => self.land(now, height.unwrap_or(self.height)),
            // The firmware never said it was down: reported, never disarmed.
            Phase::Landing if self.reports_supervisor() => self.enter(Phase::LandTimeout, now),
            Phase::Landing => {
                let elapsed = now - self.since;
                let seen_airborne =
                    freshness == Freshness::Fresh && height.is_some_and(|z| z > LANDED_HEIGHT);
                if !seen_airborne && elapsed >= self.land_duration_s + LAND_GRACE_S {
                    self.landed(now);
                } else if elapsed >= self.land_timeout_s {
                    self.enter(Phase::LandTimeout, now);
                }
            }
            _ => {}
        }
    }
}

#[cfg(test)]
mod link_tests;
#[cfg(test)]
mod tests;
