//! Single-file passages found from the map, for the reservation queue of
//! [`super::queue`] (docs/rpf.md, "Traffic"): where a robot's pull leads into one (its
//! mouth), and its centre line.
//!
//! The rules of [`super::passage`] settle a meeting inside: one of the two backs out. In a
//! long passage that costs the whole way back, and with queues on both sides the one
//! backing out runs into its own queue (`hall-4-w0.46-l3-o1`, two robots each way through
//! a corridor 3 m long: robots met in the middle and stayed there). The station sees every
//! drone, so the planner decides at the mouth instead, with a queue; this module only
//! finds the passages. A point is in single file when its nearest surface and one facing
//! it lie closer together than single file ([`super::passage::in_single_file`]).

use crate::geometry::{Obstacles, Surface, Vec2};

use super::passage::{Widths, facing};

/// How far ahead along its pull a robot looks for a passage's mouth, m.
pub(super) const LOOK_M: f64 = 0.8;

/// Step of the samples along a passage, m.
const STEP_M: f64 = 0.1;

/// Longest passage followed from a point, each way, m.
const REACH_M: f64 = 10.0;

/// The first point ahead of `p` along `pull` (unit), within [`LOOK_M`], that is in single
/// file: the mouth of the passage the robot is headed into. `clearance_m` is `p`'s distance
/// to its nearest surface (infinite without obstacles).
///
/// Most ticks are in the open or in a passage wider than single file, so samples are ruled
/// out by bounds first: a point in single file has two surfaces (supporting planes, as
/// [`facing`] takes them) closer together than single file, the nearest one included.
/// Each plane's distance (signed, inside an obstacle too) changes by at most the distance
/// moved, so the least of them by at most that and the sum of the two least by at most
/// twice that: one pass over the obstacles rules a sample out, or several ahead of it. The
/// samples and the answer are those of testing every one in full.
pub(super) fn mouth_ahead(
    obstacles: &Obstacles,
    p: &Vec2,
    clearance_m: f64,
    pull: Vec2,
    w: Widths,
) -> Option<Vec2> {
    if w.passage_m <= 0.0 || pull.norm() < 0.5 {
        return None;
    }
    let (below, step) = (w.single_file() + BOUND_SLACK_M, pull.norm() * STEP_M);
    // The least distance and the least sum of two last measured, and how far back; at
    // `p`, the sum is at least twice the least.
    let (mut least_m, mut pair_m, mut back_m) = (clearance_m, 2.0 * clearance_m, 0.0);
    for k in 1..=steps(LOOK_M) {
        back_m += step;
        if least_m - back_m >= below || pair_m - 2.0 * back_m >= below {
            continue;
        }
        let q = p + pull * (k as f64 * STEP_M);
        (least_m, pair_m) = two_least(obstacles, &q);
        back_m = 0.0;
        if least_m < below && pair_m < below && narrow(obstacles, &q, w) {
            return Some(q);
        }
    }
    None
}

/// What a bound on distances keeps for rounding, m.
const BOUND_SLACK_M: f64 = 1e-9;

/// The least distance from `q` to a supporting plane of the free space, and the least sum
/// of two planes' distances (infinite where there are not two).
fn two_least(obstacles: &Obstacles, q: &Vec2) -> (f64, f64) {
    let (mut first, mut second) = (f64::INFINITY, f64::INFINITY);
    obstacles.supporting(q, f64::INFINITY, |_, d| {
        if d < first {
            (first, second) = (d, first);
        } else if d < second {
            second = d;
        }
    });
    (first, first + second)
}

/// The centre line of the single-file passage at `q`: its two ends, as far as it stays
/// single file straight along the walls at `q` (a passage that bends is taken as two).
pub(super) fn lane_through(obstacles: &Obstacles, q: &Vec2, w: Widths) -> Option<(Vec2, Vec2)> {
    let near = obstacles.nearest(q)?;
    let (_, other) = facing(obstacles, q, &near, w.single_file())?;
    let centre = (near.point + other.point) / 2.0;
    // Across from wall to wall: at a mouth between two corners the nearest normal is
    // tilted, the line between the two surface points is not.
    let across = other.point - near.point;
    let n = across.norm();
    let across = if n > 1e-9 { across / n } else { near.normal };
    let axis = Vec2::new(-across.y, across.x);
    let end = |sign: f64| {
        let mut t = 0.0;
        while t < REACH_M && narrow(obstacles, &(centre + axis * (sign * (t + STEP_M))), w) {
            t += STEP_M;
        }
        centre + axis * (sign * t)
    };
    Some((end(-1.0), end(1.0)))
}

fn steps(m: f64) -> usize {
    // A few metres at most: the conversion is exact.
    (m / STEP_M).round() as usize
}

/// Whether `p` is free and in single file: a point inside a wall has its own faces close
/// on both sides, and is no passage.
pub(super) fn narrow(obstacles: &Obstacles, p: &Vec2, w: Widths) -> bool {
    obstacles.nearest(p).is_some_and(|n| narrow_at(obstacles, p, &n, w))
}

/// [`narrow`] at `p` whose nearest surface is `near`.
pub(super) fn narrow_at(obstacles: &Obstacles, p: &Vec2, near: &Surface, w: Widths) -> bool {
    near.distance > 0.0 && facing(obstacles, p, near, w.single_file()).is_some()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Obstacle;

    const WIDTHS: Widths = Widths { passage_m: 0.8, single_file_m: 0.46, meeting_m: 0.15 };

    /// A corridor 0.4 m wide along x from −2 to 2 in a 10 m room.
    fn corridor() -> Obstacles {
        let wall = |sign: f64| Obstacle::Rect {
            center: Vec2::new(0.0, sign * 1.2),
            half_extents: Vec2::new(2.0, 1.0),
            yaw: 0.0,
        };
        Obstacles::new(vec![
            wall(1.0),
            wall(-1.0),
            Obstacle::Border { min: Vec2::repeat(-5.0), max: Vec2::repeat(5.0) },
        ])
    }

    /// [`mouth_ahead`] from `p`, with `p`'s clearance.
    fn ahead(map: &Obstacles, p: Vec2, pull: Vec2, w: Widths) -> Option<Vec2> {
        let clearance = map.nearest(&p).map_or(f64::INFINITY, |n| n.distance);
        mouth_ahead(map, &p, clearance, pull, w)
    }

    /// Skipping samples by the bounds changes no answer: against testing every sample, from
    /// points all over a room with a single-file corridor, a wider passage, a tilted box and
    /// cylinders, inside obstacles too, pulled every way.
    #[test]
    fn the_bound_on_the_distance_changes_no_mouth() {
        let mut items = corridor().items().to_vec();
        items.push(Obstacle::Rect {
            center: Vec2::new(2.5, 2.5),
            half_extents: Vec2::new(1.0, 0.2),
            yaw: 0.7,
        });
        items.push(Obstacle::Circle { center: Vec2::new(-2.5, -2.6), radius: 0.6 });
        items.push(Obstacle::Circle { center: Vec2::new(-2.5, -1.35), radius: 0.4 });
        // A passage 0.6 m wide: not single file.
        for y in [-2.0, -3.0] {
            items.push(Obstacle::Rect {
                center: Vec2::new(2.5, y),
                half_extents: Vec2::new(1.0, 0.2),
                yaw: 0.0,
            });
        }
        let map = Obstacles::new(items);
        let every = |p: &Vec2, pull: Vec2| {
            (1..=steps(LOOK_M)).map(|k| p + pull * (k as f64 * STEP_M)).find(|q| narrow(&map, q, WIDTHS))
        };
        let (mut mouths, mut points) = (0, 0);
        for i in 0..=100 {
            for j in 0..=100 {
                let p = Vec2::new(-5.0 + 0.1 * f64::from(i), -5.0 + 0.1 * f64::from(j));
                for a in 0..12 {
                    let pull = Vec2::new(
                        f64::from(a).mul_add(0.52, 0.1).cos(),
                        f64::from(a).mul_add(0.52, 0.1).sin(),
                    );
                    let want = every(&p, pull);
                    assert_eq!(ahead(&map, p, pull, WIDTHS), want, "from {p} along {pull}");
                    mouths += usize::from(want.is_some());
                    points += 1;
                }
            }
        }
        assert!(mouths > points / 100, "the test sees mouths: {mouths} of {points}");
    }

    #[test]
    fn the_mouth_ahead_is_found_along_the_pull_only() {
        let c = corridor();
        let m = ahead(&c, Vec2::new(-2.5, 0.05), Vec2::x(), WIDTHS).expect("a mouth");
        assert!((m.x + 2.0).abs() < 0.11 && m.y == 0.05, "{m}");
        // Too far, pulled away, pulled along the wall face, or the rules off: none.
        assert_eq!(ahead(&c, Vec2::new(-3.5, 0.0), Vec2::x(), WIDTHS), None);
        assert_eq!(ahead(&c, Vec2::new(-2.5, 0.0), -Vec2::x(), WIDTHS), None);
        assert_eq!(ahead(&c, Vec2::new(-2.2, 0.6), Vec2::new(1.0, -0.2).normalize(), WIDTHS), None);
        let off = Widths { passage_m: 0.0, ..WIDTHS };
        assert_eq!(ahead(&c, Vec2::new(-2.5, 0.0), Vec2::x(), off), None);
    }

    #[test]
    fn a_lane_is_the_centre_line_from_mouth_to_mouth() {
        let c = corridor();
        let (a, b) = lane_through(&c, &Vec2::new(0.7, 0.1), WIDTHS).expect("a lane");
        let (a, b) = if a.x < b.x { (a, b) } else { (b, a) };
        assert!(a.y.abs() < 1e-9 && b.y.abs() < 1e-9, "on the centre line: {a} {b}");
        assert!((a.x + 2.0).abs() < 0.11 && (b.x - 2.0).abs() < 0.11, "mouth to mouth: {a} {b}");
        // In the open there is none.
        assert_eq!(lane_through(&c, &Vec2::new(0.0, 3.0), WIDTHS), None);
    }
}
