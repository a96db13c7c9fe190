//! Soft wall-following: Algorithm 1 and the section "Soft wall following" of the paper.
//!
//! Near an obstacle the plain APF sum can point back the way the robot came (a local
//! minimum). The rule replaces it by a tangent of the obstacle:
//!
//! * **Area A**, `F_ar · F_a < 0` (F_ar = F_a + F_r points away from the goal): the robot
//!   follows the tangent n₁ or n₂ (F_r turned by ±90°).
//! * **Area B**, otherwise if `F_r · F_a < 0` (the obstacle lies between robot and goal):
//!   the robot follows `F_soft = norm(F_ar + 2‖F_r‖ n)`, which equals F_ar where the
//!   repulsion is faint and turns into n as the robot closes in.
//! * Elsewhere the plain sum F_a + F_r + F_in.
//!
//! The tangent is the one nearer F_in when ‖F_in‖ exceeds the threshold F̄_in, and the one
//! nearer the current heading otherwise.
//!
//! Choices where the paper is silent (also in `docs/rpf.md`):
//! * **F_in in area A** only picks the tangent, as Algorithm 1 reads ("choose n₁,₂ as F_i").
//! * **F_in in area B** is added to F_soft. Algorithm 1 replaces F_i by F_soft, but area B
//!   reaches out to the influence range ρ = 10 m: with the arena border as an obstacle it
//!   covers most of the arena, and dropping F_in there would switch inter-robot avoidance
//!   off almost everywhere.
//! * **The first step**: robots start facing their goal ([`crate::RobotState::facing`]), so
//!   "the current heading" is defined from the first tick.
//! * **Ties** (both tangents at the same angle to the reference) go to n₁ = F_r turned
//!   counter-clockwise.

use crate::apf::Forces;
use crate::geometry::Vec2;

/// Which rule of soft wall-following produced the direction.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Area {
    /// Neither area: the plain APF sum.
    Free,
    /// Area A: the pure tangent.
    A,
    /// Area B: the soft blend of F_ar and the tangent.
    B,
}

/// The outcome of soft wall-following for one robot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Steer {
    /// The resultant force F_i whose direction the robot takes (not normalised in the
    /// free area, where it is the APF sum).
    pub force: Vec2,
    /// The rule that applied.
    pub area: Area,
}

/// Applies soft wall-following to `forces`, for a robot moving along `heading` (unit).
pub fn soft_wall_following(forces: &Forces, heading: &Vec2, threshold: f64) -> Steer {
    let fa = forces.attractive;
    let fr = forces.repulsive;
    let far = fa + fr;
    if far.dot(&fa) < 0.0 {
        let n = tangent(&fr, &forces.inter_robot, heading, threshold);
        return Steer { force: n, area: Area::A };
    }
    if fr.dot(&fa) < 0.0 {
        let n = tangent(&fr, &forces.inter_robot, heading, threshold);
        let blend = far + n * (2.0 * fr.norm());
        let norm = blend.norm();
        // far·fa ≥ 0 and n ⟂ fr keep the blend away from zero except in degenerate input.
        let soft = if norm > 0.0 { blend / norm } else { n };
        return Steer { force: soft + forces.inter_robot, area: Area::B };
    }
    Steer { force: forces.sum(), area: Area::Free }
}

/// The tangent n₁ or n₂ of the obstacle whose repulsion is `fr` (non-zero).
pub fn tangent(fr: &Vec2, f_in: &Vec2, heading: &Vec2, threshold: f64) -> Vec2 {
    let n1 = Vec2::new(-fr.y, fr.x).normalize();
    let reference = if f_in.norm() > threshold { f_in } else { heading };
    if n1.dot(reference) >= 0.0 { n1 } else { -n1 }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &Vec2, b: &Vec2) -> bool {
        (a - b).norm() < 1e-12
    }

    fn forces(fa: (f64, f64), fr: (f64, f64), fin: (f64, f64)) -> Forces {
        Forces {
            attractive: Vec2::new(fa.0, fa.1),
            repulsive: Vec2::new(fr.0, fr.1),
            inter_robot: Vec2::new(fin.0, fin.1),
        }
    }

    #[test]
    fn free_area_is_the_plain_sum() {
        // Repulsion pointing along the goal direction: neither area.
        let f = forces((1.0, 0.0), (0.2, 0.1), (0.0, -0.3));
        let s = soft_wall_following(&f, &Vec2::x(), 1.0);
        assert_eq!(s.area, Area::Free);
        assert!(close(&s.force, &Vec2::new(1.2, -0.2)));
    }

    #[test]
    fn area_a_takes_the_tangent_nearer_the_heading() {
        // Goal to +x, obstacle ahead pushing back harder than the goal pulls.
        let f = forces((1.0, 0.0), (-3.0, 0.0), (0.2, 0.0));
        // F_ar = (−2, 0), F_ar·F_a = −2 < 0: area A. n₁ = (0, −3)/3 = (0, −1), n₂ = (0, 1).
        let up = soft_wall_following(&f, &Vec2::new(0.6, 0.8), 1.0);
        assert_eq!(up.area, Area::A);
        assert!(close(&up.force, &Vec2::new(0.0, 1.0)));
        let down = soft_wall_following(&f, &Vec2::new(0.6, -0.8), 1.0);
        assert!(close(&down.force, &Vec2::new(0.0, -1.0)));
    }

    #[test]
    fn area_a_strong_inter_robot_force_overrides_the_heading() {
        let f = forces((1.0, 0.0), (-3.0, 0.0), (0.5, -1.2));
        // ‖F_in‖ = 1.3 > 1: the tangent nearer F_in, (0, −1), though heading points up.
        let s = soft_wall_following(&f, &Vec2::new(0.0, 1.0), 1.0);
        assert_eq!(s.area, Area::A);
        assert!(close(&s.force, &Vec2::new(0.0, -1.0)));
        // Just below the threshold the heading decides again.
        let weak = forces((1.0, 0.0), (-3.0, 0.0), (0.0, -0.99));
        let s = soft_wall_following(&weak, &Vec2::new(0.0, 1.0), 1.0);
        assert!(close(&s.force, &Vec2::new(0.0, 1.0)));
    }

    #[test]
    fn area_b_blends_far_and_the_tangent_and_adds_f_in() {
        // F_r·F_a = −0.5 < 0, F_ar·F_a = 0.5 ≥ 0: area B.
        let f = forces((1.0, 0.0), (-0.5, 0.0), (0.0, 0.0));
        let s = soft_wall_following(&f, &Vec2::new(0.0, 1.0), 1.0);
        assert_eq!(s.area, Area::B);
        // F_ar = (0.5, 0); n = (0, 1); F_ar + 2·0.5·n = (0.5, 1) → /√1.25.
        let k = 1.25f64.sqrt();
        assert!(close(&s.force, &Vec2::new(0.5 / k, 1.0 / k)));
        // With a weak F_in it is added to the unit F_soft.
        let f = forces((1.0, 0.0), (-0.5, 0.0), (0.1, -0.2));
        let s = soft_wall_following(&f, &Vec2::new(0.0, 1.0), 1.0);
        assert!(close(&s.force, &Vec2::new(0.5 / k + 0.1, 1.0 / k - 0.2)));
    }

    #[test]
    fn area_b_is_far_at_the_edge_and_the_tangent_close_in() {
        let heading = Vec2::new(0.0, 1.0);
        // Faint repulsion: F_soft ≈ F_ar direction.
        let faint = soft_wall_following(&forces((1.0, 0.0), (-1e-6, 0.0), (0.0, 0.0)), &heading, 1.0);
        assert!(
            close(&faint.force, &Vec2::new(1.0, 0.0)) || (faint.force - Vec2::new(1.0, 0.0)).norm() < 1e-5
        );
        // Repulsion just under the attraction: F_soft is nearly the tangent.
        let strong = soft_wall_following(&forces((1.0, 0.0), (-0.999_999, 0.0), (0.0, 0.0)), &heading, 1.0);
        assert!((strong.force - Vec2::new(0.0, 1.0)).norm() < 1e-5);
    }

    #[test]
    fn ties_go_to_n1() {
        // Heading exactly along −F_r: both tangents at 90°; n₁ = F_r turned CCW.
        let n = tangent(&Vec2::new(-2.0, 0.0), &Vec2::zeros(), &Vec2::new(1.0, 0.0), 1.0);
        assert!(close(&n, &Vec2::new(0.0, -1.0)));
    }
}
