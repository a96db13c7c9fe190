//! `[safety]`: the failsafe thresholds, each bounded by what the drone or the lab allows.

use std::ops::Range;

use rpf_planner::Params;
use toml::Spanned;

use super::{Max, Spans, checked, num, positive, within};
use crate::diagnostic::Diagnostic;
use crate::fleet::{Arena, Safety, defaults as d};
use crate::schema::{RawFleet, SafetySpec};

/// The longest `pose_lost_s`, s: without Motive for longer, a drone flying on its own
/// estimate has drifted too far to land where it is.
const POSE_LOST_MAX_S: f64 = 5.0;
/// The largest `min_separation`, m.
const MIN_SEPARATION_MAX_M: f64 = 10.0;
/// The longest `link_lost_s`: by 2 s without setpoints the firmware has cut the motors.
const LINK_LOST_MAX: Max = Max(2.0, "the firmware cuts the motors after 2 s without setpoints");
/// The longest `connect_timeout_s`.
const CONNECT_MAX: Max = Max(300.0, "reading a fresh parameter table takes seconds, not minutes");
/// The longest `takeoff_timeout_s`.
const TAKEOFF_MAX: Max = Max(60.0, "a climb to the highest ceiling takes under a minute");
/// The range of `land_timeout_s`, s.
const LAND_TIMEOUT_S: (f64, f64) = (2.0, 120.0);
/// The range of `stall_after_s`, s: longer than a separation hold lasts before it lands
/// (2 s) and a detour around an obstacle takes; shorter than a battery lasts.
const STALL_AFTER_S: (f64, f64) = (5.0, 600.0);

pub(super) fn safety(
    raw: &RawFleet,
    params: &Params,
    arena: &Arena,
    spans: &mut Spans,
    out: &mut Vec<Diagnostic>,
) -> Safety {
    let empty = SafetySpec::default();
    let (s, table) = raw.safety.as_ref().map_or((&empty, raw.end..raw.end), |s| (s.get_ref(), s.span()));
    spans.takeoff_timeout = s.takeoff_timeout_s.as_ref().map(Spanned::span);
    spans.land_timeout = s.land_timeout_s.as_ref().map(Spanned::span);
    let (pose_stale_s, pose_lost_s) = pose_timeouts(s, &table, out);
    let (battery_warn_v, battery_critical_v, battery_takeoff_v) = batteries(s, &table, out);
    // Two gate thresholds in (0, 1] of their unit.
    let estimate_tolerance =
        up_to_one(out, &table, "estimate_tolerance", &s.estimate_tolerance, d::ESTIMATE_TOLERANCE, "m");
    let kalman_variance_m2 =
        up_to_one(out, &table, "kalman_variance_m2", &s.kalman_variance_m2, d::KALMAN_VARIANCE_M2, "m²");
    let geofence_margin = geofence_margin(s, &table, arena, spans.arena_ok, out);
    let min_separation = min_separation(s, &table, params, out);
    let tracking_margin = tracking_margin(s, &table, out);
    Safety {
        pose_stale_s,
        pose_lost_s,
        link_lost_s: secs(out, &table, "link_lost_s", &s.link_lost_s, d::LINK_LOST_S, LINK_LOST_MAX),
        battery_warn_v,
        battery_critical_v,
        geofence_margin,
        min_separation,
        tracking_margin,
        battery_takeoff_v,
        estimate_tolerance,
        kalman_variance_m2,
        connect_timeout_s: secs(
            out,
            &table,
            "connect_timeout_s",
            &s.connect_timeout_s,
            d::CONNECT_TIMEOUT_S,
            CONNECT_MAX,
        ),
        takeoff_timeout_s: secs(
            out,
            &table,
            "takeoff_timeout_s",
            &s.takeoff_timeout_s,
            d::TAKEOFF_TIMEOUT_S,
            TAKEOFF_MAX,
        ),
        land_timeout_s: within(
            out,
            "land_timeout_s",
            num(&s.land_timeout_s, d::LAND_TIMEOUT_S, &table),
            d::LAND_TIMEOUT_S,
            LAND_TIMEOUT_S,
            "seconds",
            "the shortest landing, 1 s, and its second of grace; longer than a descent from the highest ceiling",
        ),
        stall_after_s: within(
            out,
            "stall_after_s",
            num(&s.stall_after_s, d::STALL_AFTER_S, &table),
            d::STALL_AFTER_S,
            STALL_AFTER_S,
            "seconds",
            "longer than a separation hold or a detour, shorter than a battery lasts",
        ),
    }
}

/// A positive duration in seconds up to `max`; an absent key points at the `[safety]` table.
fn secs(
    out: &mut Vec<Diagnostic>,
    table: &Range<usize>,
    key: &str,
    v: &Option<Spanned<f64>>,
    def: f64,
    max: Max,
) -> f64 {
    positive(out, key, num(v, def, table), def, "seconds", max)
}

/// `pose_stale_s` and `pose_lost_s`: checked together because a pose must go stale (hold)
/// before it is lost (land), so the second bound depends on the first.
fn pose_timeouts(s: &SafetySpec, table: &Range<usize>, out: &mut Vec<Diagnostic>) -> (f64, f64) {
    let stale_max = Max(1.0, "a pose a second old is no position to fly on");
    let pose_stale_s = secs(out, table, "pose_stale_s", &s.pose_stale_s, d::POSE_STALE_S, stale_max);
    let lost = num(&s.pose_lost_s, d::POSE_LOST_S.max(pose_stale_s), table);
    let pose_lost_s = checked(
        out,
        lost,
        d::POSE_LOST_S.max(pose_stale_s),
        |v| v > pose_stale_s && v <= POSE_LOST_MAX_S,
        |v| {
            (
                format!(
                    "`pose_lost_s` ({v} s) must be longer than `pose_stale_s` ({pose_stale_s} s) and at most {POSE_LOST_MAX_S} s"
                ),
                "a drone first holds on a stale pose, then lands when it is lost, before it drifts far; set pose_lost_s = 1.0"
                    .into(),
            )
        },
    );
    (pose_stale_s, pose_lost_s)
}

/// A one-cell LiPo voltage; the help names volts because millivolts are the usual slip.
fn volts(
    out: &mut Vec<Diagnostic>,
    table: &Range<usize>,
    key: &str,
    v: &Option<Spanned<f64>>,
    def: f64,
) -> f64 {
    checked(
        out,
        num(v, def, table),
        def,
        |v| (3.0..=4.3).contains(&v),
        |v| {
            (
                format!("`{key}` must be a one-cell LiPo voltage from 3.0 to 4.3 V, is {v}"),
                format!("set {key} = {def} (volts, not millivolts)"),
            )
        },
    )
}

/// `battery_warn_v`, `battery_critical_v` and `battery_takeoff_v`, as (warn, critical,
/// takeoff): each is checked on its own, then against its neighbour, so that the warning
/// comes before the landing and no drone takes off on a battery that already lands it.
fn batteries(s: &SafetySpec, table: &Range<usize>, out: &mut Vec<Diagnostic>) -> (f64, f64, f64) {
    let battery_warn_v = volts(out, table, "battery_warn_v", &s.battery_warn_v, d::BATTERY_WARN_V);
    let crit = num(&s.battery_critical_v, d::BATTERY_CRITICAL_V, table);
    let crit_span = crit.span.clone();
    let battery_critical_v =
        volts(out, table, "battery_critical_v", &s.battery_critical_v, d::BATTERY_CRITICAL_V);
    if battery_critical_v >= battery_warn_v {
        out.push(
            Diagnostic::error(crit_span, format!("`battery_critical_v` ({battery_critical_v} V) must be below `battery_warn_v` ({battery_warn_v} V)"))
                .help("the warning comes first, then the landing; e.g. battery_warn_v = 3.8 and battery_critical_v = 3.7"),
        );
    }
    let takeoff = num(&s.battery_takeoff_v, d::BATTERY_TAKEOFF_V, table);
    let takeoff_span = takeoff.span.clone();
    let battery_takeoff_v =
        volts(out, table, "battery_takeoff_v", &s.battery_takeoff_v, d::BATTERY_TAKEOFF_V);
    if battery_takeoff_v <= battery_critical_v {
        out.push(
            Diagnostic::error(takeoff_span, format!("`battery_takeoff_v` ({battery_takeoff_v} V) must be above `battery_critical_v` ({battery_critical_v} V)"))
                .help("a drone must not take off with a battery that already lands it; a cell at rest reads about 0.25 V above its voltage in hover, e.g. battery_takeoff_v = 3.95"),
        );
    }
    (battery_warn_v, battery_critical_v, battery_takeoff_v)
}

/// A gate threshold in (0, 1] of its unit.
fn up_to_one(
    out: &mut Vec<Diagnostic>,
    table: &Range<usize>,
    key: &str,
    v: &Option<Spanned<f64>>,
    def: f64,
    unit: &str,
) -> f64 {
    checked(
        out,
        num(v, def, table),
        def,
        |v| v > 0.0 && v <= 1.0,
        |v| {
            (
                format!("`{key}` must be above 0 and at most 1 {unit}, is {v}"),
                format!("leave it out (it defaults to {def} {unit})"),
            )
        },
    )
}

/// `geofence_margin`: a margin of half the narrower side or more leaves no room to fly. An
/// arena already reported as bad has no sides to measure, so only the sign is checked then.
fn geofence_margin(
    s: &SafetySpec,
    table: &Range<usize>,
    arena: &Arena,
    arena_ok: bool,
    out: &mut Vec<Diagnostic>,
) -> f64 {
    let half_side = ((arena.max - arena.min) / 2.0).min();
    let margin = num(&s.geofence_margin, d::GEOFENCE_MARGIN.min(half_side / 2.0).max(0.0), table);
    checked(
        out,
        margin,
        0.0,
        |v| v >= 0.0 && (!arena_ok || v < half_side),
        |v| {
            (
                format!(
                    "`geofence_margin` must be at least 0 and less than half the arena's narrower side ({half_side} m), is {v}"
                ),
                format!("set geofence_margin = {}", d::GEOFENCE_MARGIN),
            )
        },
    )
}

/// `min_separation`: below twice the planner's safety radius two drones already collide,
/// so the default and the lower bound both come from `[planner]`.
fn min_separation(s: &SafetySpec, table: &Range<usize>, params: &Params, out: &mut Vec<Diagnostic>) -> f64 {
    let two_r = 2.0 * params.safety_radius;
    checked(
        out,
        num(&s.min_separation, two_r, table),
        two_r,
        |v| v >= two_r - 1e-12 && v <= MIN_SEPARATION_MAX_M,
        |v| {
            (
                if v > MIN_SEPARATION_MAX_M {
                    format!(
                        "`min_separation` ({v} m) must be at most {MIN_SEPARATION_MAX_M} m: drones that far apart are not close"
                    )
                } else {
                    format!(
                        "`min_separation` ({v} m) is below 2r = {two_r} m, where two drones already collide"
                    )
                },
                format!("leave it out (it defaults to 2r) or set min_separation = {two_r} or more"),
            )
        },
    )
}

/// `tracking_margin`, in metres from 0 to 1.
fn tracking_margin(s: &SafetySpec, table: &Range<usize>, out: &mut Vec<Diagnostic>) -> f64 {
    checked(
        out,
        num(&s.tracking_margin, d::TRACKING_MARGIN, table),
        d::TRACKING_MARGIN,
        |v| (0.0..=1.0).contains(&v),
        |v| {
            (
                format!("`tracking_margin` must be between 0 and 1 m, is {v}"),
                format!("leave it out (it defaults to {} m) or set a few centimetres", d::TRACKING_MARGIN),
            )
        },
    )
}
