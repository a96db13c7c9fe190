//! Everything the flight asks of the runtime, one at a time, through one call
//! ([`Flight::poll_output`]), as quinn-proto's `Connection` hands quinn its transmits and
//! events: the poses to forward, the tick's setpoints and gains, the links' commands and
//! the events. The runtime only carries them out (sends, records, tells).
//!
//! Drain it after every input (`handle_*`, `tick`, `command`, `stop`). Within one input
//! the order is fixed: the forwards of a frame first (the datagram-to-CRTP path is the
//! tightest), then the tick's setpoints and gains, then the commands, then the events,
//! which is the order the station loop sent and recorded them in before one call carried
//! them all, so recordings replay the same.

use rpf_planner::Method;

use super::{Flight, FlightEvent, Forward, LinkCommand, OperatorCommand, Stop};
use crate::planning::Action;

/// One thing the runtime is to do.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FlightOutput {
    /// Forward a pose to a drone's estimator, by its radio's broadcast or on its own link
    /// ([`Forward::via`]).
    Forward(Forward),
    /// Stream drone `drone` the setpoint of the tick at `time` (an action that has one).
    Setpoint {
        /// The tick's station time, s.
        time: f64,
        /// The drone.
        drone: usize,
        /// What the tick decided for it.
        action: Action,
    },
    /// The planner's gains (η, λ) for drone `drone` at the tick at `time`, for the
    /// recording.
    Gains {
        /// The tick's station time, s.
        time: f64,
        /// The drone.
        drone: usize,
        /// η.
        eta: f64,
        /// λ.
        lambda: f64,
    },
    /// Send `command` on drone `drone`'s link.
    Command {
        /// The drone.
        drone: usize,
        /// What to send.
        command: LinkCommand,
    },
    /// Tell and record an event ([`FlightEvent::kind`], [`FlightEvent::text`], …).
    Event {
        /// When it happened, station s.
        time: f64,
        /// What.
        event: FlightEvent,
    },
}

/// How far the runtime has taken the last tick's setpoints and gains.
#[derive(Clone, Copy, Debug)]
pub(super) struct TickOut {
    time: f64,
    setpoint: usize,
    gain: usize,
}

impl TickOut {
    /// The tick at `time`, nothing of it taken yet.
    pub(super) fn new(time: f64) -> Self {
        TickOut { time, setpoint: 0, gain: 0 }
    }
}

impl<M: Method> Flight<M> {
    /// The next thing to do, or `None` when the flight has asked for everything its inputs
    /// so far caused (see the module docs for the order).
    pub fn poll_output(&mut self) -> Option<FlightOutput> {
        if let Some(forward) = self.forwards.pop_front() {
            return Some(FlightOutput::Forward(forward));
        }
        if let Some(output) = self.poll_tick() {
            return Some(output);
        }
        if let Some((drone, command)) = self.commands.pop_front() {
            return Some(FlightOutput::Command { drone, command });
        }
        let (time, event) = self.events.pop_front()?;
        self.account(&event);
        Some(FlightOutput::Event { time, event })
    }

    /// The last tick's next setpoint, then its next gains. After an emergency stop nothing
    /// streams ([`Flight::actions`]).
    fn poll_tick(&mut self) -> Option<FlightOutput> {
        let out = self.tick_out.as_mut()?;
        let actions: &[Action] = if self.stop == Stop::Emergency { &[] } else { self.planning.actions() };
        while let Some(action) = actions.get(out.setpoint) {
            let drone = out.setpoint;
            out.setpoint += 1;
            if action.setpoint().is_some() {
                return Some(FlightOutput::Setpoint { time: out.time, drone, action: *action });
            }
        }
        let gains = self.planning.gains();
        while let Some(g) = gains.get(out.gain) {
            let drone = out.gain;
            out.gain += 1;
            if let Some((eta, lambda)) = *g {
                return Some(FlightOutput::Gains { time: out.time, drone, eta, lambda });
            }
        }
        self.tick_out = None;
        None
    }

    /// The flight's own account of an event as the runtime takes it: a landing's reason,
    /// an operator's goal as the drone's new last leg ([`crate::FlightLog::redirected`]),
    /// whether the operator stopped the flight.
    fn account(&mut self, event: &FlightEvent) {
        if let FlightEvent::Command(OperatorCommand::Goal { drone, goal, .. }) = *event
            && let Some(m) = self.missions.get(drone)
        {
            self.log.redirected(drone, m.leg(), goal);
        }
        self.log.note(event);
        // Landing all or an emergency stop is the operator's stop, as a signal is.
        if matches!(event, FlightEvent::Command(OperatorCommand::LandAll | OperatorCommand::EmergencyStop)) {
            self.operator_stopped = true;
        }
    }
}

/// The fleet-decision tests read one kind of output at a time.
#[cfg(test)]
impl<M: Method> Flight<M> {
    /// The next queued link command, leaving the other outputs queued.
    pub(crate) fn poll_command(&mut self) -> Option<(usize, LinkCommand)> {
        self.commands.pop_front()
    }

    /// The next queued event, leaving the other outputs queued.
    pub(crate) fn poll_event(&mut self) -> Option<(f64, FlightEvent)> {
        let (time, event) = self.events.pop_front()?;
        self.account(&event);
        Some((time, event))
    }

    /// The next queued forward, leaving the other outputs queued.
    pub(crate) fn poll_forward(&mut self) -> Option<Forward> {
        self.forwards.pop_front()
    }
}
