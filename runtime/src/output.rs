//! What the operator sees: on a terminal, a status table redrawn about twice a second with
//! events printed above it; otherwise (a pipe, a log file, CI) one log line per event and a
//! status line per drone every few seconds, through `tracing`. Both only queue
//! ([`crate::terminal`]): a terminal that stops reading never stalls the loop.

use rpf_station::status::{StatusRow, render_table};
use rpf_station::{Flight, FlightEvent};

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

/// A flight event as the operator reads it (the station's words:
/// [`FlightEvent::text`]).
pub fn describe(event: &FlightEvent, names: &[String]) -> String {
    event.text(names)
}
