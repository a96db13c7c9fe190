//! The artificial potential field of the paper's section "Artificial Potential Field".

use crate::geometry::{Surface, Vec2};
use crate::params::{MIN_DISTANCE, Params};
use crate::situation::RobotState;

/// The three forces on one robot, kept apart because wall-following needs each of them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Forces {
    /// F_a: unit vector towards the goal.
    pub attractive: Vec2,
    /// F_r: repulsion from the nearest obstacle surface.
    pub repulsive: Vec2,
    /// F_in: the inter-robot force summed over the detected neighbours.
    pub inter_robot: Vec2,
}

impl Forces {
    /// All three forces on robot `me` for the gains η (`eta`) and λ (`lambda`).
    pub fn compute(
        params: &Params,
        me: &RobotState,
        goal: &Vec2,
        nearest: Option<&Surface>,
        others: &[RobotState],
        eta: f64,
        lambda: f64,
    ) -> Self {
        Forces {
            attractive: attractive(&me.position, goal),
            repulsive: nearest.map_or_else(Vec2::zeros, |s| repulsive(s, eta, params.influence_range)),
            inter_robot: inter_robot(&me.position, others, lambda, params.detection_range),
        }
    }

    /// F_ar = F_a + F_r, the force wall-following compares with F_a.
    pub fn attractive_repulsive(&self) -> Vec2 {
        self.attractive + self.repulsive
    }

    /// The plain APF resultant F = F_a + F_r + F_in.
    pub fn sum(&self) -> Vec2 {
        self.attractive + self.repulsive + self.inter_robot
    }
}

/// F_a = (p_g − p)/d_g; zero at the goal itself.
pub fn attractive(p: &Vec2, goal: &Vec2) -> Vec2 {
    let d = goal - p;
    let n = d.norm();
    if n > 0.0 { d / n } else { Vec2::zeros() }
}

/// F_r = η (1/d_o − 1/ρ) (p − p_o)/d_o³ for d_o ≤ ρ, zero beyond.
///
/// Written as η (1/d_o − 1/ρ) n / d_o², with n the outward unit normal, which equals
/// (p − p_o)/d_o in free space and stays defined on and inside the surface; d_o is clamped
/// to [`MIN_DISTANCE`] (a robot inside an obstacle is pushed out along the normal).
pub fn repulsive(surface: &Surface, eta: f64, rho: f64) -> Vec2 {
    if surface.distance > rho {
        return Vec2::zeros();
    }
    let d = surface.distance.max(MIN_DISTANCE);
    surface.normal * (eta * (1.0 / d - 1.0 / rho) / (d * d))
}

/// F_in = Σ_j (0.5 − λ/d_ji)(p_j − p_i)/d_ji over the robots j with d_ji < d_r.
///
/// The term attracts beyond d_ji = 2λ and repels inside it. d_ji is clamped to
/// [`MIN_DISTANCE`]; a robot at exactly the same point has no direction and is skipped.
pub fn inter_robot(p: &Vec2, others: &[RobotState], lambda: f64, detection_range: f64) -> Vec2 {
    inter_robot_terms(p, others, lambda, detection_range, false)
}

/// Σ_j (0.5 − λ/d_ji)(p_j − p_i)/d_ji over the robots j with d_ji < d_r, of the repelling
/// terms only when `repelling_only`.
fn inter_robot_terms(
    p: &Vec2,
    others: &[RobotState],
    lambda: f64,
    detection_range: f64,
    repelling_only: bool,
) -> Vec2 {
    let mut f = Vec2::zeros();
    for o in others {
        let d = o.position - p;
        let n = d.norm();
        if n >= detection_range || n == 0.0 {
            continue;
        }
        let k = 0.5 - lambda / n.max(MIN_DISTANCE);
        if k < 0.0 || !repelling_only {
            f += (d / n) * k;
        }
    }
    f
}

/// The repelling half of [`inter_robot`]: Σ_j min(0, 0.5 − λ/d_ji)(p_j − p_i)/d_ji, the
/// terms of robots closer than 2λ only.
///
/// The product's planner ([`crate::Rpf`]) drops the paper's attraction beyond 2λ: it
/// grows with the number of robots in range (each adds up to 0.5), so in a crowd larger
/// than training's eight it outweighs the goal and pulls the fleet into a knot.
pub fn inter_robot_repulsion(p: &Vec2, others: &[RobotState], lambda: f64, detection_range: f64) -> Vec2 {
    inter_robot_terms(p, others, lambda, detection_range, true)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Obstacle;

    fn close(a: &Vec2, b: &Vec2) -> bool {
        (a - b).norm() < 1e-12
    }

    #[test]
    fn attractive_is_a_unit_vector_to_the_goal() {
        let f = attractive(&Vec2::new(1.0, 1.0), &Vec2::new(4.0, 5.0));
        assert!(close(&f, &Vec2::new(0.6, 0.8)));
        assert_eq!(attractive(&Vec2::new(1.0, 1.0), &Vec2::new(1.0, 1.0)), Vec2::zeros());
    }

    #[test]
    fn repulsive_matches_the_paper_inside_rho_and_vanishes_beyond() {
        // Robot at (2, 0), circle of radius 0.5 at the origin: d_o = 1.5, p_o = (0.5, 0).
        let s = Obstacle::Circle { center: Vec2::zeros(), radius: 0.5 }.surface(&Vec2::new(2.0, 0.0));
        let f = repulsive(&s, 0.05, 10.0);
        // η (1/d − 1/ρ) (p − p_o)/d³ = 0.05 (1/1.5 − 0.1) · 1.5 / 3.375 = 0.012592592…
        let expected = 0.05 * (1.0 / 1.5 - 0.1) * 1.5 / 1.5f64.powi(3);
        assert!((expected - 0.012_592_592_592_592_6).abs() < 1e-15);
        assert!(close(&f, &Vec2::new(expected, 0.0)));
        // Beyond ρ: nothing.
        let far = Obstacle::Circle { center: Vec2::zeros(), radius: 0.5 }.surface(&Vec2::new(11.0, 0.0));
        assert_eq!(repulsive(&far, 0.05, 10.0), Vec2::zeros());
        // Exactly at ρ it is zero by the formula.
        let at = Obstacle::Circle { center: Vec2::zeros(), radius: 0.5 }.surface(&Vec2::new(10.5, 0.0));
        assert!(repulsive(&at, 0.05, 10.0).norm() < 1e-15);
    }

    #[test]
    fn repulsive_inside_an_obstacle_pushes_out_and_stays_finite() {
        let s = Obstacle::Circle { center: Vec2::zeros(), radius: 0.5 }.surface(&Vec2::new(0.0, 0.3));
        let f = repulsive(&s, 0.1, 10.0);
        assert!(f.y > 0.0 && f.x == 0.0 && f.y.is_finite());
        let d = MIN_DISTANCE;
        assert!((f.y - 0.1 * (1.0 / d - 0.1) / (d * d)).abs() < 1e-6);
    }

    #[test]
    fn inter_robot_attracts_far_repels_near_ignores_beyond_range() {
        let p = Vec2::zeros();
        let others = [
            // d = 1, λ = 2: (0.5 − 2) · (1, 0) = (−1.5, 0)
            RobotState::at_rest(Vec2::new(1.0, 0.0), 0.0),
            // d = 5: (0.5 − 0.4) · (0, 1) = (0, 0.1)
            RobotState::at_rest(Vec2::new(0.0, 5.0), 0.0),
            // d = 7 > d_r = 6: ignored
            RobotState::at_rest(Vec2::new(-7.0, 0.0), 0.0),
        ];
        let f = inter_robot(&p, &others, 2.0, 6.0);
        assert!(close(&f, &Vec2::new(-1.5, 0.1)));
        // Exactly at d_r is outside (N_i needs d_ji < d_r).
        let edge = [RobotState::at_rest(Vec2::new(6.0, 0.0), 0.0)];
        assert_eq!(inter_robot(&p, &edge, 2.0, 6.0), Vec2::zeros());
        // A diagonal neighbour at d = 2√2 with λ = 1: (0.5 − 1/(2√2)) · (1, 1)/√2.
        let diag = [RobotState::at_rest(Vec2::new(2.0, 2.0), 0.0)];
        let k = 0.5 - 1.0 / 8f64.sqrt();
        assert!(close(&inter_robot(&p, &diag, 1.0, 6.0), &(Vec2::new(1.0, 1.0) * (k / 2f64.sqrt()))));
    }

    #[test]
    fn repulsion_keeps_only_the_robots_inside_two_lambda() {
        let p = Vec2::zeros();
        let others = [
            // d = 1 < 2λ = 4: (0.5 − 2) (1, 0) = (−1.5, 0), as in the paper's sum.
            RobotState::at_rest(Vec2::new(1.0, 0.0), 0.0),
            // d = 5 > 2λ: the paper attracts by 0.1, the repulsion ignores it.
            RobotState::at_rest(Vec2::new(0.0, 5.0), 0.0),
        ];
        assert!(close(&inter_robot_repulsion(&p, &others, 2.0, 6.0), &Vec2::new(-1.5, 0.0)));
        assert!(close(&inter_robot(&p, &others, 2.0, 6.0), &Vec2::new(-1.5, 0.1)));
    }

    #[test]
    fn forces_sum() {
        let params = Params::default();
        let me = RobotState::at_rest(Vec2::zeros(), 0.0);
        let s = Obstacle::Circle { center: Vec2::new(0.0, -1.5), radius: 0.5 }.surface(&me.position);
        let others = [RobotState::at_rest(Vec2::new(1.0, 0.0), 0.0)];
        let f = Forces::compute(&params, &me, &Vec2::new(3.0, 0.0), Some(&s), &others, 0.05, 2.0);
        assert!(close(&f.attractive, &Vec2::new(1.0, 0.0)));
        // d_o = 1: 0.05 (1 − 0.1) / 1 = 0.045 upwards.
        assert!(close(&f.repulsive, &Vec2::new(0.0, 0.045)));
        assert!(close(&f.inter_robot, &Vec2::new(-1.5, 0.0)));
        assert!(close(&f.sum(), &Vec2::new(-0.5, 0.045)));
        assert!(close(&f.attractive_repulsive(), &Vec2::new(1.0, 0.045)));
    }
}
