//! `[arena]`: the flight volume (its corners, ceiling and flight altitude) and its
//! obstacles in the planner's shapes.

use rpf_planner::{Obstacle, Vec2};
use toml::Spanned;

use super::{
    MAX_COORDINATE_M, MAX_DISTANCE_M, MAX_HEIGHT_M, MIN_TAKEOFF_HEIGHT_M, Max, Spans, num, positive, within,
};
use crate::diagnostic::Diagnostic;
use crate::fleet::{Arena, defaults as d};
use crate::schema::ObstacleSpec;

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
