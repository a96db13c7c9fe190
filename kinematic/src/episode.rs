//! One episode: a scenario, a seed and a method, stepped until every robot has arrived or
//! the step limit, with the paper's metrics and ours.

use std::time::Instant;

use rpf_planner::{Command, FleetTick, Method, Vec2};

use crate::scenario::{Scenario, ScenarioError, ScenarioLayout};
use crate::world::KinematicWorld;

/// What an episode measured.
///
/// Travelling distance and smoothness follow the paper's equations (16) and (17), averaged
/// over robots as its figures are (see `docs/rpf.md`, "Metrics").
#[derive(Clone, Debug, PartialEq)]
pub struct Metrics {
    /// Every robot arrived and nothing collided.
    pub success: bool,
    /// Robots that arrived.
    pub arrived: usize,
    /// Robots in the episode.
    pub robots: usize,
    /// Robot–robot collisions (a pair coming closer than 2r counts once per contact).
    pub collisions_robot: usize,
    /// Robot–obstacle collisions (a robot coming closer than r to a surface counts once
    /// per contact).
    pub collisions_obstacle: usize,
    /// Least centre distance between two robots over the episode, m.
    pub min_separation: f64,
    /// Least distance of a robot to an obstacle surface over the episode, m (infinite
    /// without obstacles).
    pub min_clearance: f64,
    /// The paper's traveling distance l: Σ_t ‖v_i‖Δt, averaged over robots, m.
    pub travel_distance: f64,
    /// The paper's motion smoothness ξ: Σ_t ‖Δv_i‖/‖v_i‖ over a robot's T_i steps of
    /// motion, divided by T_i, averaged over robots (0 for straight lines).
    pub smoothness: f64,
    /// Time at which the last robot arrived, or the episode's length if some did not, s.
    pub makespan_s: f64,
    /// Mean wall time of planning one robot for one step, µs.
    pub step_us: f64,
    /// Steps taken.
    pub steps: usize,
}

/// An episode's metrics and, if asked for, every robot's path.
#[derive(Clone, Debug)]
pub struct Episode {
    /// The layout it started from.
    pub layout: ScenarioLayout,
    /// The measurements.
    pub metrics: Metrics,
    /// `paths[i]` is robot i's position at every step, start included (empty unless
    /// recording was asked for).
    pub paths: Vec<Vec<Vec2>>,
}

/// Runs `scenario` for `seed` with `method`; `record_paths` keeps every position.
pub fn run_episode(
    scenario: &Scenario,
    seed: u64,
    method: &mut dyn Method,
    record_paths: bool,
) -> Result<Episode, ScenarioError> {
    let layout = scenario.layout(seed)?;
    let mut world = KinematicWorld::new(&layout, scenario.dt);
    let n = world.robots.len();
    let r = world.params.safety_radius;
    let mut fleet = FleetTick::with_capacity(n);
    let mut commands: Vec<Command> = world.robots.iter().map(Command::hold).collect();
    let mut paths: Vec<Vec<Vec2>> =
        if record_paths { world.robots.iter().map(|r| vec![r.position]).collect() } else { Vec::new() };

    let mut tally = Tally::new(&world);
    tally.observe(&world, r);
    let mut plan_time = 0.0f64;
    let mut planned = 0usize;
    while world.step < scenario.max_steps && !world.all_arrived() {
        let t0 = Instant::now();
        fleet.tick(method, &world.params, &world.obstacles, &world.robots, &world.goals, &mut commands);
        plan_time += t0.elapsed().as_secs_f64();
        planned += n;
        tally.motion(&world, &commands);
        world.apply(&commands);
        tally.arrivals(&world);
        tally.observe(&world, r);
        if record_paths {
            for (p, robot) in paths.iter_mut().zip(&world.robots) {
                p.push(robot.position);
            }
        }
    }
    let metrics = tally.finish(&world, scenario, plan_time, planned);
    Ok(Episode { layout, metrics, paths })
}

/// Running sums of an episode.
struct Tally {
    /// The velocity each robot flew last; before the first step, the speed along the
    /// initial heading (robots start facing their goal), so ξ also charges the first turn.
    last: Vec<Vec2>,
    distance: Vec<f64>,
    turning: Vec<f64>,
    moving_steps: Vec<usize>,
    arrival_step: Vec<Option<usize>>,
    robot_contacts: Vec<bool>,
    obstacle_contacts: Vec<bool>,
    collisions_robot: usize,
    collisions_obstacle: usize,
    min_separation: f64,
    min_clearance: f64,
}

impl Tally {
    fn new(world: &KinematicWorld) -> Self {
        let n = world.robots.len();
        Tally {
            last: world.robots.iter().map(|r| r.direction() * world.params.speed).collect(),
            distance: vec![0.0; n],
            turning: vec![0.0; n],
            moving_steps: vec![0; n],
            arrival_step: world.arrived.iter().map(|a| a.then_some(0)).collect(),
            robot_contacts: vec![false; n * n],
            obstacle_contacts: vec![false; n],
            collisions_robot: 0,
            collisions_obstacle: 0,
            min_separation: f64::INFINITY,
            min_clearance: f64::INFINITY,
        }
    }

    /// Distance and turning of the step about to be flown with `commands`.
    fn motion(&mut self, world: &KinematicWorld, commands: &[Command]) {
        for (i, c) in commands.iter().enumerate() {
            if world.arrived[i] {
                continue;
            }
            let v = c.velocity;
            let speed = v.norm();
            self.distance[i] += speed * world.dt;
            self.moving_steps[i] += 1;
            let prev = self.last[i];
            // A robot that does not move (ORCA may stop one) has no direction to compare.
            if speed > 1e-9 && prev.norm() > 1e-9 {
                self.turning[i] += (v - prev).norm() / speed;
            }
            self.last[i] = v;
        }
    }

    /// Arrivals of the step just flown.
    fn arrivals(&mut self, world: &KinematicWorld) {
        for (a, arrived) in self.arrival_step.iter_mut().zip(&world.arrived) {
            if *arrived && a.is_none() {
                *a = Some(world.step);
            }
        }
    }

    /// Separations and contacts in the current snapshot.
    fn observe(&mut self, world: &KinematicWorld, r: f64) {
        let n = world.robots.len();
        for i in 0..n {
            let p = world.robots[i].position;
            for j in i + 1..n {
                let d = (world.robots[j].position - p).norm();
                self.min_separation = self.min_separation.min(d);
                let touching = d < 2.0 * r;
                let was = &mut self.robot_contacts[i * n + j];
                if touching && !*was {
                    self.collisions_robot += 1;
                }
                *was = touching;
            }
            if let Some(s) = world.obstacles.nearest(&p) {
                self.min_clearance = self.min_clearance.min(s.distance);
                let touching = s.distance < r;
                if touching && !self.obstacle_contacts[i] {
                    self.collisions_obstacle += 1;
                }
                self.obstacle_contacts[i] = touching;
            }
        }
    }

    fn finish(self, world: &KinematicWorld, scenario: &Scenario, plan_time: f64, planned: usize) -> Metrics {
        let n = world.robots.len().max(1) as f64;
        let arrived = self.arrival_step.iter().filter(|a| a.is_some()).count();
        let all = arrived == world.robots.len();
        let makespan_steps =
            if all { self.arrival_step.iter().flatten().copied().max().unwrap_or(0) } else { world.step };
        let smoothness = self
            .turning
            .iter()
            .zip(&self.moving_steps)
            .map(|(t, s)| if *s > 0 { t / *s as f64 } else { 0.0 })
            .sum::<f64>()
            / n;
        Metrics {
            success: all && self.collisions_robot == 0 && self.collisions_obstacle == 0,
            arrived,
            robots: world.robots.len(),
            collisions_robot: self.collisions_robot,
            collisions_obstacle: self.collisions_obstacle,
            min_separation: self.min_separation,
            min_clearance: self.min_clearance,
            travel_distance: self.distance.iter().sum::<f64>() / n,
            smoothness,
            makespan_s: makespan_steps as f64 * scenario.dt,
            step_us: if planned > 0 { plan_time * 1e6 / planned as f64 } else { 0.0 },
            steps: world.step,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rpf_planner::{Apf, Orca};

    fn scenario(text: &str) -> Scenario {
        Scenario::from_toml(text, "test").unwrap()
    }

    #[test]
    fn a_lone_robot_flies_straight_and_arrives() {
        let s = scenario(
            "name = \"one\"\n[robots]\nlayout = \"list\"\nrobots = [{ start = [0.0, 0.0], goal = [3.0, 4.0] }]\n",
        );
        let e = run_episode(&s, 0, &mut Apf::default(), true).unwrap();
        let m = &e.metrics;
        assert!(m.success && m.arrived == 1);
        // 5 m at 0.05 m per step: within r = 0.1 after 98 steps (4.9 m; 0.1 m is left,
        // which rounding puts just below r).
        assert_eq!(m.steps, 98);
        assert!((m.makespan_s - 9.8).abs() < 1e-9);
        assert!((m.travel_distance - 4.9).abs() < 1e-9, "{m:?}");
        assert!(m.smoothness < 1e-12);
        assert_eq!(e.paths[0].len(), 99);
        assert!(m.min_separation.is_infinite() && m.min_clearance.is_infinite());
    }

    #[test]
    fn smoothness_is_the_papers_sum_of_relative_velocity_changes() {
        // Fly +x until x = 1, then +y: two turns, 45° at the start (the robot starts facing
        // its goal at (1, 1)) and 90° at the corner. ‖Δv‖/‖v‖ = 2 sin(θ/2) for a turn θ
        // at constant speed, so ξ·T = 2 sin(π/8) + 2 sin(π/4).
        struct Corner;
        impl Method for Corner {
            fn plan(&mut self, params: &rpf_planner::Params, s: &rpf_planner::Situation<'_>) -> Command {
                let dir = if s.me.position.x < 0.999 { Vec2::x() } else { Vec2::y() };
                Command::along(params, &s.me, &dir, Default::default())
            }
        }
        let s = scenario(
            "name = \"corner\"\n[robots]\nlayout = \"list\"\nrobots = [{ start = [0.0, 0.0], goal = [1.0, 1.0] }]\n",
        );
        let m = run_episode(&s, 0, &mut Corner, false).unwrap().metrics;
        assert!(m.success);
        let expected = 2.0 * (std::f64::consts::PI / 8.0).sin() + 2.0 * (std::f64::consts::PI / 4.0).sin();
        assert!((m.smoothness * m.steps as f64 - expected).abs() < 1e-9, "{m:?}");
        assert!((m.travel_distance - 0.05 * m.steps as f64).abs() < 1e-9);
    }

    #[test]
    fn episodes_are_deterministic_per_seed() {
        let s = Scenario::load("arena-dense-6").unwrap();
        for seed in [0, 7] {
            let a = run_episode(&s, seed, &mut Orca::default(), true).unwrap();
            let b = run_episode(&s, seed, &mut Orca::default(), true).unwrap();
            assert_eq!(a.paths, b.paths);
            let (mut ma, mut mb) = (a.metrics, b.metrics);
            // Only the planner's wall time may differ.
            ma.step_us = 0.0;
            mb.step_us = 0.0;
            assert_eq!(ma, mb);
        }
        let c = run_episode(&s, 1, &mut Apf::default(), true).unwrap();
        let d = run_episode(&s, 2, &mut Apf::default(), true).unwrap();
        assert_ne!(c.paths, d.paths);
    }

    #[test]
    fn collisions_count_contacts_once() {
        // Two robots crossing the same point at the same time with a planner that ignores
        // others: they touch once, for several steps.
        struct Blind;
        impl Method for Blind {
            fn plan(&mut self, params: &rpf_planner::Params, s: &rpf_planner::Situation<'_>) -> Command {
                let d = s.goal - s.me.position;
                Command::along(params, &s.me, &d, Default::default())
            }
        }
        let s = scenario(
            "name = \"cross\"\n[robots]\nlayout = \"list\"\nrobots = [{ start = [-2.0, 0.0], goal = [2.0, 0.0] }, { start = [0.0, -2.0], goal = [0.0, 2.0] }]\n[[obstacles]]\nshape = \"circle\"\ncenter = [0.0, 5.0]\nradius = 1.0\n",
        );
        let m = run_episode(&s, 0, &mut Blind, false).unwrap().metrics;
        assert_eq!(m.collisions_robot, 1);
        assert_eq!(m.collisions_obstacle, 0);
        assert!(!m.success && m.arrived == 2);
        assert!(m.min_separation < 0.2);
        // ORCA on the same crossing: no contact.
        let m = run_episode(&s, 0, &mut Orca::default(), false).unwrap().metrics;
        assert_eq!(m.collisions_robot, 0, "{m:?}");
    }
}
