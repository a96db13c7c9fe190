//! How each [`FlightEvent`] is told: its kind and drone (the recording's `/station/events`
//! and a replay's comparison key on them), whether it is a warning, whether it belongs in
//! the flight's event log and whether the operator reads it, and its text. One owner, so
//! that the terminal, the live view, the recording and a replay say the same.

use super::{FlightEvent, OperatorCommand, StopReport};
use crate::mission::{Phase, Refusal};
use crate::status::describe_event;

impl FlightEvent {
    /// The event's kind as the recording files it (`phase`, `safety`, `operator`, `stop`,
    /// `fleet`) and the drone it concerns, if it is one drone's.
    pub fn kind(&self) -> (&'static str, Option<usize>) {
        match *self {
            FlightEvent::Phase { drone, .. } => ("phase", Some(drone)),
            FlightEvent::Safety(_) => ("safety", None),
            FlightEvent::Stop
            | FlightEvent::EmergencyStop
            | FlightEvent::StopTimeout
            | FlightEvent::Signal { .. }
            | FlightEvent::TimeLimit { .. } => ("operator", None),
            FlightEvent::StopWord { drone, .. } | FlightEvent::StopUnanswered { drone } => {
                ("stop", Some(drone))
            }
            FlightEvent::Command(OperatorCommand::Goal { drone, .. } | OperatorCommand::Land { drone }) => {
                ("operator", Some(drone))
            }
            FlightEvent::Command(_) => ("operator", None),
            _ => ("fleet", None),
        }
    }

    /// Whether the event is in the flight's event log (recorded on `/station/events`,
    /// compared by a replay). Why the fleet stops (a signal, the time limit) is told only:
    /// the [`FlightEvent::Stop`] that follows is the log's, as it was before the flight
    /// took these decisions, so that older recordings replay with the same log.
    pub fn logged(&self) -> bool {
        !matches!(self, FlightEvent::Signal { .. } | FlightEvent::TimeLimit { .. })
    }

    /// Whether the operator is told: a [`FlightEvent::Stop`] is not, since whoever stopped
    /// the fleet (a signal, the time limit, `land_all`, a stalled loop) has told why: one
    /// line per stop.
    pub fn told(&self) -> bool {
        *self != FlightEvent::Stop
    }

    /// Whether the operator is warned (shown even with `-q`, WARNING on `/station/log`):
    /// the failsafes, a drone refused or lost, emergency stops and the drones' word on
    /// them. A refused command is warned of where it is refused.
    pub fn warning(&self) -> bool {
        match self {
            FlightEvent::Phase { phase: Phase::Refused(Refusal::Cancelled), .. } => false,
            FlightEvent::Phase { phase, .. } => {
                matches!(phase, Phase::Refused(_) | Phase::LinkLost | Phase::LandTimeout | Phase::Stopped)
            }
            FlightEvent::Safety(_)
            | FlightEvent::SeparationLand { .. }
            | FlightEvent::PosesRejected(_)
            | FlightEvent::EmergencyStop
            | FlightEvent::StopTimeout
            | FlightEvent::StopUnanswered { .. }
            | FlightEvent::Signal { emergency: true, .. }
            | FlightEvent::StopWord { report: StopReport::Unconfirmed { .. }, .. }
            | FlightEvent::Command(OperatorCommand::StopDrone { .. }) => true,
            _ => false,
        }
    }

    /// The event as the operator reads it; `names` are the drones' in fleet order.
    pub fn text(&self, names: &[String]) -> String {
        let name = |i: usize| names.get(i).map_or("?", String::as_str);
        match self {
            FlightEvent::Phase { drone, phase } => format!("{}: {phase}", name(*drone)),
            FlightEvent::Safety(e) => {
                let names: Vec<&str> = names.iter().map(String::as_str).collect();
                describe_event(e, &names)
            }
            FlightEvent::Preflight { drone, passed } => format!(
                "{}: pre-flight checks passed: {}, position variance {:.1e} m², estimate {:.3} m from Motive{}",
                name(*drone),
                if passed.battery_v.is_nan() {
                    "battery not logged".to_owned()
                } else {
                    format!("battery {:.2} V", passed.battery_v)
                },
                passed.variance_m2,
                passed.estimate_off,
                if passed.needs_arming { "; arming it" } else { "" }
            ),
            FlightEvent::Leg { drone, leg, legs, goal } => {
                format!("{}: leg {} of {legs}, to ({:.2}, {:.2})", name(*drone), leg + 1, goal.x, goal.y)
            }
            FlightEvent::TakeOff { drones } => format!("take off: {drones} drones"),
            FlightEvent::LandArrived { drones } => {
                format!("every flying drone has arrived: landing {drones}")
            }
            FlightEvent::SeparationLand { drone } => {
                format!("{} held for separation too long: landing it", name(*drone))
            }
            FlightEvent::Stop => "stop: landing every drone".to_owned(),
            FlightEvent::EmergencyStop => {
                "emergency stop sent to every drone; waiting for each to report its motors off".to_owned()
            }
            FlightEvent::StopWord { drone, report } => match report {
                StopReport::Confirmed { means, after_s, locked } => format!(
                    "{}: motors off, as it reports{} ({after_s:.2} s after the stop, by {means})",
                    name(*drone),
                    if *locked { " (locked: reboot it before it flies again)" } else { "" }
                ),
                StopReport::Unconfirmed { supervisor_bits } => format!(
                    "{}: emergency stop NOT confirmed: it still reports its motors allowed to run \
                     (supervisor.info 0x{supervisor_bits:04X}) after every means its firmware has; still sending it",
                    name(*drone)
                ),
            },
            FlightEvent::StopUnanswered { drone } => format!(
                "{}: emergency stop unconfirmed: the drone said nothing within {} s (its link is silent)",
                name(*drone),
                super::STOP_WORD_WAIT_S
            ),
            FlightEvent::StopTimeout => {
                "drones still airborne after land_timeout_s: emergency stop".to_owned()
            }
            FlightEvent::Command(c) => command_text(c, &name),
            FlightEvent::Signal { signal, emergency: false } => {
                let why = match signal {
                    super::StopSignal::Interrupt => "Ctrl-C".to_owned(),
                    other => other.to_string(),
                };
                format!("stop: landing every drone ({why}; Ctrl-C again for an emergency stop)")
            }
            FlightEvent::Signal { signal, emergency: true } => {
                format!("emergency stop ({signal}): sent; each drone's own report follows")
            }
            FlightEvent::TimeLimit { limit_s } => format!("time limit of {limit_s} s reached: landing all"),
            FlightEvent::PosesRejected(r) => format!(
                "{}: {} mocap pose{} refused, counted as lost samples (latest: {})",
                name(r.drone),
                r.count,
                if r.count == 1 { "" } else { "s" },
                r.latest
            ),
        }
    }
}

/// What the operator's accepted command says in the log.
fn command_text<'a>(c: &OperatorCommand, name: &dyn Fn(usize) -> &'a str) -> String {
    match c {
        OperatorCommand::Goal { drone, goal, z } => match z {
            Some(z) => {
                format!("operator: {} → goal [{:.2}, {:.2}] at z {z:.2} m", name(*drone), goal.x, goal.y)
            }
            None => format!("operator: {} → goal [{:.2}, {:.2}]", name(*drone), goal.x, goal.y),
        },
        OperatorCommand::BatchGoal { drone, goal, part, parts, .. } => format!(
            "operator: {} → goal [{:.2}, {:.2}] (part {} of a batch of {parts})",
            name(*drone),
            goal.x,
            goal.y,
            part + 1
        ),
        OperatorCommand::Land { drone } => format!("operator: land {}", name(*drone)),
        OperatorCommand::TakeOff { drone } => format!("operator: take off {}", name(*drone)),
        OperatorCommand::StopDrone { drone } => {
            format!("operator: emergency stop of {} (its motors off; the others fly on)", name(*drone))
        }
        OperatorCommand::LandAll => "operator: land all".to_owned(),
        OperatorCommand::EmergencyStop => "operator: emergency stop".to_owned(),
        OperatorCommand::HoldAll => "operator: hold all".to_owned(),
        OperatorCommand::ResumeAll => "operator: resume all".to_owned(),
    }
}
