//! Which way a robot at rest slides along a wall.
//!
//! The paper's wall-following ([`crate::wall::soft_wall_following`]) turns a robot onto the
//! wall's tangent nearest its heading. A robot the shield holds still (against a wall, in a
//! crowd) keeps the heading it came with, whatever its way says: in rooms joined by a door
//! 0.65–0.75 m wide, robots pushed along the door's wall slid on into its corner with the
//! fence and stayed there (`rooms-10-w0.75-o1.5`, all four failed runs). For a robot at
//! rest `rpf` picks the tangent by the way's direction instead; `rpf-paper` is unchanged.

use crate::geometry::Vec2;
use crate::params::Params;
use crate::situation::Situation;

/// Below this share of the speed a robot is at rest.
pub(super) const RESTING: f64 = 0.1;

/// The heading that picks the wall-following's tangent for the robot of `s`, flying to
/// `target`: its heading while it moves, the way's direction while at rest.
pub(super) fn heading(params: &Params, s: &Situation<'_>, target: &Vec2) -> Vec2 {
    let to_target = target - s.me.position;
    if s.me.velocity.norm() < RESTING * params.speed && to_target.norm() > 1e-9 {
        to_target / to_target.norm()
    } else {
        s.me.direction()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::apf::{Forces, repulsive};
    use crate::geometry::{Obstacle, Obstacles};
    use crate::situation::RobotState;
    use crate::wall::soft_wall_following;

    /// A robot at rest against a wall face, heading up along it, its way down along it:
    /// the tangent it slides along is the way's, not its old heading's; moving, it keeps
    /// its heading's.
    #[test]
    fn at_rest_the_way_picks_the_wall_s_tangent() {
        let params = Params::default();
        let wall = Obstacles::new(vec![Obstacle::Rect {
            center: Vec2::new(1.0, 0.0),
            half_extents: Vec2::new(0.1, 3.0),
            yaw: 0.0,
        }]);
        let p = Vec2::new(0.78, 0.0);
        let target = Vec2::new(1.2, -2.0);
        let near = wall.nearest(&p).unwrap();
        let forces = Forces {
            attractive: (target - p).normalize(),
            repulsive: repulsive(&near, 0.1, params.influence_range),
            inter_robot: Vec2::zeros(),
        };
        let at_rest =
            RobotState { position: p, heading: std::f64::consts::FRAC_PI_2, velocity: Vec2::zeros() };
        let s = Situation { robot: 0, me: at_rest, goal: target, obstacles: &wall, others: &[] };
        let h = heading(&params, &s, &target);
        assert!(h.y < 0.0, "the way's direction: {h}");
        let steer = soft_wall_following(&forces, &h, params.wall_threshold);
        assert!(steer.force.y < 0.0, "slides down, along its way: {:?}", steer.force);
        // With the heading it came with it would slide up, away from its way.
        let old = soft_wall_following(&forces, &at_rest.direction(), params.wall_threshold);
        assert!(old.force.y > 0.0, "{:?}", old.force);
        let moving = RobotState { velocity: Vec2::new(0.0, 0.5), ..at_rest };
        let s = Situation { me: moving, ..s };
        assert!(heading(&params, &s, &target).y > 0.99, "moving, its own heading");
    }
}
