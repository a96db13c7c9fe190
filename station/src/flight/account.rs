//! The flight's measurements ([`FlightLog`]), kept by the flight itself: every tick's
//! positions, phases and legs, and every event as the runtime takes it, so that the
//! summary is the flight's and a replay's is the same.

use rpf_planner::Method;

use super::Flight;
use crate::summary::{FlightLog, Summary};

impl<M: Method> Flight<M> {
    /// Adds the tick at `now` to the log (into buffers sized at construction).
    pub(super) fn observe(&mut self, now: f64) {
        for (i, m) in self.missions.iter().enumerate() {
            self.observed.positions[i] = self.poses.latest(i).map(|p| p.position);
            self.observed.phases[i] = m.phase();
            self.observed.legs[i] = m.leg();
        }
        let o = &self.observed;
        self.log.observe(now, &o.positions, &o.phases, &o.legs);
    }

    /// The flight's measurements so far (its trajectories for the summary's plot).
    pub fn log(&self) -> &FlightLog {
        &self.log
    }

    /// The flight's summary, with every mission's phase as it is now.
    pub fn summary(&self) -> Summary {
        let phases: Vec<_> = self.missions.iter().map(crate::Mission::phase).collect();
        self.log.summary(&phases)
    }
}
