//! What the operator sees: on a terminal, a status table redrawn about twice a second with
//! events printed above it; otherwise (a pipe, a log file, CI) one log line per event and a
//! status line per drone every few seconds, through `tracing`. Both only queue
//! ([`crate::terminal`]): a terminal that stops reading never stalls the loop.

use rpf_station::status::{StatusRow, describe_event, render_table};
use rpf_station::{Flight, FlightEvent, OperatorCommand, StopReport};

/// How to show progress.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StatusMode {
    /// A live table (stdout is a terminal).
    Table,
    /// Log lines.
    Log,
    /// Nothing but warnings.
    Quiet,
}

impl StatusMode {
    /// A table when stdout is a terminal, log lines otherwise.
    pub fn detect() -> Self {
        if console::Term::stdout().is_term() { StatusMode::Table } else { StatusMode::Log }
    }
}

/// The operator's view of a run.
pub struct Output {
    mode: StatusMode,
    names: Vec<String>,
    last_table: f64,
    last_log: f64,
}

/// Seconds between table redraws.
const TABLE_EVERY_S: f64 = 0.5;
/// Seconds between status lines in log mode.
const LOG_EVERY_S: f64 = 5.0;

impl Output {
    /// An output for the drones `names` (in fleet order).
    pub fn new(mode: StatusMode, names: Vec<String>) -> Self {
        Output { mode, names, last_table: f64::NEG_INFINITY, last_log: f64::NEG_INFINITY }
    }

    /// Something happened at station time `t`; a `warning` is shown even when quiet.
    pub fn event(&mut self, t: f64, text: &str, warning: bool) {
        match self.mode {
            // The event goes above the table, which the writer draws again below it.
            StatusMode::Table => crate::terminal::stdout().line(format!("{t:8.2} s  {text}")),
            StatusMode::Log | StatusMode::Quiet if warning => tracing::warn!("{t:8.2} s  {text}"),
            StatusMode::Log => tracing::info!("{t:8.2} s  {text}"),
            StatusMode::Quiet => {}
        }
    }

    /// A tick ran: redraw the table or log the status when it is time.
    pub fn tick(&mut self, t: f64, flight: &Flight) {
        let every = match self.mode {
            StatusMode::Table => TABLE_EVERY_S,
            StatusMode::Log => LOG_EVERY_S,
            StatusMode::Quiet => return,
        };
        let last = if self.mode == StatusMode::Table { self.last_table } else { self.last_log };
        if t - last < every {
            return;
        }
        let names: Vec<&str> = self.names.iter().map(String::as_str).collect();
        let rows = rows(t, flight, &names);
        let mut table = String::new();
        render_table(&format!("rpf  t = {t:.1} s"), &rows, &mut table);
        if self.mode == StatusMode::Table {
            self.last_table = t;
            crate::terminal::stdout().table(table);
        } else {
            self.last_log = t;
            for line in table.lines() {
                tracing::info!("{line}");
            }
        }
    }

    /// The run is over: leave the last table on screen.
    pub fn finish(&mut self) {
        if self.mode == StatusMode::Table {
            crate::terminal::stdout().end_table();
        }
    }
}

/// The status table's rows at `t`.
pub fn rows<'a>(t: f64, flight: &Flight, names: &[&'a str]) -> Vec<StatusRow<'a>> {
    flight
        .missions()
        .iter()
        .enumerate()
        .map(|(i, m)| StatusRow {
            name: names.get(i).copied().unwrap_or("?"),
            phase: m.phase(),
            position: flight.poses().latest(i).map(|p| p.position),
            goal_distance: flight.goal_distance(i),
            battery_v: flight.batteries()[i],
            link_quality: flight.link_quality()[i],
            pose_age_s: flight.poses().age(i, t),
            gains: flight.gains()[i],
            leg: Some((m.leg(), m.leg_count())),
            held: flight.held_drone(i),
            enabled: flight.enabled(i),
        })
        .collect()
}

/// Whether the operator is warned of `event` (shown even with `-q`, WARNING on
/// `/station/log`): the failsafes, a drone refused or lost, emergency stops and the
/// drones' word on them. A refused command is warned of where it is refused.
pub fn warning(event: &FlightEvent) -> bool {
    use rpf_station::{Phase, Refusal, StopReport};
    match event {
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
        | FlightEvent::StopWord { report: StopReport::Unconfirmed { .. }, .. }
        | FlightEvent::Command(OperatorCommand::StopDrone { .. }) => true,
        _ => false,
    }
}

/// A flight event as the operator reads it.
pub fn describe(event: &FlightEvent, names: &[String]) -> String {
    let name = |i: usize| names.get(i).map_or("?", String::as_str);
    match event {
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
        FlightEvent::LandArrived { drones } => format!("every flying drone has arrived: landing {drones}"),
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
            rpf_station::flight::STOP_WORD_WAIT_S
        ),
        FlightEvent::StopTimeout => "drones still airborne after land_timeout_s: emergency stop".to_owned(),
        FlightEvent::Command(c) => match c {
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
        },
        FlightEvent::PosesRejected(r) => format!(
            "{}: {} mocap pose{} refused, counted as lost samples (latest: {})",
            name(r.drone),
            r.count,
            if r.count == 1 { "" } else { "s" },
            r.latest
        ),
    }
}
