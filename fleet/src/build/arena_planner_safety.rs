//! `[arena]`, `[planner]` and `[safety]`: the flight volume, the planner's constants and the
//! failsafe thresholds.

use std::ops::Range;
use std::path::PathBuf;
use std::str::FromStr;

use rpf_planner::{MethodName, Obstacle, Params, PolicySource, Vec2};

use toml::Spanned;

use super::{
    MAX_COORDINATE_M, MAX_DISTANCE_M, MAX_HEIGHT_M, MIN_TAKEOFF_HEIGHT_M, Max, Spans, checked, non_negative,
    num, positive, within,
};
use crate::diagnostic::Diagnostic;
use crate::fleet::{Arena, Gains, LegMode, Planner, Safety, defaults as d};
use crate::schema::{ObstacleSpec, RawFleet, SafetySpec};

pub(super) fn arena(
    a: &Spanned<crate::schema::ArenaSpec>,
    spans: &mut Spans,
    out: &mut Vec<Diagnostic>,
) -> Arena {
    let table = a.span();
    let a = a.get_ref();
    let (min, max) = (*a.min.get_ref(), *a.max.get_ref());
    spans.arena_ok = min.iter().chain(&max).all(|v| v.is_finite()) && min[0] < max[0] && min[1] < max[1];
    if !spans.arena_ok {
        out.push(
            Diagnostic::error(
                a.max.span(),
                format!("arena `max` {max:?} must lie above and right of `min` {min:?}"),
            )
            .help("give min = [x, y] the lower-left corner and max = [x, y] the upper-right one, in metres"),
        );
    }
    for (key, corner) in [("min", &a.min), ("max", &a.max)] {
        let c = corner.get_ref();
        if spans.arena_ok && !c.iter().all(|v| v.abs() <= MAX_COORDINATE_M) {
            spans.arena_ok = false;
            out.push(
                Diagnostic::error(
                    corner.span(),
                    format!("arena `{key}` {c:?} must lie within ±{MAX_COORDINATE_M} m of Motive's origin"),
                )
                .help("give the corners in metres, in Motive's frame (millimetres are 1000 times too large)"),
            );
        }
    }
    let ceiling_max = Max(MAX_HEIGHT_M, "higher than any motion-capture hall");
    let ceiling =
        positive(out, "ceiling", num(&Some(a.ceiling.clone()), 2.0, &table), 2.0, "metres", ceiling_max);
    let flight_altitude = within(
        out,
        "flight_altitude",
        num(&a.flight_altitude, d::FLIGHT_ALTITUDE, &table),
        d::FLIGHT_ALTITUDE,
        (MIN_TAKEOFF_HEIGHT_M, MAX_HEIGHT_M),
        "metres",
        "clear of the floor, below the highest ceiling",
    );
    let obstacles = a.obstacles.iter().filter_map(|o| obstacle(o, out)).collect();
    Arena {
        min: v2(min),
        max: v2(max),
        ceiling,
        flight_altitude,
        border_is_obstacle: a.border_is_obstacle.as_ref().is_some_and(|b| *b.get_ref()),
        obstacles,
    }
}

/// One obstacle in the planner's shape, or `None` (reported) when its keys do not make one.
fn obstacle(o: &Spanned<ObstacleSpec>, out: &mut Vec<Diagnostic>) -> Option<Obstacle> {
    let o = o.get_ref();
    let center = *o.center.get_ref();
    if !center.iter().all(|v| v.is_finite() && v.abs() <= MAX_COORDINATE_M) {
        out.push(
            Diagnostic::error(
                o.center.span(),
                format!("obstacle `center` must be finite and within ±{MAX_COORDINATE_M} m, is {center:?}"),
            )
            .help("give [x, y] in metres"),
        );
        return None;
    }
    let positive = |v: &Spanned<f64>, key: &str, out: &mut Vec<Diagnostic>| {
        let ok = v.get_ref().is_finite() && *v.get_ref() > 0.0 && *v.get_ref() <= MAX_DISTANCE_M;
        if !ok {
            out.push(
                Diagnostic::error(
                    v.span(),
                    format!(
                        "obstacle `{key}` must be a positive number of metres up to {MAX_DISTANCE_M}, is {}",
                        v.get_ref()
                    ),
                )
                .help("sizes are in metres"),
            );
        }
        ok
    };
    let stray = |key: &str, span: Option<std::ops::Range<usize>>, shape: &str, out: &mut Vec<Diagnostic>| {
        if let Some(span) = span {
            out.push(Diagnostic::error(span, format!("a {shape} has no `{key}`")).help(match shape {
                "circle" => "a circle takes center and radius; for a box write shape = \"rect\" with size",
                _ => "a rect takes center, size and yaw_deg; for a cylinder write shape = \"circle\" with radius",
            }));
        }
    };
    match o.shape.get_ref().as_str() {
        "circle" => {
            stray("size", o.size.as_ref().map(Spanned::span), "circle", out);
            stray("yaw_deg", o.yaw_deg.as_ref().map(Spanned::span), "circle", out);
            let Some(radius) = &o.radius else {
                out.push(
                    Diagnostic::error(o.shape.span(), "a circle needs a `radius`")
                        .help("add radius = <metres>"),
                );
                return None;
            };
            positive(radius, "radius", out)
                .then(|| Obstacle::Circle { center: v2(center), radius: *radius.get_ref() })
        }
        "rect" => {
            stray("radius", o.radius.as_ref().map(Spanned::span), "rect", out);
            let Some(size) = &o.size else {
                out.push(
                    Diagnostic::error(o.shape.span(), "a rect needs a `size`")
                        .help("add size = [width, depth] in metres"),
                );
                return None;
            };
            let s = *size.get_ref();
            if !s.iter().all(|v| v.is_finite() && *v > 0.0 && *v <= MAX_DISTANCE_M) {
                out.push(
                    Diagnostic::error(
                        size.span(),
                        format!(
                            "obstacle `size` must be two positive lengths up to {MAX_DISTANCE_M} m, is {s:?}"
                        ),
                    )
                    .help("give [width, depth] in metres"),
                );
                return None;
            }
            let yaw_deg = o.yaw_deg.as_ref().map_or(0.0, |y| *y.get_ref());
            if !(-360.0..=360.0).contains(&yaw_deg) {
                out.push(
                    Diagnostic::error(
                        o.yaw_deg.as_ref().map_or(o.shape.span(), Spanned::span),
                        format!("obstacle `yaw_deg` must lie in [-360, 360] degrees, is {yaw_deg}"),
                    )
                    .help("give the rotation in degrees, counter-clockwise"),
                );
                return None;
            }
            Some(Obstacle::Rect { center: v2(center), half_extents: v2(s) / 2.0, yaw: yaw_deg.to_radians() })
        }
        other => {
            out.push(
                Diagnostic::error(o.shape.span(), format!("unknown obstacle shape `{other}`")).help(
                    "use shape = \"circle\" (center, radius) or shape = \"rect\" (center, size, yaw_deg)",
                ),
            );
            None
        }
    }
}

pub(super) fn v2(a: [f64; 2]) -> Vec2 {
    Vec2::new(a[0], a[1])
}

pub(super) fn planner(raw: &RawFleet, out: &mut Vec<Diagnostic>) -> Planner {
    let empty = crate::schema::PlannerSpec::default();
    let (p, table) = raw.planner.as_ref().map_or((&empty, raw.end..raw.end), |p| (p.get_ref(), p.span()));
    let method = match &p.method {
        None => MethodName::Rpf,
        Some(m) => MethodName::from_str(m.get_ref()).unwrap_or_else(|e| {
            out.push(
                Diagnostic::error(m.span(), e)
                    .help("set method = \"rpf\" (or \"apf\" to fly without a policy)"),
            );
            MethodName::Rpf
        }),
    };
    let dp = Params::default();
    let pos = |out: &mut Vec<Diagnostic>, key: &str, v: &Option<Spanned<f64>>, def: f64, unit: &str, max| {
        positive(out, key, num(v, def, &table), def, unit, max)
    };
    let rate = num(&p.rate_hz, d::PLANNER_RATE_HZ, &table);
    let rate_hz = within(
        out,
        "rate_hz",
        rate,
        d::PLANNER_RATE_HZ,
        (4.0, 100.0),
        "Hz",
        "at least two setpoints per 0.5 s of the firmware's setpoint watchdog",
    );
    let far = Max(MAX_DISTANCE_M, "farther than any two points of the largest arena");
    let gain = Max(1000.0, "far beyond the paper's constants");
    let params = Params {
        speed: pos(out, "speed", &p.speed, dp.speed, "m/s", Max(1.0, "the firmware's xyVelMax")),
        safety_radius: pos(
            out,
            "safety_radius",
            &p.safety_radius,
            dp.safety_radius,
            "metres",
            Max(2.0, "a Crazyflie is 0.1 m across"),
        ),
        detection_range: pos(out, "detection_range", &p.detection_range, dp.detection_range, "metres", far),
        influence_range: pos(out, "influence_range", &p.influence_range, dp.influence_range, "metres", far),
        wall_threshold: non_negative(
            out,
            "wall_threshold",
            num(&p.wall_threshold, dp.wall_threshold, &table),
            dp.wall_threshold,
            "",
            gain,
        ),
        goal_range: pos(out, "goal_range", &p.goal_range, dp.goal_range, "metres", far),
    };
    let eta = non_negative(out, "eta", num(&p.eta, d::APF_GAINS.0, &table), d::APF_GAINS.0, "", gain);
    let lambda =
        non_negative(out, "lambda", num(&p.lambda, d::APF_GAINS.1, &table), d::APF_GAINS.1, "", gain);
    let policy = policy(p, method, out);
    let lookahead = num(&p.lookahead_s, d::LOOKAHEAD_S, &table);
    let lookahead_s =
        non_negative(out, "lookahead_s", lookahead, d::LOOKAHEAD_S, "s", Max(5.0, "seconds of travel ahead"));
    let gains = gains(p, &table, out);
    let legs = match p.legs.as_ref().map(|l| (l.get_ref().as_str(), l.span())) {
        None | Some(("together", _)) => LegMode::Together,
        Some(("independent", _)) => LegMode::Independent,
        Some((other, span)) => {
            out.push(
                Diagnostic::error(span, format!("`legs` must be \"together\" or \"independent\", is {other:?}"))
                    .help("\"together\": every drone waits at each leg until all have arrived; \"independent\": each goes on alone"),
            );
            LegMode::Together
        }
    };
    Planner { method, policy, rate_hz, lookahead_s, params, apf_gains: (eta, lambda), gains, legs }
}

/// `policy`: a file the user names, else the shipped policy of the method's kind. An empty
/// path is refused here rather than resolved to the fleet file's folder.
fn policy(p: &crate::schema::PlannerSpec, method: MethodName, out: &mut Vec<Diagnostic>) -> PolicySource {
    match &p.policy {
        None => PolicySource::Shipped(d::policy(method)),
        Some(s) if s.get_ref().trim().is_empty() => {
            out.push(Diagnostic::error(s.span(), "`policy` is empty").help(
                "name an ONNX file (relative to this file), or leave `policy` out to fly the shipped one",
            ));
            PolicySource::Shipped(d::policy(method))
        }
        Some(s) => PolicySource::File(PathBuf::from(s.get_ref())),
    }
}

/// `gains`, `correlation_s` and `seed`: the last two belong to sampled gains only.
fn gains(p: &crate::schema::PlannerSpec, table: &std::ops::Range<usize>, out: &mut Vec<Diagnostic>) -> Gains {
    let correlation = num(&p.correlation_s, d::CORRELATION_S, table);
    let correlation_s =
        positive(out, "correlation_s", correlation, d::CORRELATION_S, "seconds", Max(3600.0, "an hour"));
    let seed = p.seed.as_ref().map_or(0, |s| *s.get_ref());
    match p.gains.as_ref().map(|g| (g.get_ref().as_str(), g.span())) {
        None | Some(("sampled", _)) => Gains::Sampled { correlation_s, seed },
        Some(("mean", _)) => {
            let given = [
                ("correlation_s", p.correlation_s.as_ref().map(Spanned::span)),
                ("seed", p.seed.as_ref().map(Spanned::span)),
            ];
            for (key, span) in given {
                if let Some(span) = span {
                    out.push(
                        Diagnostic::warning(span, format!("`{key}` only matters with gains = \"sampled\""))
                            .help(format!("remove {key}, or set gains = \"sampled\"")),
                    );
                }
            }
            Gains::Mean
        }
        Some((other, span)) => {
            out.push(
                Diagnostic::error(span, format!("unknown `gains` = \"{other}\""))
                    .help("set gains = \"sampled\" (drawn from the policy, the default) or \"mean\""),
            );
            Gains::default()
        }
    }
}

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
