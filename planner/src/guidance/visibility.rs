//! What a robot can fly straight between: segments against the static obstacles grown by a
//! margin, and the corners of the grown obstacles, the nodes of the visibility graph.

use crate::geometry::{Obstacle, Obstacles, Vec2};

/// Sides of the polygon a cylinder's grown outline is circumscribed by.
pub(super) const CIRCLE_SIDES: usize = 8;

/// How much further out than the margin the graph's corners sit, m: the segment between
/// two neighbouring corners of one obstacle then clears it by more than the margin.
pub(super) const CORNER_SLACK_M: f64 = 0.02;

/// Distance from `p` to the segment `a`–`b`.
fn point_segment(p: &Vec2, a: &Vec2, b: &Vec2) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 { ((p - a).dot(&ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
    (a + ab * t - p).norm()
}

/// Whether the segment `a`–`b` meets the axis-aligned box `[-h, h]` (slab clipping).
fn segment_meets_box(a: &Vec2, b: &Vec2, h: &Vec2) -> bool {
    let d = b - a;
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for (p, dp, half) in [(a.x, d.x, h.x), (a.y, d.y, h.y)] {
        if dp.abs() < 1e-15 {
            if p.abs() > half {
                return false;
            }
            continue;
        }
        let (mut lo, mut hi) = ((-half - p) / dp, (half - p) / dp);
        if lo > hi {
            std::mem::swap(&mut lo, &mut hi);
        }
        t0 = t0.max(lo);
        t1 = t1.min(hi);
        if t0 > t1 {
            return false;
        }
    }
    true
}

/// The least distance between the segment `a`–`b` and the obstacle's solid part, m: 0 when
/// they meet. For the border (free inside), the least distance of either end from it,
/// negative outside: its free part is convex, so the segment lies as deep as its ends.
pub(super) fn segment_clearance(o: &Obstacle, a: &Vec2, b: &Vec2) -> f64 {
    match o {
        Obstacle::Circle { center, radius } => (point_segment(center, a, b) - radius).max(0.0),
        Obstacle::Rect { center, half_extents, yaw } => {
            let (sin, cos) = yaw.sin_cos();
            let local = |p: &Vec2| {
                let q = p - center;
                Vec2::new(cos * q.x + sin * q.y, -sin * q.x + cos * q.y)
            };
            let (la, lb) = (local(a), local(b));
            if segment_meets_box(&la, &lb, half_extents) {
                return 0.0;
            }
            // Apart, the nearest points of a segment and a convex polygon include an end of
            // the segment or a corner of the polygon.
            let h = half_extents;
            let ends = o.surface(a).distance.min(o.surface(b).distance);
            [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                .iter()
                .map(|(sx, sy)| point_segment(&Vec2::new(sx * h.x, sy * h.y), &la, &lb))
                .fold(ends, f64::min)
        }
        Obstacle::Border { .. } => o.surface(a).distance.min(o.surface(b).distance),
    }
}

/// Whether the segment `a`–`b` clears every obstacle by at least `margin_m`.
pub(super) fn clear(obstacles: &Obstacles, a: &Vec2, b: &Vec2, margin_m: f64) -> bool {
    obstacles.items().iter().all(|o| {
        // A cheap bound first: a segment far from an obstacle's bounding circle clears it.
        let far = match o {
            Obstacle::Circle { center, radius } => Some(point_segment(center, a, b) - radius),
            Obstacle::Rect { center, half_extents, .. } => {
                Some(point_segment(center, a, b) - half_extents.norm())
            }
            Obstacle::Border { .. } => None,
        };
        if far.is_some_and(|f| f >= margin_m) {
            return true;
        }
        segment_clearance(o, a, b) >= margin_m
    })
}

/// The least signed distance of `p` from any surface, m (infinite with no obstacles).
pub(super) fn clearance(obstacles: &Obstacles, p: &Vec2) -> f64 {
    obstacles.nearest(p).map_or(f64::INFINITY, |s| s.distance)
}

/// Calls `f` with every corner of every obstacle grown by `margin_m` (plus
/// [`CORNER_SLACK_M`]): a box's four corners pushed out diagonally, a cylinder's
/// circumscribed octagon. The border has none: its free part is convex.
pub(super) fn corners(obstacles: &Obstacles, margin_m: f64, mut f: impl FnMut(Vec2)) {
    let out = margin_m + CORNER_SLACK_M;
    for o in obstacles.items() {
        match o {
            Obstacle::Circle { center, radius } => {
                let step = std::f64::consts::TAU / CIRCLE_SIDES as f64;
                let r = (radius + out) / (step / 2.0).cos();
                for k in 0..CIRCLE_SIDES {
                    let (sin, cos) = (step * k as f64).sin_cos();
                    f(center + Vec2::new(cos, sin) * r);
                }
            }
            Obstacle::Rect { center, half_extents, yaw } => {
                let (sin, cos) = yaw.sin_cos();
                for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                    let l = Vec2::new(sx * (half_extents.x + out), sy * (half_extents.y + out));
                    f(center + Vec2::new(cos * l.x - sin * l.y, sin * l.x + cos * l.y));
                }
            }
            Obstacle::Border { .. } => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_are_measured_against_boxes_circles_and_the_border() {
        let wall = Obstacle::Rect { center: Vec2::zeros(), half_extents: Vec2::new(1.0, 0.1), yaw: 0.0 };
        // Straight through the wall, and past its end 0.3 m off.
        assert_eq!(segment_clearance(&wall, &Vec2::new(0.0, -1.0), &Vec2::new(0.0, 1.0)), 0.0);
        let past = segment_clearance(&wall, &Vec2::new(1.3, -1.0), &Vec2::new(1.3, 1.0));
        assert!((past - 0.3).abs() < 1e-12, "{past}");
        // Turned by 90°, the same segment through the middle now passes 0.9 m from its ends.
        let turned = Obstacle::Rect {
            center: Vec2::zeros(),
            half_extents: Vec2::new(1.0, 0.1),
            yaw: std::f64::consts::FRAC_PI_2,
        };
        let beside = segment_clearance(&turned, &Vec2::new(-1.0, 0.0), &Vec2::new(-0.5, 0.0));
        assert!((beside - 0.4).abs() < 1e-12, "{beside}");
        let pole = Obstacle::Circle { center: Vec2::new(0.0, 0.5), radius: 0.2 };
        let by = segment_clearance(&pole, &Vec2::new(-1.0, 0.0), &Vec2::new(1.0, 0.0));
        assert!((by - 0.3).abs() < 1e-12, "{by}");
        let border = Obstacle::Border { min: Vec2::repeat(-2.0), max: Vec2::repeat(2.0) };
        let inside = segment_clearance(&border, &Vec2::new(-1.5, 0.0), &Vec2::new(1.0, 0.0));
        assert!((inside - 0.5).abs() < 1e-12, "{inside}");
        let map = Obstacles::new(vec![wall, pole, border]);
        assert!(!clear(&map, &Vec2::new(0.0, -1.0), &Vec2::new(0.0, 1.0), 0.1));
        assert!(clear(&map, &Vec2::new(-1.0, -0.5), &Vec2::new(1.0, -0.5), 0.3));
        assert!(!clear(&map, &Vec2::new(-1.0, -0.5), &Vec2::new(1.0, -0.5), 0.45));
    }

    #[test]
    fn corners_of_neighbouring_nodes_clear_their_obstacle() {
        let map = Obstacles::new(vec![
            Obstacle::Rect { center: Vec2::new(1.0, 2.0), half_extents: Vec2::new(1.0, 0.3), yaw: 0.7 },
            Obstacle::Circle { center: Vec2::new(-2.0, 0.0), radius: 0.4 },
        ]);
        let mut nodes = Vec::new();
        corners(&map, 0.15, |p| nodes.push(p));
        assert_eq!(nodes.len(), 4 + CIRCLE_SIDES);
        for p in &nodes {
            assert!(clearance(&map, p) >= 0.15 + CORNER_SLACK_M - 1e-9, "{p}");
        }
        // Round each outline, every edge between neighbouring corners is clear.
        for (range, n) in [(0..4, 4), (4..4 + CIRCLE_SIDES, CIRCLE_SIDES)] {
            let ring = &nodes[range];
            for k in 0..n {
                assert!(clear(&map, &ring[k], &ring[(k + 1) % n], 0.15), "edge {k} of {n}");
            }
        }
    }
}
