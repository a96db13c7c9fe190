//! One drone's mission as a state machine: connect → configure → pose tracked at its start
//! → arm → wait for the fleet's go → take off → fly the planner → arrived: hold → notify
//! setpoint stop → land → disarm.
//!
//! Sans-IO in quinn's shape: the runtime feeds link results with [`Mission::handle_input`],
//! poses with [`Mission::handle_pose`] and the clock with [`Mission::handle_timeout`], and
//! pulls the link commands to send with [`Mission::poll_command`] and the next deadline with
//! [`Mission::poll_timeout`]. Fleet-wide decisions (take off together, land when all have
//! arrived, land all on Ctrl-C) stay with the runtime, which calls [`Mission::take_off`] and
//! [`Mission::land`].

use std::collections::VecDeque;
use std::time::Duration;

use rpf_planner::Vec2;

use crate::duration::{bounded, bounded_secs};

use crate::fleet::{Drone, Safety};
use crate::pose_store::{Freshness, Pose};

/// Climb rate of the high-level takeoff, m/s: gentle enough that the Kalman filter and the
/// external poses keep up (Crazyswarm2's examples take off at about 0.5 m/s).
pub const TAKEOFF_SPEED: f64 = 0.4;
/// Descent rate of the high-level landing, m/s.
pub const LAND_SPEED: f64 = 0.3;
/// The takeoff is complete within this distance of the takeoff height, m.
pub const TAKEOFF_TOLERANCE: f64 = 0.1;
/// A drone whose markers are below this height has landed, m (a Crazyflie's markers sit a
/// few centimetres above the floor).
pub const LANDED_HEIGHT: f64 = 0.1;
/// The shortest high-level takeoff or landing, s.
pub const MIN_MANOEUVRE_S: f64 = 1.0;
/// How long after its duration a landing without poses counts as done, s.
pub const LAND_GRACE_S: f64 = 1.0;

/// What the runtime must do on the drone's link.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MissionCommand {
    /// Open the link (bounded by `connect_timeout_s`).
    Connect,
    /// Write the parameters: Kalman estimator, high-level commander on, reset the estimator.
    Configure,
    /// Arm the motors.
    Arm,
    /// High-level takeoff.
    Takeoff {
        /// Height, m.
        height: f64,
        /// Duration: the climb at [`TAKEOFF_SPEED`], at least [`MIN_MANOEUVRE_S`], at most
        /// `takeoff_timeout_s`.
        duration: Duration,
    },
    /// Hand the commander back from streamed setpoints to the high-level commander.
    NotifySetpointStop,
    /// High-level landing.
    Land {
        /// Duration: the descent at [`LAND_SPEED`], at least [`MIN_MANOEUVRE_S`], and with
        /// its [`LAND_GRACE_S`] within `land_timeout_s`, from any height.
        duration: Duration,
    },
    /// Disarm the motors.
    Disarm,
}

/// What the link reported.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MissionInput {
    /// The link is open.
    Connected,
    /// The parameters are written.
    Configured,
    /// The motors are armed.
    Armed,
    /// The motors are disarmed.
    Disarmed,
    /// The link is lost (no ack for `link_lost_s`) or could not be opened.
    LinkLost,
    /// The telemetry log block (battery, power and supervisor state, the link-silence
    /// timer's samples) could not be started: the drone would fly without its failsafe
    /// inputs, so it is refused before arming (docs/failsafes.md).
    NoTelemetry,
}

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
}

/// Where a mission is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Phase {
    /// Waiting for the link.
    Connecting,
    /// Waiting for the parameters to be written.
    Configuring,
    /// Waiting for a fresh pose at the start.
    AwaitingPose,
    /// Waiting for the motors to arm.
    Arming,
    /// Armed on its start, waiting for [`Mission::take_off`].
    Ready,
    /// Climbing to the takeoff height.
    TakingOff,
    /// Flying the planner's setpoints.
    Flying,
    /// Arrived; holding at the goal until [`Mission::land`].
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
        }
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
        matches!(self.phase, Phase::Done | Phase::Refused(_) | Phase::LinkLost | Phase::LandTimeout)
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
            (Phase::Configuring, MissionInput::Configured) => self.enter(Phase::AwaitingPose, now),
            (Phase::Arming, MissionInput::Armed) => self.enter(Phase::Ready, now),
            (Phase::Disarming, MissionInput::Disarmed) => self.enter(Phase::Done, now),
            (Phase::Disarming, MissionInput::LinkLost) => self.enter(Phase::Done, now),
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
            // A late or repeated report changes nothing.
            _ => {}
        }
    }

    /// The drone's latest pose and how fresh it is: decides the takeoff permit, the end of
    /// the takeoff and the end of the landing.
    pub fn handle_pose(&mut self, now: f64, pose: Option<&Pose>, freshness: Freshness) {
        let fresh = if freshness == Freshness::Fresh { pose } else { None };
        match (self.phase, fresh) {
            (Phase::AwaitingPose, Some(p)) => {
                let off = (p.position.xy() - self.start).norm();
                if off <= self.start_tolerance {
                    self.enter(Phase::Arming, now);
                    self.commands.push_back(MissionCommand::Arm);
                } else {
                    self.enter(Phase::Refused(Refusal::NotAtStart(off)), now);
                }
            }
            (Phase::TakingOff, Some(p)) if (p.position.z - self.height).abs() <= TAKEOFF_TOLERANCE => {
                self.enter(Phase::Flying, now);
            }
            (Phase::Landing, Some(p)) if p.position.z <= LANDED_HEIGHT => self.landed(now),
            _ => {}
        }
    }

    fn landed(&mut self, now: f64) {
        self.enter(Phase::Disarming, now);
        self.commands.push_back(MissionCommand::Disarm);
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
            self.enter(Phase::Holding, now);
        }
    }

    /// Land in place (arrival of the fleet, a failsafe, Ctrl-C). A drone still on the
    /// ground ends its mission instead.
    pub fn land(&mut self, now: f64, height: f64) {
        match self.phase {
            Phase::Flying | Phase::Holding | Phase::TakingOff => {
                if self.streams_setpoints() {
                    // Streamed setpoints override the high-level commander until this.
                    self.commands.push_back(MissionCommand::NotifySetpointStop);
                }
                // A glitched or spoofed height (1e25 m) still lands within the timeout.
                let limit = self.land_timeout_s - LAND_GRACE_S;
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
            Phase::Connecting | Phase::Configuring | Phase::AwaitingPose | Phase::Arming => {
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
            | Phase::Arming
            | Phase::Disarming => self.connect_timeout_s,
            Phase::TakingOff => self.takeoff_timeout_s,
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
        if now < deadline {
            return;
        }
        match self.phase {
            Phase::AwaitingPose => self.enter(Phase::Refused(Refusal::Untracked), now),
            Phase::Connecting | Phase::Configuring | Phase::Arming => {
                self.commands.clear();
                self.enter(Phase::Refused(Refusal::Timeout), now);
            }
            Phase::Disarming => self.enter(Phase::Done, now),
            Phase::TakingOff => self.land(now, height.unwrap_or(self.height)),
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
mod tests {
    use super::*;
    use crate::pose_store::Vec3;

    fn mission() -> (Mission, crate::Fleet) {
        let fleet = crate::check_str(crate::testkit::BASE, "t.toml").fleet.unwrap();
        (Mission::new(&fleet.drones[0], &fleet.safety, 0.0), fleet)
    }

    fn pose(t: f64, x: f64, y: f64, z: f64) -> Pose {
        Pose { time: t, position: Vec3::new(x, y, z), orientation: None }
    }

    fn secs(s: f64) -> Duration {
        Duration::from_secs_f64(s)
    }

    fn drain(m: &mut Mission) -> Vec<MissionCommand> {
        std::iter::from_fn(|| m.poll_command()).collect()
    }

    /// cf1 starts at (-1, -1) and takes off to 1 m.
    fn to_ready(m: &mut Mission) {
        assert_eq!(drain(m), [MissionCommand::Connect]);
        m.handle_input(0.5, MissionInput::Connected);
        assert_eq!(drain(m), [MissionCommand::Configure]);
        m.handle_input(1.0, MissionInput::Configured);
        assert_eq!(m.phase(), Phase::AwaitingPose);
        m.handle_pose(1.1, Some(&pose(1.1, -1.05, -0.97, 0.03)), Freshness::Fresh);
        assert_eq!(drain(m), [MissionCommand::Arm]);
        m.handle_input(1.2, MissionInput::Armed);
        assert_eq!(m.phase(), Phase::Ready);
    }

    #[test]
    fn the_whole_mission_in_order() {
        let (mut m, _) = mission();
        to_ready(&mut m);
        m.take_off(2.0);
        assert_eq!(drain(&mut m), [MissionCommand::Takeoff { height: 1.0, duration: secs(2.5) }]);
        m.handle_pose(3.0, Some(&pose(3.0, -1.0, -1.0, 0.5)), Freshness::Fresh);
        assert_eq!(m.phase(), Phase::TakingOff);
        m.handle_pose(4.4, Some(&pose(4.4, -1.0, -1.0, 0.95)), Freshness::Fresh);
        assert!(m.streams_setpoints());
        m.arrived(10.0);
        assert_eq!(m.phase(), Phase::Holding);
        m.land(12.0, 1.0);
        assert_eq!(
            drain(&mut m),
            [MissionCommand::NotifySetpointStop, MissionCommand::Land { duration: secs(1.0 / LAND_SPEED) }]
        );
        m.handle_pose(14.0, Some(&pose(14.0, 1.0, 1.0, 0.4)), Freshness::Fresh);
        assert_eq!(m.phase(), Phase::Landing);
        m.handle_pose(15.0, Some(&pose(15.0, 1.0, 1.0, 0.04)), Freshness::Fresh);
        assert_eq!(drain(&mut m), [MissionCommand::Disarm]);
        m.handle_input(15.2, MissionInput::Disarmed);
        assert_eq!(m.phase(), Phase::Done);
        assert!(m.finished() && !m.airborne());
    }

    #[test]
    fn takeoff_is_refused_off_the_start_or_untracked() {
        let (mut m, _) = mission();
        m.handle_input(0.5, MissionInput::Connected);
        m.handle_input(1.0, MissionInput::Configured);
        // A stale pose decides nothing; a fresh one 0.3 m off the start refuses.
        m.handle_pose(1.1, Some(&pose(0.9, -1.3, -1.0, 0.03)), Freshness::Stale);
        assert_eq!(m.phase(), Phase::AwaitingPose);
        m.handle_pose(1.2, Some(&pose(1.2, -1.3, -1.0, 0.03)), Freshness::Fresh);
        assert!(matches!(m.phase(), Phase::Refused(Refusal::NotAtStart(d)) if (d - 0.3).abs() < 1e-9));
        m.take_off(2.0);
        assert!(!drain(&mut m).contains(&MissionCommand::Arm));
        let (mut m, f) = mission();
        m.handle_input(0.5, MissionInput::Connected);
        m.handle_input(1.0, MissionInput::Configured);
        assert_eq!(m.poll_timeout(), Some(1.0 + f.safety.connect_timeout_s));
        m.handle_timeout(5.0, Freshness::Never, None);
        assert_eq!(m.phase(), Phase::AwaitingPose);
        m.handle_timeout(11.0, Freshness::Never, None);
        assert_eq!(m.phase(), Phase::Refused(Refusal::Untracked));
    }

    #[test]
    fn a_takeoff_that_never_reaches_its_height_lands() {
        let (mut m, f) = mission();
        to_ready(&mut m);
        m.take_off(2.0);
        drain(&mut m);
        m.handle_timeout(2.0 + f.safety.takeoff_timeout_s, Freshness::Fresh, Some(0.3));
        assert_eq!(m.phase(), Phase::Landing);
        // No NotifySetpointStop: nothing was streamed yet.
        assert_eq!(drain(&mut m), [MissionCommand::Land { duration: secs(1.0) }]);
    }

    #[test]
    fn a_landing_without_poses_ends_by_its_duration_and_with_poses_times_out() {
        let (mut m, f) = mission();
        to_ready(&mut m);
        m.take_off(2.0);
        m.handle_pose(4.0, Some(&pose(4.0, -1.0, -1.0, 1.0)), Freshness::Fresh);
        m.land(5.0, 1.0);
        drain(&mut m);
        let lands_by = 5.0 + 1.0 / LAND_SPEED + 1.0;
        assert_eq!(m.poll_timeout(), Some(lands_by));
        m.handle_timeout(lands_by, Freshness::Lost, Some(1.0));
        assert_eq!(drain(&mut m), [MissionCommand::Disarm]);
        let (mut m, _) = mission();
        to_ready(&mut m);
        m.take_off(2.0);
        m.handle_pose(4.0, Some(&pose(4.0, -1.0, -1.0, 1.0)), Freshness::Fresh);
        m.land(5.0, 1.0);
        m.handle_timeout(lands_by, Freshness::Fresh, Some(0.8));
        assert_eq!(m.phase(), Phase::Landing);
        m.handle_timeout(5.0 + f.safety.land_timeout_s, Freshness::Fresh, Some(0.8));
        assert_eq!(m.phase(), Phase::LandTimeout);
    }

    #[test]
    fn link_loss_refuses_on_the_ground_and_is_reported_in_the_air() {
        let (mut m, _) = mission();
        m.handle_input(0.5, MissionInput::LinkLost);
        assert_eq!(m.phase(), Phase::Refused(Refusal::LinkLost));
        let (mut m, _) = mission();
        to_ready(&mut m);
        m.take_off(2.0);
        m.handle_pose(4.0, Some(&pose(4.0, -1.0, -1.0, 1.0)), Freshness::Fresh);
        m.handle_input(5.0, MissionInput::LinkLost);
        assert_eq!(m.phase(), Phase::LinkLost);
        assert!(m.airborne() && m.finished());
        assert_eq!(m.poll_command(), None);
    }

    /// A drone whose telemetry did not start is never armed: no Arm command follows, and
    /// its pose at the start changes nothing (issue 16).
    #[test]
    fn a_drone_without_telemetry_is_refused_before_arming() {
        let (mut m, _) = mission();
        assert_eq!(drain(&mut m), [MissionCommand::Connect]);
        m.handle_input(0.5, MissionInput::NoTelemetry);
        assert_eq!(m.phase(), Phase::Refused(Refusal::NoTelemetry));
        assert!(m.finished() && !m.airborne());
        m.handle_input(0.6, MissionInput::Connected);
        m.handle_pose(1.1, Some(&pose(1.1, -1.0, -1.0, 0.03)), Freshness::Fresh);
        m.take_off(2.0);
        assert_eq!(drain(&mut m), []);
        assert_eq!(m.phase().to_string(), "refused: telemetry did not start");
        // Later than that it still never flies: armed and ready, it disarms; in the air, it lands.
        let (mut m, _) = mission();
        to_ready(&mut m);
        m.handle_input(1.5, MissionInput::NoTelemetry);
        assert_eq!(m.phase(), Phase::Refused(Refusal::NoTelemetry));
        assert_eq!(drain(&mut m), [MissionCommand::Disarm]);
        let (mut m, _) = mission();
        to_ready(&mut m);
        m.take_off(2.0);
        drain(&mut m);
        m.handle_input(2.5, MissionInput::NoTelemetry);
        assert_eq!(m.phase(), Phase::Landing);
        assert!(matches!(drain(&mut m)[..], [MissionCommand::Land { .. }]));
    }

    /// A spoofed or glitched Motive height (issue 16: z = 1e25 m) lands within
    /// `land_timeout_s`, and no height makes a duration that panics.
    #[test]
    fn a_huge_height_lands_within_the_timeout() {
        for height in [1e25, f64::MAX, f64::INFINITY, f64::NAN, -1e25] {
            let (mut m, f) = mission();
            to_ready(&mut m);
            m.take_off(2.0);
            m.handle_pose(4.0, Some(&pose(4.0, -1.0, -1.0, 1.0)), Freshness::Fresh);
            drain(&mut m);
            m.land(5.0, height);
            let land = drain(&mut m).into_iter().find_map(|c| match c {
                MissionCommand::Land { duration } => Some(duration),
                _ => None,
            });
            let limit = f.safety.land_timeout_s;
            assert!(land.is_some_and(|d| d.as_secs_f64() + LAND_GRACE_S <= limit), "{height}: {land:?}");
            assert!(m.poll_timeout().is_some_and(|t| t <= 5.0 + limit), "{height}");
            // Without poses it counts as landed by its deadline; with them it times out.
            let deadline = m.poll_timeout().unwrap_or(f64::INFINITY);
            m.handle_timeout(deadline, Freshness::Lost, None);
            assert_eq!(m.phase(), Phase::Disarming, "{height}");
        }
        // A takeoff to a height no fleet file allows is bounded by its timeout too.
        let (_, fleet) = mission();
        let mut drone = fleet.drones[0].clone();
        drone.takeoff_height = 1e25;
        let mut m = Mission::new(&drone, &fleet.safety, 0.0);
        to_ready(&mut m);
        m.take_off(2.0);
        let takeoff = drain(&mut m);
        let limit = secs(fleet.safety.takeoff_timeout_s);
        assert!(
            matches!(takeoff[..], [MissionCommand::Takeoff { duration, .. }] if duration <= limit),
            "{takeoff:?}"
        );
    }

    #[test]
    fn landing_before_takeoff_cancels() {
        let (mut m, _) = mission();
        to_ready(&mut m);
        m.land(1.5, 0.0);
        assert_eq!(m.phase(), Phase::Refused(Refusal::Cancelled));
        assert_eq!(drain(&mut m), [MissionCommand::Disarm]);
        let (mut m, _) = mission();
        m.handle_timeout(0.0 + 10.0, Freshness::Never, None);
        assert_eq!(m.phase(), Phase::Refused(Refusal::Timeout));
    }
}
