//! The emergency stop, from the request to every drone's word on it: the flight is over
//! only once each drone sent one has said what became of it (rpf-link confirms a stop by
//! the drone's own `supervisor.info`), or the wait for its word ran out.

use rpf_planner::Method;

use super::{Flight, FlightEvent, LinkCommand, Stop};
use crate::mission::Phase;

/// How long the flight waits after an emergency stop for each drone's word on it, s: rpf-link
/// retries an unconfirmed stop by every means the release has within a second
/// (`rpf_link::stop`), and a drone that says nothing by then has a silent link.
pub const STOP_WORD_WAIT_S: f64 = 2.0;

impl<M: Method> Flight<M> {
    /// The operator asks for an emergency stop (second Ctrl-C): every drone with a link
    /// gets one, and the flight is over.
    pub fn emergency_stop(&mut self, now: f64) {
        if self.stop == Stop::Emergency {
            return;
        }
        self.stop = Stop::Emergency;
        self.stop_deadline = now + STOP_WORD_WAIT_S;
        self.planning.set_paused(false);
        self.events.push_back((now, FlightEvent::EmergencyStop));
        self.commands.retain(|_| false);
        for (i, m) in self.missions.iter().enumerate() {
            let connected = !matches!(m.phase(), Phase::Connecting | Phase::Refused(_) | Phase::LinkLost);
            if self.enabled[i] && connected {
                self.commands.push_back((i, LinkCommand::EmergencyStop));
                self.stop_awaited[i] = true;
            }
        }
    }

    /// Past the wait for the drones' word: each that said nothing is reported so.
    pub(super) fn stop_words_due(&mut self, now: f64) {
        if now < self.stop_deadline {
            return;
        }
        for (drone, awaited) in self.stop_awaited.iter_mut().enumerate() {
            if std::mem::take(awaited) {
                self.events.push_back((now, FlightEvent::StopUnanswered { drone }));
            }
        }
    }
}
