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

use crate::geometry::{Obstacles, Vec2};

use super::passage::{Widths, facing, in_single_file};

/// How far ahead along its pull a robot looks for a passage's mouth, m.
pub(super) const LOOK_M: f64 = 0.8;

/// Step of the samples along a passage, m.
const STEP_M: f64 = 0.1;

/// Longest passage followed from a point, each way, m.
const REACH_M: f64 = 10.0;

/// The first point ahead of `p` along `pull` (unit), within [`LOOK_M`], that is in single
/// file: the mouth of the passage the robot is headed into.
pub(super) fn mouth_ahead(obstacles: &Obstacles, p: &Vec2, pull: Vec2, w: Widths) -> Option<Vec2> {
    if w.passage_m <= 0.0 || pull.norm() < 0.5 {
        return None;
    }
    (1..=steps(LOOK_M)).map(|k| p + pull * (k as f64 * STEP_M)).find(|q| narrow(obstacles, q, w))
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
    obstacles.nearest(p).is_some_and(|n| n.distance > 0.0) && in_single_file(obstacles, p, w)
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

    #[test]
    fn the_mouth_ahead_is_found_along_the_pull_only() {
        let c = corridor();
        let m = mouth_ahead(&c, &Vec2::new(-2.5, 0.05), Vec2::x(), WIDTHS).expect("a mouth");
        assert!((m.x + 2.0).abs() < 0.11 && m.y == 0.05, "{m}");
        // Too far, pulled away, pulled along the wall face, or the rules off: none.
        assert_eq!(mouth_ahead(&c, &Vec2::new(-3.5, 0.0), Vec2::x(), WIDTHS), None);
        assert_eq!(mouth_ahead(&c, &Vec2::new(-2.5, 0.0), -Vec2::x(), WIDTHS), None);
        assert_eq!(mouth_ahead(&c, &Vec2::new(-2.2, 0.6), Vec2::new(1.0, -0.2).normalize(), WIDTHS), None);
        let off = Widths { passage_m: 0.0, ..WIDTHS };
        assert_eq!(mouth_ahead(&c, &Vec2::new(-2.5, 0.0), Vec2::x(), off), None);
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
