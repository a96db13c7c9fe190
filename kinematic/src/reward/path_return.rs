//! The paper's reward applied to paths flown by any planner: what training would have paid
//! for them.
//!
//! Travel and smoothness say how a method flies; this says how the objective that trains
//! RPF ranks it. Whether a failing comparison is the reward's doing (it prefers what the
//! policy flies) or the learner's (it pays more for what the policy did not learn) can
//! only be told on the same paths (docs/training.md, finding 15).

use super::{Collision, Reward, Step, Terms};
use crate::ScenarioLayout;
use rpf_planner::geometry::wrap_angle;
use rpf_planner::{RobotState, Vec2};

/// A displacement shorter than this is standing still: the heading stays.
const STILL: f64 = 1e-9;

/// The return of flown paths under a reward, per robot.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PathReturn {
    /// Σ_t γ^t r_{t+1} from the start, the quantity PPO maximises, averaged over robots.
    pub discounted: f64,
    /// The same by term, averaged over robots.
    pub terms: Terms,
}

/// Scores `paths` (robot i's position at every step, start included, as
/// [`crate::run_episode`] records them) under `reward`, as if they had been flown in a
/// training episode of `horizon` steps of `dt`.
///
/// A robot's heading is its direction of motion; it starts facing its goal, as in the
/// world. Each robot is scored until it arrives, and with [`Collision::Terminal`] until
/// its first collision, after which training would have stopped it (the others, which
/// flew on past it, are scored on the paths they flew). Steps beyond `horizon` are not
/// scored.
pub fn path_return(
    layout: &ScenarioLayout,
    paths: &[Vec<Vec2>],
    reward: &Reward,
    dt: f64,
    horizon: usize,
) -> PathReturn {
    let p = &layout.params;
    let n = paths.len().min(layout.starts.len()).min(layout.goals.len());
    if n == 0 {
        return PathReturn::default();
    }
    let gamma = f64::from(reward.gamma);
    let mut total = PathReturn::default();
    for i in 0..n {
        let goal = layout.goals[i];
        let path = &paths[i];
        let Some(start) = path.first() else { continue };
        if (goal - start).norm() < p.safety_radius {
            continue;
        }
        let mut heading = RobotState::facing(*start, goal).heading;
        let straight = (goal - layout.starts[i]).norm();
        let (mut flown, mut weight) = (0.0f64, 1.0f64);
        let mut terms = Terms::default();
        let mut discounted = 0.0f64;
        for t in 1..path.len().min(horizon + 1) {
            let step_vec = path[t] - path[t - 1];
            let before = heading;
            if step_vec.norm() > STILL {
                heading = step_vec.y.atan2(step_vec.x);
            }
            flown += step_vec.norm();
            let at = path[t];
            let step = Step {
                turn: wrap_angle(heading - before).abs(),
                goal_before: (goal - path[t - 1]).norm(),
                goal_after: (goal - at).norm(),
                path: flown,
                straight,
                hit_robot: paths.iter().enumerate().any(|(j, q)| {
                    j != i && q.get(t).is_some_and(|q| (q - at).norm() < 2.0 * p.safety_radius)
                }),
                obstacle: layout.obstacles.nearest(&at).map(|s| s.distance),
                steps_left: horizon - t,
            };
            let o = reward.pay(p, dt, &step);
            discounted += weight * f64::from(o.reward);
            terms.add(&o.terms.scaled(weight as f32));
            weight *= gamma;
            let collided = o.hit_robot || o.hit_obstacle;
            if o.arrived || (reward.collision == Collision::Terminal && collided) {
                break;
            }
        }
        total.discounted += discounted;
        total.terms.add(&terms);
    }
    PathReturn { discounted: total.discounted / n as f64, terms: total.terms.scaled(1.0 / n as f32) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rpf_planner::{Obstacles, Params};

    /// A layout of single robots from start and goal points, for hand-computed returns.
    fn layout(starts: &[(f64, f64)], goals: &[(f64, f64)]) -> ScenarioLayout {
        ScenarioLayout {
            params: Params::default(),
            starts: starts.iter().map(|p| Vec2::new(p.0, p.1)).collect(),
            goals: goals.iter().map(|p| Vec2::new(p.0, p.1)).collect(),
            obstacles: Obstacles::none(),
            arena: None,
        }
    }

    #[test]
    fn a_straight_flight_is_paid_by_hand() {
        // 0.5 m/s for 0.1 s: 0.05 m per step, 1.02 m to fly; arrival when d_g < 0.1, after
        // 19 steps (d_g = 0.07), with d_a = 0.95 and d_s = 1.02.
        let l = layout(&[(0.0, 0.0)], &[(1.02, 0.0)]);
        let path: Vec<Vec2> = (0..=19).map(|k| Vec2::new(0.05 * f64::from(k), 0.0)).collect();
        let horizon = 100;
        let scored = path_return(&l, &[path], &Reward::default(), 0.1, horizon);
        let g = 0.999f64;
        let progress: f64 =
            (1..=19).map(|t| g.powi(t - 1) * (1.0 - (1.02 - 0.05 * f64::from(t)) / 10.0)).sum();
        let stay: f64 = (1..=(horizon as i32 - 19)).map(|k| g.powi(k)).sum::<f64>() * (1.0 - 0.07 / 10.0);
        let expected = progress + g.powi(18) * (300.0 - 100.0 * 0.95 / 1.02 + stay);
        assert!((scored.discounted - expected).abs() < 1e-2, "{scored:?} vs {expected}");
        assert_eq!(scored.terms.turn, 0.0);
    }

    #[test]
    fn a_reversal_costs_the_turn_and_a_collision_ends_the_score() {
        // Out and back: the reversal is a 180° turn; the first step along the goal is not.
        let l = layout(&[(0.0, 0.0)], &[(5.0, 0.0)]);
        let path = vec![Vec2::new(0.0, 0.0), Vec2::new(0.05, 0.0), Vec2::new(0.0, 0.0)];
        let scored = path_return(&l, &[path], &Reward::default(), 0.1, 1000);
        assert!((scored.terms.turn - (-5.0 * 0.999)).abs() < 1e-4, "{scored:?}");

        // Two robots meeting head-on: both collide in step 1 and score nothing after it.
        let l = layout(&[(0.0, 0.0), (0.25, 0.0)], &[(5.0, 0.0), (-5.0, 0.0)]);
        let a: Vec<Vec2> = (0..10).map(|k| Vec2::new(0.05 * f64::from(k), 0.0)).collect();
        let b: Vec<Vec2> = (0..10).map(|k| Vec2::new(0.25 - 0.05 * f64::from(k), 0.0)).collect();
        let scored = path_return(&l, &[a, b], &Reward::default(), 0.1, 1000);
        let expected = -100.0 + 1.0 - (4.95 + 5.2) / 2.0 / 10.0;
        assert!((scored.discounted - expected).abs() < 1e-4, "{scored:?} vs {expected}");
    }
}
