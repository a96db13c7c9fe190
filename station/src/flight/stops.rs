//! Why a flight ends before its missions do: the operator's signals (the first lands
//! every drone, the next is the emergency stop) and the run's time limit.

use rpf_planner::Method;

use super::{Flight, FlightEvent, StopSignal};

impl<M: Method> Flight<M> {
    /// The flight lands every drone once station time `limit_s` has passed (`--time-limit`,
    /// a replay's recorded limit); `None` flies until the missions end.
    #[must_use]
    pub fn with_time_limit(mut self, limit_s: Option<f64>) -> Self {
        self.time_limit = limit_s;
        self
    }

    /// A signal (Ctrl-C, SIGTERM, SIGHUP, SIGQUIT) at `now`: the first lands every drone,
    /// the next, of any kind, is the emergency stop.
    pub fn handle_signal(&mut self, now: f64, signal: StopSignal) {
        self.signals = self.signals.saturating_add(1);
        if self.signals == 1 {
            self.stopped_by = Some(signal);
            self.events.push_back((now, FlightEvent::Signal { signal, emergency: false }));
            self.stop(now);
        } else {
            self.events.push_back((now, FlightEvent::Signal { signal, emergency: true }));
            self.emergency_stop(now);
        }
    }

    /// The signal that first stopped the flight, if one did.
    pub fn stopped_by(&self) -> Option<StopSignal> {
        self.stopped_by
    }

    /// Whether the operator stopped the flight: a signal, or an accepted land-all or
    /// emergency stop ([`crate::OperatorCommand`]), as the runtime took its event.
    pub fn stopped_by_operator(&self) -> bool {
        self.signals > 0 || self.operator_stopped
    }

    /// At a tick: past the time limit, every drone lands (once).
    pub(super) fn time_limit_due(&mut self, now: f64) {
        if let Some(limit_s) = self.time_limit
            && now >= limit_s
            && !self.stopping()
        {
            self.events.push_back((now, FlightEvent::TimeLimit { limit_s }));
            self.stop(now);
        }
    }
}
