//! The flight's side of the progress watch ([`crate::progress`]): a flying drone that has
//! come no closer to its goal for `stall_after_s` lands where it is, rather than hover until
//! its battery is critical (docs/failsafes.md, "No progress").

use rpf_planner::Method;

use super::{Flight, FlightEvent};
use crate::mission::Phase;
use crate::safety::{LandReason, SafetyEvent};

impl<M: Method> Flight<M> {
    /// Watches every flying drone; lands those that stalled. The operator's hold pauses the
    /// watch: a held drone makes no progress by the operator's choice.
    pub(super) fn progress_policy(&mut self, now: f64) {
        let paused = self.planning.paused();
        for i in 0..self.missions.len() {
            let m = &self.missions[i];
            let flying = self.enabled[i] && !paused && m.phase() == Phase::Flying;
            let position = self.poses.latest(i).map(|p| p.position.xy());
            if self.progress.observe(i, now, flying.then(|| m.goal()), position).is_some() {
                let height = self.poses.latest(i).map_or(0.0, |p| p.position.z);
                self.missions[i].land(now, height);
                let landing = SafetyEvent::Land { drone: i, reason: LandReason::NoProgress };
                self.events.push_back((now, FlightEvent::Safety(landing)));
            }
        }
    }
}
