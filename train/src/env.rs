//! The paper's training environment: the simulated world, the robots' observations and
//! the reward of the section "Optimization by PPO".

use std::f64::consts::PI;

use rpf_planner::geometry::{azimuth, wrap_angle};
use rpf_planner::method::{rpf_command, turn_command};
use rpf_planner::observation::MAX_NEIGHBOURS;
use rpf_planner::{Command, Observation, Params, PolicyKind, RobotState, Situation, Surface, Vec2};
use rpf_sim::{Layout, World};

/// How the dense goal term R_p is paid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum Progress {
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
    /// per step with [`Progress::Paper`]). It takes no more actions, so what it would earn is
    /// paid at arrival, discounted: `Σ_{k=1..n} γ^k R_p(d_g)` for the `n` steps left. Without
    /// this a robot that arrives forfeits the R_p it would earn hovering next to its goal,
    /// and hovering becomes the better policy (docs/training.md).
    #[default]
    Stay,
    /// It leaves the episode and earns nothing more.
    Leave,
}

/// What the critic sees. The actor always sees the paper's observation: neighbours within
/// d_r only. The critic only steers learning and never flies, so it may see more.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum CriticView {
    /// The actor's observation.
    #[default]
    Local,
    /// The actor's `o_loc` and every other robot of the arena, nearest first (at most
    /// [`MAX_NEIGHBOURS`]), however far: a value that sees who is coming before the robot
    /// senses them (a centralised critic, docs/training.md finding 17).
    Global,
}

/// Reward constants of the paper.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reward {
    /// What a collision does.
    pub collision: Collision,
    /// What an arrived robot earns afterwards.
    pub after_arrival: AfterArrival,
    /// How R_p is paid.
    pub progress: Progress,
    /// γ, for [`Progress::Potential`].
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
            progress: Progress::Paper,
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
/// ([`crate::score`]) pay by the same rule.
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
    pub fn pay(&self, p: &Params, dt: f64, s: &Step) -> Outcome {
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
            Progress::Paper if to < p.goal_range => 1.0 - to / p.goal_range,
            Progress::Paper => 0.0,
            Progress::Potential => {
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
        Outcome { reward: t.total(), terms: t, done, arrived, hit_robot: s.hit_robot, hit_obstacle }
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
pub struct Outcome {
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

/// N robots learning together. A robot leaves the episode when it arrives or collides:
/// it stops where it is and stays there as a body the others sense and can hit.
pub struct TrainEnv {
    world: World,
    kind: PolicyKind,
    reward: Reward,
    /// Steps the episode lasts, for what an arrived robot earns until its end.
    horizon: usize,
    /// Steps taken so far.
    t: usize,
    active: Vec<bool>,
    path: Vec<f64>,
    straight: Vec<f64>,
    scratch: Vec<RobotState>,
}

impl TrainEnv {
    /// An episode of `horizon` steps starting from `layout`.
    pub fn new(layout: &Layout, dt: f64, kind: PolicyKind, reward: Reward, horizon: usize) -> Self {
        let world = World::new(layout, dt);
        let n = world.robots.len();
        TrainEnv {
            active: world.arrived.iter().map(|a| !a).collect(),
            straight: layout.starts.iter().zip(&layout.goals).map(|(s, g)| (g - s).norm()).collect(),
            path: vec![0.0; n],
            scratch: Vec::with_capacity(n),
            world,
            kind,
            reward,
            horizon,
            t: 0,
        }
    }

    /// Number of robots.
    pub fn len(&self) -> usize {
        self.world.robots.len()
    }

    /// Whether the episode has no robot.
    pub fn is_empty(&self) -> bool {
        self.world.robots.is_empty()
    }

    /// Whether robot `i` still acts.
    pub fn is_active(&self, i: usize) -> bool {
        self.active[i]
    }

    /// Whether no robot acts any more.
    pub fn finished(&self) -> bool {
        !self.active.iter().any(|a| *a)
    }

    /// Where robot `i` is.
    pub fn position(&self, i: usize) -> Vec2 {
        self.world.robots[i].position
    }

    /// The planner constants.
    pub fn params(&self) -> &Params {
        &self.world.params
    }

    /// Robot `i`'s observation and nearest obstacle surface.
    pub fn observe(&mut self, i: usize) -> (Observation, Option<Surface>) {
        let p = self.world.params;
        let s = self.situation(i);
        let nearest = s.obstacles.nearest(&s.me.position);
        (Observation::new(&p, &s, nearest.as_ref()), nearest)
    }

    /// The other active robots within d_r of robot `i`: the ones it senses.
    pub fn sensed(&self, i: usize) -> Vec<usize> {
        let (dr, me) = (self.world.params.detection_range, self.world.robots[i].position);
        (0..self.len())
            .filter(|&j| j != i && self.active[j] && (self.world.robots[j].position - me).norm() < dr)
            .collect()
    }

    /// What the critic sees of robot `i` under `view`, given what its actor sees.
    pub fn critic_observation(&self, i: usize, view: CriticView, actor: Observation) -> Observation {
        let mut obs = actor;
        if view == CriticView::Global {
            let dr = self.world.params.detection_range;
            let me = self.world.robots[i];
            let mut others: Vec<(f64, &RobotState)> = (self.world.robots.iter().enumerate())
                .filter(|(j, _)| *j != i)
                .map(|(_, r)| ((r.position - me.position).norm(), r))
                .collect();
            others.sort_by(|a, b| a.0.total_cmp(&b.0));
            obs.neighbours.clear();
            for (d, o) in others.into_iter().take(MAX_NEIGHBOURS) {
                let w = [
                    (d / dr) as f32,
                    (azimuth(&me.position, me.heading, &o.position) / PI) as f32,
                    (wrap_angle(o.heading - me.heading) / PI) as f32,
                ];
                // Cannot fail: at most MAX_NEIGHBOURS are taken.
                let _ = obs.neighbours.push(w);
            }
        }
        obs
    }

    /// What robot `i` plans from: every other robot is a candidate neighbour.
    fn situation(&mut self, i: usize) -> Situation<'_> {
        self.scratch.clear();
        let robots = &self.world.robots;
        self.scratch.extend(robots.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, r)| *r));
        Situation {
            robot: i,
            me: robots[i],
            goal: self.world.goals[i],
            obstacles: &self.world.obstacles,
            others: &self.scratch,
        }
    }

    /// Robot `i`'s command for the bounded action `action` (η, λ or a).
    pub fn command(&mut self, i: usize, nearest: Option<&Surface>, action: &[f32; 2]) -> Command {
        let (kind, p) = (self.kind, self.world.params);
        let s = self.situation(i);
        let p = &p;
        match kind {
            PolicyKind::Gains => rpf_command(p, &s, nearest, f64::from(action[0]), f64::from(action[1])),
            PolicyKind::Turn => turn_command(p, &s, f64::from(action[0])),
        }
    }

    /// Moves every active robot by its command (robots without one, and inactive robots,
    /// hold still) and returns each robot's outcome; inactive robots get `None`.
    pub fn step(&mut self, commands: &[Option<Command>]) -> Vec<Option<Outcome>> {
        let n = self.len();
        let headings: Vec<f64> = self.world.robots.iter().map(|r| r.heading).collect();
        let before: Vec<f64> =
            self.world.robots.iter().zip(&self.world.goals).map(|(r, g)| (g - r.position).norm()).collect();
        let held: Vec<Command> = commands
            .iter()
            .zip(&self.world.robots)
            .zip(&self.active)
            .map(|((c, r), a)| match c {
                Some(c) if *a => *c,
                _ => Command::hold(r),
            })
            .collect();
        self.world.apply(&held);
        self.t += 1;
        let left = self.horizon.saturating_sub(self.t);
        let p = self.world.params;
        let mut out = vec![None; n];
        for i in (0..n).filter(|i| self.active[*i]) {
            let r = self.world.robots[i];
            self.path[i] += held[i].velocity.norm() * self.world.dt;
            let step = Step {
                turn: wrap_angle(r.heading - headings[i]).abs(),
                goal_before: before[i],
                goal_after: (self.world.goals[i] - r.position).norm(),
                path: self.path[i],
                straight: self.straight[i],
                hit_robot: self
                    .world
                    .robots
                    .iter()
                    .enumerate()
                    .any(|(j, q)| j != i && (q.position - r.position).norm() < 2.0 * p.safety_radius),
                obstacle: self.world.obstacles.nearest(&r.position).map(|s| s.distance),
                steps_left: left,
            };
            out[i] = Some(self.reward.pay(&p, self.world.dt, &step));
        }
        for (i, o) in out.iter().enumerate() {
            if o.is_some_and(|o| o.done) {
                self.active[i] = false;
                // A robot out of the episode stays where it is; the world only freezes
                // arrived robots, so freeze the collided ones here.
                self.world.arrived[i] = true;
                self.world.robots[i].velocity = Vec2::zeros();
            }
        }
        out
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use rpf_planner::Obstacles;

    /// A layout of single robots from start and goal points, for hand-computed rewards.
    pub(crate) fn layout(starts: &[(f64, f64)], goals: &[(f64, f64)], obstacles: Obstacles) -> Layout {
        Layout {
            params: Params::default(),
            starts: starts.iter().map(|p| Vec2::new(p.0, p.1)).collect(),
            goals: goals.iter().map(|p| Vec2::new(p.0, p.1)).collect(),
            obstacles,
            arena: None,
        }
    }

    fn go(env: &TrainEnv, i: usize, dir: Vec2) -> Command {
        let me = env.world.robots[i];
        Command::along(env.params(), &me, &dir, Default::default())
    }

    #[test]
    fn the_global_critic_sees_robots_beyond_the_sensing_range() {
        // Robot 1 is 3 m ahead-right of robot 0 (within d_r = 6 m), robot 2 10 m to its left.
        let l = layout(
            &[(0.0, 0.0), (3.0, 0.0), (0.0, 10.0)],
            &[(1.0, 0.0), (3.0, 5.0), (5.0, 10.0)],
            Obstacles::none(),
        );
        let mut env = TrainEnv::new(&l, 0.1, PolicyKind::Gains, Reward::default(), 1000);
        let (actor, _) = env.observe(0);
        assert_eq!(env.critic_observation(0, CriticView::Local, actor.clone()), actor);
        assert_eq!(actor.neighbours.len(), 1);
        assert_eq!(env.sensed(0), vec![1], "what team credit counts as sensed");
        let global = env.critic_observation(0, CriticView::Global, actor.clone());
        assert_eq!(global.local, actor.local);
        assert_eq!(global.neighbours.len(), 2);
        assert_eq!(global.neighbours[0], actor.neighbours[0], "the nearest first, scaled as the actor's");
        let far = global.neighbours[1];
        assert!((far[0] - 10.0 / 6.0).abs() < 1e-6, "{far:?}: distance over d_r, beyond 1");
        assert!((far[1] - 0.5).abs() < 1e-6, "{far:?}: to the left, a quarter turn");
        assert!(far[2].abs() < 1e-6, "{far:?}: flying the same way");
    }

    #[test]
    fn dense_reward_and_arrival_bonus() {
        let l = layout(&[(0.0, 0.0)], &[(0.12, 0.0)], Obstacles::none());
        let leave = Reward { after_arrival: AfterArrival::Leave, ..Reward::default() };
        let mut env = TrainEnv::new(&l, 0.1, PolicyKind::Gains, leave, 1000);
        // One step of 0.05 m: d_g = 0.07 < r: arrived with d_a = 0.05, d_s = 0.12.
        let o = env.step(&[Some(go(&env, 0, Vec2::x()))])[0].unwrap();
        let expected = 300.0 - 100.0 * (0.05 / 0.12) + (1.0 - 0.07 / 10.0);
        assert!((o.reward - expected as f32).abs() < 1e-4, "{o:?} vs {expected}");
        assert!(o.done && o.arrived && env.finished());
        assert_eq!(o.terms.total(), o.reward);
        assert!((o.terms.arrival - (300.0 - 100.0 * (0.05 / 0.12)) as f32).abs() < 1e-4, "{o:?}");

        let l = layout(&[(0.0, 0.0)], &[(4.0, 0.0)], Obstacles::none());
        let mut env = TrainEnv::new(&l, 0.1, PolicyKind::Gains, Reward::default(), 1000);
        let o = env.step(&[Some(go(&env, 0, Vec2::x()))])[0].unwrap();
        assert!((o.reward - (1.0 - 3.95 / 10.0)).abs() < 1e-5 && !o.done, "{o:?}");
        // Beyond d_m the dense term is zero; a sharp turn costs 5.
        let l = layout(&[(0.0, 0.0)], &[(20.0, 0.0)], Obstacles::none());
        let mut env = TrainEnv::new(&l, 0.1, PolicyKind::Gains, Reward::default(), 1000);
        let o = env.step(&[Some(go(&env, 0, Vec2::y()))])[0].unwrap();
        assert_eq!(o.reward, -5.0);
    }

    #[test]
    fn an_arrived_robot_is_paid_what_it_earns_on_its_goal() {
        // The same one-step arrival as above, in an episode of 11 steps: 10 steps left,
        // each worth R_p = 1 − 0.07/10, discounted by γ^1 … γ^10.
        let l = layout(&[(0.0, 0.0)], &[(0.12, 0.0)], Obstacles::none());
        let mut env = TrainEnv::new(&l, 0.1, PolicyKind::Gains, Reward::default(), 11);
        let o = env.step(&[Some(go(&env, 0, Vec2::x()))])[0].unwrap();
        let r_p = 1.0 - 0.07 / 10.0;
        let stay: f64 = (1..=10).map(|k| 0.999f64.powi(k) * r_p).sum();
        let expected = 300.0 - 100.0 * (0.05 / 0.12) + r_p + stay;
        assert!((o.reward - expected as f32).abs() < 1e-3, "{o:?} vs {expected}");
        assert!((o.terms.progress - (r_p + stay) as f32).abs() < 1e-3, "{o:?}");
        assert!(o.done && o.arrived && env.finished());

        // Arriving in the last step leaves nothing to earn.
        let mut env = TrainEnv::new(&l, 0.1, PolicyKind::Gains, Reward::default(), 1);
        let o = env.step(&[Some(go(&env, 0, Vec2::x()))])[0].unwrap();
        assert!((o.terms.progress - r_p as f32).abs() < 1e-5, "{o:?}");
    }

    #[test]
    fn continuing_collisions_charge_every_contact_step() {
        let reward = Reward { collision: Collision::Continue, ..Reward::default() };
        // Two robots flying side by side 0.15 m apart: in contact at every step.
        let l = layout(&[(0.0, 0.0), (0.0, 0.15)], &[(5.0, 0.0), (5.0, 0.15)], Obstacles::none());
        let mut env = TrainEnv::new(&l, 0.1, PolicyKind::Gains, reward, 1000);
        for _ in 0..3 {
            let c = [Some(go(&env, 0, Vec2::x())), Some(go(&env, 1, Vec2::x()))];
            for o in env.step(&c).into_iter().map(|o| o.unwrap()) {
                assert!(o.hit_robot && !o.done && o.reward < -99.0, "{o:?}");
            }
        }
        assert!(!env.finished());
    }

    #[test]
    fn potential_shaping_pays_progress_not_hovering() {
        let reward = Reward { progress: Progress::Potential, ..Reward::default() };
        let l = layout(&[(0.0, 0.0)], &[(4.0, 0.0)], Obstacles::none());
        let mut env = TrainEnv::new(&l, 0.1, PolicyKind::Gains, reward, 1000);
        // Φ = (10 − d_g)/0.05: 120 at d_g = 4, 121 at 3.95; R_p = 0.999·121 − 120.
        let o = env.step(&[Some(go(&env, 0, Vec2::x()))])[0].unwrap();
        assert!((o.reward - (0.999 * 121.0 - 120.0)).abs() < 1e-3, "{o:?}");
        // Flying away costs about as much.
        let o = env.step(&[Some(go(&env, 0, -Vec2::x()))])[0].unwrap();
        assert!((o.reward - (0.999 * 120.0 - 121.0 - 5.0)).abs() < 1e-3, "{o:?}");
    }

    #[test]
    fn collisions_end_a_robot_with_a_penalty() {
        let l = layout(&[(0.0, 0.0), (0.25, 0.0)], &[(5.0, 0.0), (-5.0, 0.0)], Obstacles::none());
        let mut env = TrainEnv::new(&l, 0.1, PolicyKind::Gains, Reward::default(), 1000);
        // Head-on at 0.05 m each: 0.25 → 0.15 < 0.2.
        let c = [Some(go(&env, 0, Vec2::x())), Some(go(&env, 1, -Vec2::x()))];
        let out = env.step(&c);
        // Robot 0 is at 0.05, 4.95 m from its goal; robot 1 at 0.2, 5.2 m from its goal.
        for (o, d_g) in out.iter().map(|o| o.unwrap()).zip([4.95f32, 5.2]) {
            assert!(o.hit_robot && o.done);
            assert!((o.reward - (-100.0 + 1.0 - d_g / 10.0)).abs() < 1e-4, "{o:?}");
        }
        assert!(env.finished());

        let wall =
            Obstacles::new(vec![rpf_planner::Obstacle::Circle { center: Vec2::new(0.5, 0.0), radius: 0.32 }]);
        let l = layout(&[(0.0, 0.0)], &[(5.0, 0.0)], wall);
        let mut env = TrainEnv::new(&l, 0.1, PolicyKind::Gains, Reward::default(), 1000);
        // d_o = 0.18 − 0.05 = 0.13: within 2r, not r: −20 and still flying.
        let o = env.step(&[Some(go(&env, 0, Vec2::x()))])[0].unwrap();
        assert!(!o.done && (o.reward - (-20.0 + 1.0 - 4.95 / 10.0)).abs() < 1e-4, "{o:?}");
        // Next step d_o = 0.08 < r: a collision.
        let o = env.step(&[Some(go(&env, 0, Vec2::x()))])[0].unwrap();
        assert!(o.hit_obstacle && o.done);
    }
}
