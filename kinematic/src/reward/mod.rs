//! The paper's reward (its section "Optimization by PPO"): what one robot's step of an
//! episode in this world pays, R_m + R_s + R_o + R_c + R_p, and what flown paths would have
//! been paid ([`path_return`]).
//!
//! With the world, not with the trainer, because it is a property of an episode: rpf-train
//! pays it step by step to the learner, rpf-eval scores every evaluated run with it, and
//! both must pay by the same rule without evaluation depending on training.
//!
//! Feature `clap`: [`clap::ValueEnum`] for [`ProgressTerm`], [`Collision`] and
//! [`AfterArrival`], which `rpf train` takes as flags.

use rpf_planner::Params;

mod path_return;

pub use path_return::{PathReturn, path_return};

/// Steps of the paper's training episode (its training table: 1000): the horizon over which
/// `rpf train` pays with its default settings, and over which `rpf eval` scores flown paths.
pub const PAPER_HORIZON_STEPS: usize = 1000;

/// How the dense goal term R_p is paid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum ProgressTerm {
    /// The paper's `R_p = 1 − d_g/d_m` every step within d_m of the goal.
    Paper,
    /// Potential-based shaping with the same potential, `R_p = γΦ(s′) − Φ(s)` with
    /// `Φ = (d_m − min(d_g, d_m))/(v·dt)`: worth up to 1 per step of flight straight at
    /// the goal, like the paper's term, but nothing for hovering near the goal, which the
    /// paper's term pays for indefinitely (docs/training.md).
    Potential,
}

/// What a collision does to the robot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Collision {
    /// The robot takes the penalty once and leaves the episode (a terminal state).
    Terminal,
    /// The robot flies on, as in evaluation, and takes the penalty at every step it is in
    /// contact: crashing cannot end the costs of a bad situation early.
    Continue,
}

/// What an arrived robot earns for the rest of the episode.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum AfterArrival {
    /// It sits on its goal to the end of the episode and keeps earning R_p there (almost 1
    /// per step with [`ProgressTerm::Paper`]). It takes no more actions, so what it would earn is
    /// paid at arrival, discounted: `Σ_{k=1..n} γ^k R_p(d_g)` for the `n` steps left. Without
    /// this a robot that arrives forfeits the R_p it would earn hovering next to its goal,
    /// and hovering becomes the better policy (docs/training.md).
    #[default]
    Stay,
    /// It leaves the episode and earns nothing more.
    Leave,
}

/// Reward constants of the paper.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reward {
    /// What a collision does.
    pub collision: Collision,
    /// What an arrived robot earns afterwards.
    pub after_arrival: AfterArrival,
    /// How R_p is paid.
    pub progress: ProgressTerm,
    /// γ, for [`ProgressTerm::Potential`].
    pub gamma: f32,
    /// R_m = `arrival − arrival_path · d_a/d_s` on arrival.
    pub arrival: f32,
    /// See `arrival`.
    pub arrival_path: f32,
    /// R_s for a heading change above `turn_limit`.
    pub turn: f32,
    /// Heading change that costs `turn`, rad (45°).
    pub turn_limit: f64,
    /// R_o for a robot–robot collision.
    pub robot_collision: f32,
    /// R_c for d_o < r.
    pub obstacle_collision: f32,
    /// R_c for r ≤ d_o < 2r.
    pub obstacle_near: f32,
}

impl Default for Reward {
    fn default() -> Self {
        Reward {
            collision: Collision::Terminal,
            after_arrival: AfterArrival::Stay,
            progress: ProgressTerm::Paper,
            gamma: 0.999,
            arrival: 300.0,
            arrival_path: 100.0,
            turn: -5.0,
            turn_limit: std::f64::consts::FRAC_PI_4,
            robot_collision: -100.0,
            obstacle_collision: -100.0,
            obstacle_near: -20.0,
        }
    }
}

/// What one robot's step did, as far as the reward is concerned: the facts
/// [`Reward::pay`] needs, so that training and the scoring of flown paths
/// ([`path_return`]) pay by the same rule.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// Heading change over the step, rad, in [0, π].
    pub turn: f64,
    /// Distance to the goal before the step, m.
    pub goal_before: f64,
    /// Distance to the goal after it, m.
    pub goal_after: f64,
    /// Path flown from the start, this step included, m (R_m's d_a).
    pub path: f64,
    /// Start–goal distance, m (R_m's d_s).
    pub straight: f64,
    /// It ended the step closer than 2r to another robot.
    pub hit_robot: bool,
    /// Distance to the nearest obstacle surface after the step, m, if there is one.
    pub obstacle: Option<f64>,
    /// Steps of the episode after this one, for what an arrived robot earns until its end.
    pub steps_left: usize,
}

impl Reward {
    /// The reward of one step: the paper's R_m, R_s, R_o, R_c and R_p.
    pub fn pay(&self, p: &Params, dt: f64, s: &Step) -> StepOutcome {
        let mut t = Terms::default();
        if s.turn > self.turn_limit {
            t.turn = self.turn;
        }
        let arrived = s.goal_after < p.safety_radius;
        if arrived {
            let ratio = (s.path / s.straight.max(p.safety_radius)) as f32;
            t.arrival = self.arrival - self.arrival_path * ratio;
        }
        if s.hit_robot {
            t.collision += self.robot_collision;
        }
        let mut hit_obstacle = false;
        match s.obstacle {
            Some(d) if d < p.safety_radius => {
                t.collision += self.obstacle_collision;
                hit_obstacle = true;
            }
            Some(d) if d < 2.0 * p.safety_radius => t.near = self.obstacle_near,
            _ => {}
        }
        let gamma = f64::from(self.gamma);
        let progress = |from: f64, to: f64| match self.progress {
            ProgressTerm::Paper if to < p.goal_range => 1.0 - to / p.goal_range,
            ProgressTerm::Paper => 0.0,
            ProgressTerm::Potential => {
                let phi = |d: f64| (p.goal_range - d.min(p.goal_range)) / (p.speed * dt);
                gamma * phi(to) - phi(from)
            }
        };
        t.progress = progress(s.goal_before, s.goal_after) as f32;
        if arrived && self.after_arrival == AfterArrival::Stay {
            // Σ_{k=1..n} γ^k = γ(1 − γ^n)/(1 − γ).
            let n = s.steps_left;
            let sum =
                if gamma < 1.0 { gamma * (1.0 - gamma.powi(n as i32)) / (1.0 - gamma) } else { n as f64 };
            t.progress += (sum * progress(s.goal_after, s.goal_after)) as f32;
        }
        let done = arrived || (self.collision == Collision::Terminal && (s.hit_robot || hit_obstacle));
        StepOutcome { reward: t.total(), terms: t, done, arrived, hit_robot: s.hit_robot, hit_obstacle }
    }
}

/// A reward split into the paper's terms, to see what a policy is paid for.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Terms {
    /// R_m, on arrival.
    pub arrival: f32,
    /// R_s, for sharp turns.
    pub turn: f32,
    /// R_o and R_c's collision part.
    pub collision: f32,
    /// R_c's part for r ≤ d_o < 2r.
    pub near: f32,
    /// R_p.
    pub progress: f32,
}

impl Terms {
    /// The total reward.
    pub fn total(&self) -> f32 {
        self.arrival + self.turn + self.collision + self.near + self.progress
    }

    /// Adds `other` term by term.
    pub fn add(&mut self, other: &Terms) {
        self.arrival += other.arrival;
        self.turn += other.turn;
        self.collision += other.collision;
        self.near += other.near;
        self.progress += other.progress;
    }

    /// Every term multiplied by `k`.
    pub fn scaled(&self, k: f32) -> Terms {
        Terms {
            arrival: self.arrival * k,
            turn: self.turn * k,
            collision: self.collision * k,
            near: self.near * k,
            progress: self.progress * k,
        }
    }
}

/// What became of one robot in one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutcome {
    /// Its reward.
    pub reward: f32,
    /// The reward by term.
    pub terms: Terms,
    /// It reached a terminal state (arrived, or collided when collisions are terminal) and
    /// takes no more actions.
    pub done: bool,
    /// It arrived in this step.
    pub arrived: bool,
    /// It collided with a robot in this step.
    pub hit_robot: bool,
    /// It collided with an obstacle in this step.
    pub hit_obstacle: bool,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A step 4 m from the goal, with nothing in the way: only R_p is paid.
    fn step() -> Step {
        Step {
            turn: 0.0,
            goal_before: 4.05,
            goal_after: 4.0,
            path: 0.05,
            straight: 4.05,
            hit_robot: false,
            obstacle: None,
            steps_left: 10,
        }
    }

    #[test]
    fn each_term_is_paid_by_its_rule() {
        let (r, p) = (Reward::default(), Params::default());
        // R_p = 1 − d_g/d_m with d_m = 10 m.
        let o = r.pay(&p, 0.1, &step());
        assert!((o.terms.progress - 0.6).abs() < 1e-6 && o.reward == o.terms.total() && !o.done, "{o:?}");
        // A turn above 45° costs R_s; a surface within [r, 2r) costs R_c's near part.
        let o = r.pay(&p, 0.1, &Step { turn: 1.0, obstacle: Some(0.15), ..step() });
        assert_eq!((o.terms.turn, o.terms.near, o.terms.collision), (-5.0, -20.0, 0.0), "{o:?}");
        // Below r of a surface and of another robot: both collisions, and the robot is done.
        let o = r.pay(&p, 0.1, &Step { obstacle: Some(0.05), hit_robot: true, ..step() });
        assert_eq!(o.terms.collision, -200.0, "{o:?}");
        assert!(o.done && o.hit_obstacle && o.hit_robot && !o.arrived, "{o:?}");
        // Collisions that continue charge the same and end nothing.
        let go_on = Reward { collision: Collision::Continue, ..r };
        let o = go_on.pay(&p, 0.1, &Step { hit_robot: true, ..step() });
        assert!(o.terms.collision == -100.0 && !o.done, "{o:?}");
    }
}
