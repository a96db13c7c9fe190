//! A drone's legs: one `goal`, or a list of `goals`, with `hold_s` at each and `repeat` of the
//! list (each key per drone or in `[defaults]`).

use std::ops::Range;

use rpf_planner::Vec2;

use super::arena::v2;
use super::{num, within};
use crate::diagnostic::Diagnostic;
use crate::schema::{DefaultsSpec, DroneSpec};

/// Most goals in one drone's `goals`: a tour of a thousand waypoints is a lot of laps.
pub(super) const MAX_GOALS: usize = 1000;
/// Most times a drone flies its list (`repeat`).
pub(super) const MAX_REPEAT: i64 = 1000;
/// Longest hold at a leg's goal, s: an hour of hovering is longer than any battery.
pub(super) const MAX_HOLD_S: f64 = 3600.0;

/// What [`legs`] read.
pub(super) struct Legs {
    /// The goals, in order; never empty (the start stands in after an error).
    pub goals: Vec<Vec2>,
    /// Where each goal was written.
    pub spans: Vec<Range<usize>>,
    /// Hold at each goal, s.
    pub hold_s: f64,
    /// Flights of the list.
    pub repeat: u32,
}

/// Reads `goal` / `goals`, `hold_s` and `repeat`, reporting every mistake.
pub(super) fn legs(
    dr: &DroneSpec,
    df: (&DefaultsSpec, &Range<usize>),
    table: &Range<usize>,
    out: &mut Vec<Diagnostic>,
) -> Legs {
    let (df, df_table) = df;
    let mut goals: Vec<(Vec2, Range<usize>)> = match (&dr.goal, &dr.goals) {
        (Some(g), None) => vec![(v2(*g.get_ref()), g.span())],
        (None, Some(list)) if list.get_ref().is_empty() => {
            out.push(Diagnostic::error(list.span(), "`goals` is empty").help(
                "list the legs' goals, e.g. goals = [[1.0, 0.0], [-1.0, 0.0]], or give one goal = [x, y]",
            ));
            Vec::new()
        }
        (None, Some(list)) if list.get_ref().len() > MAX_GOALS => {
            out.push(
                Diagnostic::error(
                    list.span(),
                    format!("`goals` lists {} goals, more than {MAX_GOALS}", list.get_ref().len()),
                )
                .help("fly a shorter list several times with `repeat`"),
            );
            Vec::new()
        }
        (None, Some(list)) => list.get_ref().iter().map(|g| (v2(*g.get_ref()), g.span())).collect(),
        (Some(g), Some(_)) => {
            out.push(
                Diagnostic::error(g.span(), "a drone has either `goal` or `goals`, not both")
                    .help("keep goal = [x, y] for one leg, or goals = [[x, y], …] for several"),
            );
            vec![(v2(*g.get_ref()), g.span())]
        }
        (None, None) => {
            out.push(
                Diagnostic::error(table.clone(), "a [[drone]] needs a `goal` (or a list of `goals`)")
                    .help("e.g. goal = [1.0, 0.0] in metres, or goals = [[1.0, 0.0], [-1.0, 0.0]] for legs"),
            );
            Vec::new()
        }
    };
    for (g, span) in &goals {
        if !(g.x.is_finite() && g.y.is_finite()) {
            out.push(
                Diagnostic::error(span.clone(), format!("a goal must be finite, is [{}, {}]", g.x, g.y))
                    .help("give [x, y] in metres"),
            );
        }
    }
    if goals.is_empty() {
        // After the error above, the start stands in for the goal: one mistake, one error.
        goals.push((v2(*dr.start.get_ref()), table.clone()));
    }
    let hold = match (&dr.hold_s, &df.hold_s) {
        (Some(_), _) | (None, None) => num(&dr.hold_s, 0.0, table),
        (None, shared) => num(shared, 0.0, df_table),
    };
    let hold_s =
        within(out, "hold_s", hold, 0.0, (0.0, MAX_HOLD_S), "s", "an hour of hovering outlasts any battery");
    let repeat = dr.repeat.as_ref().or(df.repeat.as_ref());
    let repeat = match repeat {
        None => 1,
        Some(r) => match u32::try_from(*r.get_ref()) {
            Ok(n) if (1..=MAX_REPEAT).contains(&i64::from(n)) => n,
            _ => {
                out.push(
                    Diagnostic::error(
                        r.span(),
                        format!("`repeat` must be a whole number from 1 to {MAX_REPEAT}, is {}", r.get_ref()),
                    )
                    .help("the number of times the drone flies its list of goals; 1 flies it once"),
                );
                1
            }
        },
    };
    let spans = goals.iter().map(|(_, s)| s.clone()).collect();
    Legs { goals: goals.into_iter().map(|(g, _)| g).collect(), spans, hold_s, repeat }
}

/// The span of the first goal, for the diagnostics about "the goal".
pub(super) fn first_span(legs: &Legs) -> Range<usize> {
    legs.spans.first().cloned().unwrap_or_default()
}
