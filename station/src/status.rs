//! The live status: one table row per drone, and the safety filter's events as sentences.
//!
//! The phases and the failsafes' reasons read as short lowercase words here ([`fmt::Display`]
//! for [`Phase`], [`Refusal`], [`LandReason`], [`HoldReason`]), shared by the table, the
//! summary and the logs.
//!
//! Pure string rendering, so the runtime decides where it goes: on a terminal it redraws
//! the table about twice a second (it adds the cursor movement; nothing here writes a
//! control code), otherwise it logs [`describe_event`]'s lines through `tracing`.
//!
//! ```
//! use rpf_station::status::{StatusRow, render_table};
//! use rpf_station::{Phase, Vec3};
//!
//! let rows = [
//!     StatusRow {
//!         position: Some(Vec3::new(-0.5, 0.25, 1.0)),
//!         goal_distance: Some(1.5),
//!         battery_v: Some(3.95),
//!         link_quality: Some(0.98),
//!         pose_age_s: Some(0.008),
//!         gains: Some((0.05, 2.0)),
//!         ..StatusRow::new("cf1", Phase::Flying)
//!     },
//!     StatusRow::new("cf2", Phase::AwaitingPose),
//! ];
//! let mut table = String::new();
//! render_table("rpf sim · 12.3 s", &rows, &mut table);
//! let cells = |line: &str| line.split_whitespace().map(str::to_owned).collect::<Vec<_>>();
//! let lines: Vec<&str> = table.lines().collect();
//! assert_eq!(cells(lines[2]).join(" "), "cf1 flying -0.50 0.25 1.00 1.50 m 3.95 V 98 % 8 ms 0.050 2.000");
//! assert_eq!(cells(lines[3]).join(" "), "cf2 awaiting pose - - - - - - - - -");
//! ```
//!
//! renders (each line padded to the table's width):
//!
//! ```text
//! rpf sim · 12.3 s
//! drone  state               x       y       z  to goal  battery   link  pose age       η       λ
//! cf1    flying          -0.50    0.25    1.00   1.50 m   3.95 V   98 %      8 ms   0.050   2.000
//! cf2    awaiting pose       -       -       -        -        -      -         -       -       -
//! ```

use std::fmt::{self, Write as _};

use crate::mission::{Phase, Refusal};
use crate::pose_store::Vec3;
use crate::preflight::SupervisorRefusal;
use crate::safety::{HoldReason, LandReason, SafetyEvent};

/// One drone's line of the live status.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StatusRow<'a> {
    /// Its name.
    pub name: &'a str,
    /// Its mission's phase.
    pub phase: Phase,
    /// Its latest mocap position, m.
    pub position: Option<Vec3>,
    /// Horizontal distance to its goal, m.
    pub goal_distance: Option<f64>,
    /// Its latest battery voltage, V.
    pub battery_v: Option<f64>,
    /// The share of packets acknowledged recently, 0 to 1.
    pub link_quality: Option<f64>,
    /// Age of its latest mocap pose, s.
    pub pose_age_s: Option<f64>,
    /// The planner's gains (η, λ) this tick.
    pub gains: Option<(f64, f64)>,
    /// The leg it is on (0-based) and how many it flies, for a drone of several legs:
    /// its state reads "flying 2/3".
    pub leg: Option<(usize, usize)>,
    /// The operator's hold keeps it where it is ([`crate::Flight::held_drone`]): its state
    /// reads "held".
    pub held: bool,
    /// Enabled in the fleet file; a disabled drone's state reads "disabled".
    pub enabled: bool,
}

impl<'a> StatusRow<'a> {
    /// A row with nothing known but the name and phase.
    pub fn new(name: &'a str, phase: Phase) -> Self {
        StatusRow {
            name,
            phase,
            position: None,
            goal_distance: None,
            battery_v: None,
            link_quality: None,
            pose_age_s: None,
            gains: None,
            leg: None,
            held: false,
            enabled: true,
        }
    }
}

/// The table's columns: header and whether values align right (numbers do).
const COLUMNS: [(&str, bool); 11] = [
    ("drone", false),
    ("state", false),
    ("x", true),
    ("y", true),
    ("z", true),
    ("to goal", true),
    ("battery", true),
    ("link", true),
    ("pose age", true),
    ("η", true),
    ("λ", true),
];

/// Minimum widths, so the numeric columns keep their place from one refresh to the next
/// while values come and go: "-1.50", "12.34 m", "3.95 V", "100 %", "1000 ms", "0.050".
const MIN_WIDTHS: [usize; 11] = [5, 5, 6, 6, 6, 7, 7, 5, 8, 6, 6];

/// The cells of one row, `-` where a value is missing.
fn cells(row: &StatusRow<'_>) -> [String; 11] {
    let or_dash = |v: Option<String>| v.unwrap_or_else(|| "-".to_owned());
    let coord = |i: usize| or_dash(row.position.map(|p| format!("{:.2}", p[i])));
    [
        row.name.to_owned(),
        match row.leg {
            Some((k, n)) if n > 1 && row.enabled => {
                format!("{} {}/{n}", state_words(row.phase, row.held, row.enabled), k + 1)
            }
            _ => state_words(row.phase, row.held, row.enabled),
        },
        coord(0),
        coord(1),
        coord(2),
        or_dash(row.goal_distance.map(|d| format!("{d:.2} m"))),
        or_dash(row.battery_v.map(|v| format!("{v:.2} V"))),
        or_dash(row.link_quality.map(|q| format!("{:.0} %", q * 100.0))),
        or_dash(row.pose_age_s.map(|a| format!("{:.0} ms", a * 1000.0))),
        or_dash(row.gains.map(|g| format!("{:.3}", g.0))),
        or_dash(row.gains.map(|g| format!("{:.3}", g.1))),
    ]
}

/// Appends the live status to `out`: the title, a header and a line per row, every line
/// padded to the same width (so a redraw over a longer previous table leaves no remnants)
/// and ended by a newline.
pub fn render_table(title: &str, rows: &[StatusRow<'_>], out: &mut String) {
    let cells: Vec<[String; 11]> = rows.iter().map(cells).collect();
    let mut widths = MIN_WIDTHS;
    for (w, (header, _)) in widths.iter_mut().zip(COLUMNS) {
        *w = (*w).max(header.chars().count());
    }
    for row in &cells {
        for (w, cell) in widths.iter_mut().zip(row) {
            *w = (*w).max(cell.chars().count());
        }
    }
    let total = widths.iter().sum::<usize>() + 2 * (widths.len() - 1);
    let _ = writeln!(out, "{title:<total$}");
    let headers = COLUMNS.map(|(h, _)| h.to_owned());
    for row in std::iter::once(&headers).chain(&cells) {
        for (i, ((cell, w), (_, right))) in row.iter().zip(widths).zip(COLUMNS).enumerate() {
            let sep = if i == 0 { "" } else { "  " };
            let _ = if right { write!(out, "{sep}{cell:>w$}") } else { write!(out, "{sep}{cell:<w$}") };
        }
        out.push('\n');
    }
}

/// A drone's state as the table, the live view and a script read it: "disabled" for a
/// drone the fleet file turns off (its mission never ran: not "refused: cancelled"),
/// "held" while the operator's hold keeps a flying drone where it is, else its phase.
pub fn state_words(phase: Phase, held: bool, enabled: bool) -> String {
    match (enabled, held) {
        (false, _) => "disabled".to_owned(),
        (true, true) => "held".to_owned(),
        (true, false) => phase.to_string(),
    }
}

/// A safety event as a log line, with drones by name (`names[i]` for drone `i`; an index
/// beyond them shows as `drone #i`).
pub fn describe_event(event: &SafetyEvent, names: &[&str]) -> String {
    let name = |i: usize| names.get(i).map_or_else(|| format!("drone #{i}"), |n| (*n).to_owned());
    match *event {
        SafetyEvent::BatteryLow { drone, volts } => format!("{} battery low: {volts:.2} V", name(drone)),
        SafetyEvent::Land { drone, reason } => format!("{} lands: {reason}", name(drone)),
        SafetyEvent::Hold { drone, reason } => format!("{} holds: {reason}", name(drone)),
        SafetyEvent::Separation { a, b, distance } => {
            format!("{} and {} are {distance:.2} m apart (below min_separation)", name(a), name(b))
        }
        SafetyEvent::Closing { a, b, distance, predicted } => format!(
            "{} and {} would close from {distance:.2} m to {predicted:.2} m (below min_separation + tracking_margin): both stop",
            name(a),
            name(b)
        ),
    }
}

/// Short lowercase words for the live status and the logs ("awaiting pose", "refused:
/// untracked").
impl fmt::Display for Phase {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Phase::Connecting => "connecting",
            Phase::Configuring => "configuring",
            Phase::AwaitingPose => "awaiting pose",
            Phase::Checking => "pre-flight checks",
            Phase::Arming => "arming",
            Phase::Ready => "ready",
            Phase::TakingOff => "taking off",
            Phase::Flying => "flying",
            Phase::Holding => "holding",
            Phase::Landing => "landing",
            Phase::Disarming => "disarming",
            Phase::Done => "done",
            Phase::Refused(r) => return write!(f, "refused: {r}"),
            Phase::LinkLost => "link lost",
            Phase::LandTimeout => "land timeout",
            Phase::Stopped => "emergency stopped",
        })
    }
}

/// Why a drone stayed on the ground, in a few words ("not at its start (0.32 m)").
impl fmt::Display for Refusal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Refusal::LinkLost => f.write_str("link lost"),
            Refusal::Timeout => f.write_str("timed out"),
            Refusal::Untracked => f.write_str("untracked"),
            Refusal::NotAtStart(d) => write!(f, "not at its start ({d:.2} m)"),
            Refusal::Cancelled => f.write_str("cancelled"),
            Refusal::NoTelemetry => f.write_str("telemetry did not start"),
            Refusal::Supervisor(why) => write!(f, "supervisor: {why}"),
            Refusal::BatteryLow(v) => write!(f, "battery {v:.2} V, below battery_takeoff_v"),
            Refusal::EstimatorUnsettled(v) => {
                write!(
                    f,
                    "estimator did not converge (position variance {v:.1e} m², above kalman_variance_m2)"
                )
            }
            Refusal::EstimateOff(d) => {
                write!(f, "its estimate is {d:.2} m from Motive's pose (above estimate_tolerance)")
            }
        }
    }
}

/// What the supervisor said, in a few words.
impl fmt::Display for SupervisorRefusal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            SupervisorRefusal::Locked => "locked (supervisor.info 0x0040; reboot it)",
            SupervisorRefusal::Crashed => "crashed (supervisor.info 0x0080; it needs a crash recovery)",
            SupervisorRefusal::Tumbled => "tumbled (supervisor.info 0x0020; put it upright)",
            SupervisorRefusal::CannotFly => {
                "cannot fly (supervisor.info shows neither armed with can-fly, 0x0002|0x0008, \
                 nor can-be-armed, 0x0001: on its charger, or its pre-flight checks not passed)"
            }
            SupervisorRefusal::NotArmed => {
                "not armed (supervisor.info 0x0002 still clear after the arming request)"
            }
        })
    }
}

/// Short lowercase words for the live status and the logs.
impl fmt::Display for LandReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            LandReason::PoseLost => "pose lost",
            LandReason::BatteryCritical => "battery critical",
            LandReason::Geofence => "geofence",
            LandReason::Down => "on the floor",
            LandReason::NoProgress => "no progress toward its goal for stall_after_s",
        })
    }
}

/// Short lowercase words for the live status and the logs.
impl fmt::Display for HoldReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            HoldReason::PoseStale => "pose stale",
            HoldReason::NonFinite => "non-finite setpoint",
            HoldReason::Separation => "separation",
            HoldReason::Closing => "closing on another drone",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn full(name: &str) -> StatusRow<'_> {
        StatusRow {
            position: Some(Vec3::new(-1.234, 0.5, 1.0)),
            goal_distance: Some(2.345),
            battery_v: Some(3.9512),
            link_quality: Some(0.987),
            pose_age_s: Some(0.0084),
            gains: Some((0.05, 2.0)),
            ..StatusRow::new(name, Phase::Flying)
        }
    }

    #[test]
    fn the_table_aligns_its_columns_and_dashes_what_is_missing() {
        let rows = [
            full("cf1"),
            StatusRow::new("long-name-7", Phase::Refused(Refusal::NotAtStart(0.321))),
            StatusRow { battery_v: Some(4.2), ..StatusRow::new("cf3", Phase::Connecting) },
        ];
        let mut out = String::from("kept\n");
        render_table("t", &rows, &mut out);
        let lines: Vec<&str> = out.lines().collect();
        assert_eq!(lines[0], "kept", "appends");
        assert_eq!(lines.len(), 1 + 2 + rows.len());
        let width = lines[1].chars().count();
        assert!(lines[1..].iter().all(|l| l.chars().count() == width), "{out}");
        assert_eq!(
            lines[2].split_whitespace().collect::<Vec<_>>(),
            ["drone", "state", "x", "y", "z", "to", "goal", "battery", "link", "pose", "age", "η", "λ"]
        );
        let cf1: Vec<&str> = lines[3].split_whitespace().collect();
        assert_eq!(
            cf1,
            [
                "cf1", "flying", "-1.23", "0.50", "1.00", "2.35", "m", "3.95", "V", "99", "%", "8", "ms",
                "0.050", "2.000"
            ]
        );
        let refused: Vec<&str> = lines[4].split_whitespace().collect();
        assert_eq!(&refused[..6], ["long-name-7", "refused:", "not", "at", "its", "start"]);
        assert_eq!(&refused[6..8], ["(0.32", "m)"]);
        assert_eq!(&refused[8..], ["-"; 9], "{}", lines[4]);
        // Columns line up: every value ends where its header does (right-aligned numbers).
        let header = lines[2];
        let row: Vec<char> = lines[5].chars().collect();
        for (col, value) in [("battery", "4.20 V"), ("λ", "-")] {
            let end = header[..header.find(col).unwrap()].chars().count() + col.chars().count();
            let cell: String = row[end - value.chars().count()..end].iter().collect();
            assert_eq!(cell, value, "{}", lines[5]);
        }
        assert!(!out.contains('\x1b'), "no terminal control codes");
    }

    #[test]
    fn phases_and_reasons_read_as_short_words() {
        assert_eq!(Phase::AwaitingPose.to_string(), "awaiting pose");
        assert_eq!(Phase::TakingOff.to_string(), "taking off");
        assert_eq!(Phase::Refused(Refusal::Untracked).to_string(), "refused: untracked");
        assert_eq!(
            Phase::Refused(Refusal::NotAtStart(0.3211)).to_string(),
            "refused: not at its start (0.32 m)"
        );
        assert_eq!(Phase::LinkLost.to_string(), "link lost");
        assert_eq!(Phase::LandTimeout.to_string(), "land timeout");
        assert_eq!(LandReason::BatteryCritical.to_string(), "battery critical");
        assert_eq!(HoldReason::NonFinite.to_string(), "non-finite setpoint");
        assert_eq!(
            Phase::Refused(Refusal::Supervisor(SupervisorRefusal::Tumbled)).to_string(),
            "refused: supervisor: tumbled (supervisor.info 0x0020; put it upright)"
        );
        assert_eq!(Phase::Checking.to_string(), "pre-flight checks");
        // A drone of several legs says which it is on; one of a single leg does not.
        let leg = |leg| cells(&StatusRow { leg, ..StatusRow::new("cf1", Phase::Flying) })[1].clone();
        assert_eq!(leg(Some((1, 3))), "flying 2/3");
        assert_eq!(leg(Some((0, 1))), "flying");
        // The operator's hold and a disabled drone read as such, not as their phase.
        let held = StatusRow { held: true, leg: Some((1, 3)), ..StatusRow::new("cf1", Phase::Flying) };
        assert_eq!(cells(&held)[1], "held 2/3");
        let off = StatusRow { enabled: false, ..StatusRow::new("cf7", Phase::Refused(Refusal::Cancelled)) };
        assert_eq!(cells(&off)[1], "disabled");
    }

    #[test]
    fn events_read_as_sentences_with_names() {
        let names = ["cf1", "cf2", "cf3", "cf4", "cf5"];
        let cases = [
            (
                SafetyEvent::Separation { a: 1, b: 4, distance: 0.1789 },
                "cf2 and cf5 are 0.18 m apart (below min_separation)",
            ),
            (SafetyEvent::Hold { drone: 2, reason: HoldReason::PoseStale }, "cf3 holds: pose stale"),
            (
                SafetyEvent::Land { drone: 0, reason: LandReason::BatteryCritical },
                "cf1 lands: battery critical",
            ),
            (SafetyEvent::BatteryLow { drone: 3, volts: 3.78 }, "cf4 battery low: 3.78 V"),
            (SafetyEvent::Land { drone: 9, reason: LandReason::Geofence }, "drone #9 lands: geofence"),
        ];
        for (event, text) in cases {
            assert_eq!(describe_event(&event, &names), text);
        }
    }
}
