//! Keeping right in a narrow passage: the product planner's rule for robots that meet
//! head-on in a corridor (docs/rpf.md, "Keeping right in a passage").
//!
//! The paper's field repels a robot from its nearest surface only. Between two walls the
//! nearest one flips as the robot crosses the middle, so the field holds it on the centre
//! line, hard (0.25 m from a wall, η = 0.1 repels several times the unit attraction). Two
//! robots meeting there stop nose to nose, and a detour's turn cannot move either off the
//! line: the walls push it back within a tick. ORCA passes such a pair by stepping both
//! aside. So does this rule: a robot that meets another in a passage leaves the walls to
//! the safety layer and turns right, as its counterpart does, so the two step to opposite
//! sides and pass.

use crate::geometry::Surface;
use crate::params::Params;
use crate::situation::Situation;

/// How far off the goal's direction another robot still counts as ahead: cos 45°.
const AHEAD_COS: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// How nearly opposite two surfaces must face to make a passage: cos 135° and beyond.
const FACING_COS: f64 = -std::f64::consts::FRAC_1_SQRT_2;

/// Whether the robot of `s` meets another in a passage: a surface on each side of it,
/// closer together than `passage_m` (measured through the robot), and another robot ahead
/// within `meeting_m` of contact. `nearest` is the nearest surface to the robot.
pub(super) fn meets_in_passage(
    params: &Params,
    s: &Situation<'_>,
    nearest: Option<&Surface>,
    passage_m: f64,
    meeting_m: f64,
) -> bool {
    let Some(near) = nearest else { return false };
    near.distance < passage_m && robot_ahead(params, s, meeting_m) && across(s, near, passage_m)
}

/// Another robot within `meeting_m` of contact, within 45° of the goal's direction.
fn robot_ahead(params: &Params, s: &Situation<'_>, meeting_m: f64) -> bool {
    let to_goal = s.goal - s.me.position;
    let goal_m = to_goal.norm();
    if goal_m == 0.0 {
        return false;
    }
    let reach = 2.0 * params.safety_radius + meeting_m;
    s.others.iter().any(|o| {
        let d = o.position - s.me.position;
        let n = d.norm();
        n > 0.0 && n < reach && d.dot(&to_goal) > AHEAD_COS * n * goal_m
    })
}

/// A surface facing `near` across the robot, the two closer together than `passage_m`.
fn across(s: &Situation<'_>, near: &Surface, passage_m: f64) -> bool {
    let mut found = false;
    s.obstacles.supporting(&s.me.position, passage_m, |normal, distance| {
        found |= normal.dot(&near.normal) < FACING_COS && distance + near.distance < passage_m;
    });
    found
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Obstacle, Obstacles, Vec2};
    use crate::situation::RobotState;

    /// A corridor `width` m wide along x, from x = −2 to 2, inside a 10 m room.
    fn corridor(width: f64) -> Obstacles {
        let wall = |sign: f64| Obstacle::Rect {
            center: Vec2::new(0.0, sign * (width / 2.0 + 1.0)),
            half_extents: Vec2::new(2.0, 1.0),
            yaw: 0.0,
        };
        Obstacles::new(vec![
            wall(1.0),
            wall(-1.0),
            Obstacle::Border { min: Vec2::new(-5.0, -5.0), max: Vec2::new(5.0, 5.0) },
        ])
    }

    fn meets(obstacles: &Obstacles, me: Vec2, other: Vec2, goal: Vec2) -> bool {
        let params = Params::default();
        let others = [RobotState::facing(other, me)];
        let s = Situation { robot: 0, me: RobotState::facing(me, goal), goal, obstacles, others: &others };
        meets_in_passage(&params, &s, obstacles.nearest(&me).as_ref(), 0.8, 0.15)
    }

    #[test]
    fn two_robots_nose_to_nose_in_a_corridor_meet() {
        let c = corridor(0.6);
        let goal = Vec2::new(3.0, 0.0);
        assert!(meets(&c, Vec2::new(-0.3, 0.0), Vec2::new(-0.06, 0.02), goal));
        // Off the centre line, both walls still count.
        assert!(meets(&c, Vec2::new(-0.3, 0.12), Vec2::new(-0.06, 0.05), goal));
    }

    #[test]
    fn a_robot_behind_far_off_or_out_of_the_passage_is_not_a_meeting() {
        let c = corridor(0.6);
        let goal = Vec2::new(3.0, 0.0);
        // Behind, and ahead but beyond the meeting distance.
        assert!(!meets(&c, Vec2::new(-0.3, 0.0), Vec2::new(-0.55, 0.0), goal));
        assert!(!meets(&c, Vec2::new(-0.3, 0.0), Vec2::new(0.1, 0.0), goal));
        // A corridor wider than the passage width.
        assert!(!meets(&corridor(1.2), Vec2::new(-0.3, 0.0), Vec2::new(-0.06, 0.0), goal));
        // In front of the corridor's mouth, in a queue against the wall face: one surface.
        assert!(!meets(&c, Vec2::new(-2.3, 0.6), Vec2::new(-2.06, 0.6), Vec2::new(3.0, 0.6)));
        // In the open.
        assert!(!meets(&Obstacles::none(), Vec2::zeros(), Vec2::new(0.24, 0.0), goal));
    }
}
