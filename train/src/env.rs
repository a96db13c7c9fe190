//! The paper's training environment: the kinematic world, the robots' observations and
//! what the critic sees; each step is paid by rpf-kinematic's reward (the paper's section
//! "Optimization by PPO"), the rule `rpf eval` scores flown paths by.

use std::f64::consts::PI;

use rpf_kinematic::reward::{Reward, Step, StepOutcome};
use rpf_kinematic::{KinematicWorld, ScenarioLayout};
use rpf_planner::geometry::{azimuth, wrap_angle};
use rpf_planner::method::{rpf_command, turn_command};
use rpf_planner::observation::MAX_NEIGHBOURS;
use rpf_planner::{Command, Observation, Params, PolicyKind, RobotState, Situation, Surface, Vec2};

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

/// N robots learning together. A robot leaves the episode when it arrives or collides:
/// it stops where it is and stays there as a body the others sense and can hit.
pub struct TrainEnv {
    world: KinematicWorld,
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
    pub fn new(layout: &ScenarioLayout, dt: f64, kind: PolicyKind, reward: Reward, horizon: usize) -> Self {
        let world = KinematicWorld::new(layout, dt);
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
    pub fn step(&mut self, commands: &[Option<Command>]) -> Vec<Option<StepOutcome>> {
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
    use rpf_kinematic::reward::{AfterArrival, Collision, ProgressTerm, Terms, path_return};
    use rpf_planner::{Obstacle, Obstacles};

    /// A layout of single robots from start and goal points, for hand-computed rewards.
    pub(crate) fn layout(
        starts: &[(f64, f64)],
        goals: &[(f64, f64)],
        obstacles: Obstacles,
    ) -> ScenarioLayout {
        ScenarioLayout {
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
        let reward = Reward { progress: ProgressTerm::Potential, ..Reward::default() };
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

    /// Flies `layout` in the training environment with constant RPF gains, recording the
    /// paths and the discounted return the environment paid.
    fn fly(layout: &ScenarioLayout, reward: Reward, horizon: usize) -> (Vec<Vec<Vec2>>, f64, Terms) {
        let mut env = TrainEnv::new(layout, 0.1, PolicyKind::Gains, reward, horizon);
        let n = env.len();
        let mut paths: Vec<Vec<Vec2>> = layout.starts.iter().map(|s| vec![*s]).collect();
        let (mut ret, mut terms, mut weight) = (0.0f64, Terms::default(), vec![1.0f64; n]);
        for _ in 0..horizon {
            let mut commands: Vec<Option<Command>> = vec![None; n];
            for (i, c) in commands.iter_mut().enumerate() {
                if env.is_active(i) {
                    let (_, nearest) = env.observe(i);
                    *c = Some(env.command(i, nearest.as_ref(), &[0.05, 1.5]));
                }
            }
            let out = env.step(&commands);
            for (i, o) in out.iter().enumerate() {
                if let Some(o) = o {
                    ret += weight[i] * f64::from(o.reward);
                    terms.add(&o.terms.scaled(weight[i] as f32));
                    weight[i] *= f64::from(reward.gamma);
                }
                paths[i].push(env.position(i));
            }
            if env.finished() {
                break;
            }
        }
        (paths, ret / n as f64, terms.scaled(1.0 / n as f32))
    }

    #[test]
    fn flown_paths_score_what_training_paid_for_them() {
        // Four robots swapping through one another around a post: turns, near misses of
        // the post, arrivals; and a horizon too short for the four to arrive.
        // Robot 4 starts grazing a second post; robots 5 and 6 start side by side, in contact: a
        // terminal collision in step 1.
        let posts = Obstacles::new(vec![
            Obstacle::Circle { center: Vec2::new(0.1, 0.1), radius: 0.2 },
            Obstacle::Circle { center: Vec2::new(0.0, -3.5), radius: 0.2 },
        ]);
        let l = layout(
            &[(-2.0, 0.0), (2.0, 0.0), (0.0, -2.0), (0.0, 2.0), (-0.1, -3.16), (3.0, 3.0), (3.0, 3.05)],
            &[(2.0, 0.0), (-2.0, 0.0), (0.0, 2.0), (0.0, -2.0), (2.0, -3.16), (5.0, 3.0), (5.0, 3.05)],
            posts,
        );
        for horizon in [1000, 60] {
            let (paths, paid, terms) = fly(&l, Reward::default(), horizon);
            let scored = path_return(&l, &paths, &Reward::default(), 0.1, horizon);
            assert!((scored.discounted - paid).abs() < 1e-3 * paid.abs().max(1.0), "{scored:?} vs {paid}");
            for (a, b) in [
                (scored.terms.arrival, terms.arrival),
                (scored.terms.turn, terms.turn),
                (scored.terms.near, terms.near),
                (scored.terms.collision, terms.collision),
                (scored.terms.progress, terms.progress),
            ] {
                assert!((a - b).abs() < 1e-2 * b.abs().max(1.0), "{scored:?} vs {terms:?}");
            }
            if horizon == 1000 {
                let every = [terms.arrival > 0.0, terms.turn < 0.0, terms.near < 0.0, terms.collision < 0.0];
                assert!(every.iter().all(|t| *t), "the swap exercises every term: {terms:?}");
            }
        }
    }
}
