//! What the operator may change in one drone's mission while it runs: a new goal (and its
//! height), a take-off again after a landing, and this drone's own emergency stop. The
//! fleet-wide rules that decide whether each is allowed are the flight's
//! (`crate::flight::operator`); these only carry it out.

use rpf_planner::Vec2;

use super::{Mission, MissionCommand, Phase};

impl Mission {
    /// The operator sends the drone to `goal` to land there: it replaces the legs left, so
    /// this becomes its last ([`Mission::last_leg`]). A drone flying a leg flies this one in
    /// its stead (the leg keeps its number); one holding at a goal sets off on a new leg
    /// (the next number), so that leg numbers, as the summary counts them, only grow. A
    /// drone not yet in the air flies it after its take-off. Returns whether it was taken:
    /// a landing or finished mission takes no goal.
    pub fn redirect(&mut self, now: f64, goal: Vec2) -> bool {
        self.redirect_at(now, goal, None)
    }

    /// [`Mission::redirect`] with the leg's height `z`, m (`None`: the height it flies at
    /// now). The planner moves the setpoint to it at [`super::LEG_CLIMB_SPEED`] along the
    /// leg; the flight checked it against the geofence's top.
    pub fn redirect_at(&mut self, now: f64, goal: Vec2, z: Option<f64>) -> bool {
        match self.phase {
            Phase::Holding => {
                self.leg = self.leg.saturating_add(1);
                self.enter(Phase::Flying, now);
            }
            Phase::Connecting
            | Phase::Configuring
            | Phase::AwaitingPose
            | Phase::Checking
            | Phase::Arming
            | Phase::Ready
            | Phase::TakingOff
            | Phase::Flying => {}
            Phase::Landing
            | Phase::Disarming
            | Phase::Done
            | Phase::Refused(_)
            | Phase::LinkLost
            | Phase::LandTimeout
            | Phase::Stopped => return false,
        }
        self.leg_count = self.leg.saturating_add(1);
        self.redirect = Some(goal);
        if z.is_some() {
            self.redirect_z = z;
        }
        true
    }

    /// The height the drone flies its current leg at, m: the operator's `z` for its goal,
    /// or its take-off height.
    pub fn height(&self) -> f64 {
        self.redirect_z.unwrap_or(self.height)
    }

    /// The height it takes off to, m (the fleet file's `takeoff_height`).
    pub fn takeoff_height(&self) -> f64 {
        self.height
    }

    /// The operator's take-off of a drone it landed (or that landed before the fleet): a
    /// `Done` drone is armed again and, once ready, takes off with the next fleet's go
    /// ([`Mission::take_off`]), to hover where it stands (`here`, its goal now: the other
    /// drones' goals already keep clear of it). Returns whether it was taken.
    pub fn take_off_again(&mut self, now: f64, here: Vec2) -> bool {
        if self.phase != Phase::Done {
            return false;
        }
        self.leg = self.leg.saturating_add(1);
        self.leg_count = self.leg.saturating_add(1);
        self.redirect = Some(here);
        self.redirect_z = None;
        // An arming request to a drone that re-armed itself changes nothing; without the
        // gates (a replay) its sending is what ends the arming.
        self.commands.push_back(MissionCommand::Arm);
        self.enter(Phase::Arming, now);
        true
    }

    /// The operator's emergency stop of this drone alone: nothing more is sent to it but
    /// the stop (the flight sends it), and its mission is over.
    pub fn emergency_stopped(&mut self, now: f64) {
        self.commands.clear();
        self.enter(Phase::Stopped, now);
    }
}
