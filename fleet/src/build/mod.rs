//! From the file as written to a [`Fleet`]: defaults filled in, every value range-checked
//! where it stands. A bad value is reported and replaced by its default, so the cross checks
//! of [`crate::checks`] still run and the user sees every error at once; what could not be
//! built at all (a URI that does not parse) is marked so those checks skip it.

mod arena;
mod drone;
mod hardware;
mod legs;
mod live;
mod planner;
mod safety;

use std::ops::Range;

use toml::Spanned;

use crate::diagnostic::Diagnostic;
use crate::fleet::Fleet;
use crate::schema::RawFleet;

pub(crate) use hardware::MAX_BAND_CHANNEL;

/// The spans the cross checks point at, parallel to the fleet's lists.
#[derive(Debug, Default)]
pub(crate) struct Spans {
    pub radios: Vec<RadioSpans>,
    pub drones: Vec<DroneSpans>,
    /// Whether the arena's bounds are usable for geometry checks.
    pub arena_ok: bool,
    /// `[safety] takeoff_timeout_s`, where the file sets it.
    pub takeoff_timeout: Option<Range<usize>>,
    /// `[safety] land_timeout_s`, where the file sets it.
    pub land_timeout: Option<Range<usize>>,
}

#[derive(Debug, Default)]
pub(crate) struct RadioSpans {
    pub table: Range<usize>,
    pub dongle: Range<usize>,
    pub channel: Range<usize>,
}

#[derive(Debug, Default)]
pub(crate) struct DroneSpans {
    pub name: Range<usize>,
    pub uri: Range<usize>,
    pub rigid_body: Range<usize>,
    pub start: Range<usize>,
    /// The first leg's goal (`goal`, or the first of `goals`).
    pub goal: Range<usize>,
    /// Every leg's goal, in order (one for `goal`).
    pub legs: Vec<Range<usize>>,
    pub takeoff_height: Range<usize>,
    /// The URI parsed and, for a radio URI, names a `[[radio]]`: `Drone::uri` (and, for a
    /// radio URI, `Drone::radio`) are real.
    pub link_ok: bool,
}

/// Coordinates (arena corners, obstacle centres) lie within ±this, m: a motion-capture hall,
/// not a field.
pub(super) const MAX_COORDINATE_M: f64 = 100.0;
/// Lengths and ranges are at most this, m: farther than any two points of the largest arena.
pub(super) const MAX_DISTANCE_M: f64 = 300.0;
/// The highest ceiling and takeoff height, m.
pub(super) const MAX_HEIGHT_M: f64 = 20.0;
/// The lowest takeoff height, m: above the height at which a drone counts as landed, by the
/// takeoff's tolerance, so "at the takeoff height" and "on the floor" never overlap.
pub(super) const MIN_TAKEOFF_HEIGHT_M: f64 =
    crate::manoeuvre::LANDED_HEIGHT + crate::manoeuvre::TAKEOFF_TOLERANCE;
/// Log block rates, Hz: crazyflie-lib takes periods of 10 ms to 2.55 s; the station asks for
/// at most 2.5 s.
pub(super) const LOG_RATE_HZ: (f64, f64) = (0.4, 100.0);

/// A number with where it came from.
#[derive(Clone, Debug)]
pub(super) struct Num {
    pub value: f64,
    pub span: Range<usize>,
}

pub(super) fn num(v: &Option<Spanned<f64>>, default: f64, fallback: &Range<usize>) -> Num {
    match v {
        Some(s) => Num { value: *s.get_ref(), span: s.span() },
        None => Num { value: default, span: fallback.clone() },
    }
}

/// Checks a number against `ok`; on failure reports `what` and returns `default`.
pub(super) fn checked(
    out: &mut Vec<Diagnostic>,
    n: Num,
    default: f64,
    ok: impl Fn(f64) -> bool,
    what: impl FnOnce(f64) -> (String, String),
) -> f64 {
    if n.value.is_finite() && ok(n.value) {
        n.value
    } else {
        let (message, help) = what(n.value);
        out.push(Diagnostic::error(n.span, message).help(help));
        default
    }
}

/// The largest value a key may take and why: every number in the file is bounded, so no
/// value that passes the check overflows a conversion at run time (docs/fleet.md lists each
/// range).
#[derive(Clone, Copy, Debug)]
pub(super) struct Max(pub f64, pub &'static str);

/// A number in (0, max]; on failure reports it and returns `default`.
pub(super) fn positive(
    out: &mut Vec<Diagnostic>,
    key: &str,
    n: Num,
    default: f64,
    unit: &str,
    max: Max,
) -> f64 {
    let v = n.value;
    if v.is_nan() || v <= 0.0 {
        return checked(
            out,
            n,
            default,
            |_| false,
            |v| {
                (
                    format!("`{key}` must be a positive number of {unit}, is {v}"),
                    format!("set {key} = {default}"),
                )
            },
        );
    }
    at_most(out, key, n, default, unit, max)
}

/// A number in [0, max]; on failure reports it and returns `default`.
pub(super) fn non_negative(
    out: &mut Vec<Diagnostic>,
    key: &str,
    n: Num,
    default: f64,
    unit: &str,
    max: Max,
) -> f64 {
    let v = n.value;
    if v.is_nan() || v < 0.0 {
        return checked(
            out,
            n,
            default,
            |_| false,
            |v| (format!("`{key}` must be zero or positive, is {v}"), format!("set {key} = {default}")),
        );
    }
    at_most(out, key, n, default, unit, max)
}

/// A number in [min, max]; on failure reports the range and returns `default`.
pub(super) fn within(
    out: &mut Vec<Diagnostic>,
    key: &str,
    n: Num,
    default: f64,
    (min, max): (f64, f64),
    unit: &str,
    why: &str,
) -> f64 {
    checked(
        out,
        n,
        default,
        |v| (min..=max).contains(&v),
        |v| {
            (
                format!("`{key}` must lie in [{min}, {max}] {unit} ({why}), is {v}"),
                format!("set {key} = {default}"),
            )
        },
    )
}

fn at_most(out: &mut Vec<Diagnostic>, key: &str, n: Num, default: f64, unit: &str, max: Max) -> f64 {
    let Max(max, why) = max;
    let unit = if unit.is_empty() { String::new() } else { format!(" {unit}") };
    checked(
        out,
        n,
        default,
        |v| v <= max,
        |v| {
            (format!("`{key}` must be at most {max}{unit} ({why}), is {v}"), format!("set {key} = {default}"))
        },
    )
}

pub(super) fn span_of<T>(v: &Option<Spanned<T>>, fallback: &Range<usize>) -> Range<usize> {
    v.as_ref().map_or(fallback.clone(), Spanned::span)
}

pub(super) fn missing(end: usize, section: &str, example: &str) -> Diagnostic {
    Diagnostic::error(end..end, format!("the fleet file has no {section}"))
        .help(format!("add it, e.g. {example} (docs/fleet.md)"))
}

/// Builds the fleet; `None` only if a required section is missing.
pub(crate) fn build(raw: &RawFleet, out: &mut Vec<Diagnostic>) -> Option<(Fleet, Spans)> {
    let end = raw.end;
    let mut absent = raw.failed("mocap") || raw.failed("arena");
    if raw.mocap.is_none() && !raw.failed("mocap") {
        out.push(missing(end, "[mocap] section", "[mocap] server = \"192.168.1.10\""));
        absent = true;
    }
    if raw.arena.is_none() && !raw.failed("arena") {
        out.push(missing(
            end,
            "[arena] section",
            "[arena] min = [-2.0, -2.0] max = [2.0, 2.0] ceiling = 2.0",
        ));
        absent = true;
    }
    // A fleet all over UDP (simulated drones) needs no Crazyradio.
    if raw.radios.is_empty() && !raw.failed("radio") {
        // Point at the drone that needs a radio, when one does.
        match raw.drones.iter().find(|d| d.get_ref().uri.get_ref().starts_with("radio://")) {
            Some(d) => {
                out.push(
                    Diagnostic::error(
                        d.get_ref().uri.span(),
                        format!("drone \"{}\" flies through a Crazyradio, and the fleet file has no [[radio]]", d.get_ref().name.get_ref()),
                    )
                    .help("add its [[radio]] (e.g. [[radio]] dongle = 0 channel = 80), or give it a udp:// URI (docs/fleet.md)"),
                );
                absent = true;
            }
            None if raw.drones.is_empty() => {
                out.push(missing(end, "[[radio]]", "[[radio]] dongle = 0 channel = 80"));
                absent = true;
            }
            None => {}
        }
    }
    if raw.drones.is_empty() && !raw.failed("drone") {
        out.push(missing(
            end,
            "[[drone]]",
            "[[drone]] name = \"cf1\" uri = \"radio://0/80/2M/E7E7E7E701\" start = [0.0, 0.0] goal = [1.0, 0.0]",
        ));
        absent = true;
    }
    let (Some(mocap), Some(arena)) = (&raw.mocap, &raw.arena) else { return None };
    if absent {
        return None;
    }
    let mut spans = Spans::default();
    let mocap = hardware::mocap(mocap, out);
    let arena = arena::arena(arena, &mut spans, out);
    let planner = planner::planner(raw, out);
    let safety = safety::safety(raw, &planner.params, &arena, &mut spans, out);
    hardware::onboard_staleness(raw, &mocap, safety.pose_stale_s, out);
    let radios = raw.radios.iter().map(|r| hardware::radio(r, &mocap, &mut spans, out)).collect::<Vec<_>>();
    let drones =
        raw.drones.iter().map(|dr| drone::drone(raw, dr, &arena, &radios, &mut spans, out)).collect();
    let live = live::access(raw, out);
    Some((Fleet { mocap, radios, arena, planner, safety, live, drones }, spans))
}

#[cfg(test)]
mod tests;
