//! Proof that the RPF, APF and PPO ticks allocate nothing once warm.
//!
//! The counting global allocator of `rpf_testkit::alloc` wraps the system one and counts,
//! per thread, every allocation and reallocation. Counting per thread keeps the proof exact
//! while the test harness runs other tests (which allocate freely) on other threads.

use std::f64::consts::TAU;
use std::sync::Arc;

use rpf_planner::{
    Apf, Command, Correlated, FastPolicy, FleetTick, Method, Obstacle, Obstacles, Orca, Params, PolicyKind,
    PolicyWeights, Ppo, RobotState, Rpf, RpfOptions, RpfPaper, Sampling, ShieldOptions, Shielded, Situation,
    Vec2, plan,
};
use rpf_testkit::alloc::{Counting, allocations_in};

#[global_allocator]
static GLOBAL: Counting = Counting;

const ROBOTS: usize = 10;
const TICKS: usize = 1000;
const DT: f64 = 0.1;

struct Scene {
    params: Params,
    obstacles: Obstacles,
    robots: Vec<RobotState>,
    goals: Vec<Vec2>,
}

/// Ten robots on a circle of radius 6 m, each bound for its antipode, through two
/// cylinders (one at the centre, so every robot meets it) inside a 20 m × 20 m border.
fn scene() -> Scene {
    let start = |k: usize| {
        let a = TAU * k as f64 / ROBOTS as f64;
        Vec2::new(6.0 * a.cos(), 6.0 * a.sin())
    };
    let goals: Vec<Vec2> = (0..ROBOTS).map(|k| -start(k)).collect();
    let robots = (0..ROBOTS).map(|k| RobotState::facing(start(k), goals[k])).collect();
    let obstacles = Obstacles::new(vec![
        Obstacle::Circle { center: Vec2::new(0.0, 0.0), radius: 1.0 },
        Obstacle::Circle { center: Vec2::new(2.5, -1.5), radius: 0.5 },
        Obstacle::Border { min: Vec2::new(-10.0, -10.0), max: Vec2::new(10.0, 10.0) },
    ]);
    Scene { params: Params::default(), obstacles, robots, goals }
}

/// Moves every robot along its command for one step; returns the distance flown.
fn integrate(robots: &mut [RobotState], out: &[Command]) -> f64 {
    let mut flown = 0.0;
    for (r, c) in robots.iter_mut().zip(out) {
        r.position += c.velocity * DT;
        r.velocity = c.velocity;
        r.heading = c.heading;
        flown += c.velocity.norm() * DT;
    }
    flown
}

/// Allocations over [`TICKS`] fleet ticks after one warm-up tick, and the distance flown.
fn fleet_allocations(method: &mut impl Method) -> (usize, f64) {
    let Scene { params, obstacles, mut robots, goals } = scene();
    let mut out = vec![Command::hold(&robots[0]); ROBOTS];
    let mut fleet = FleetTick::with_capacity(ROBOTS);
    fleet.tick(method, &params, &obstacles, &robots, &goals, &mut out);
    integrate(&mut robots, &out);
    allocations_in(|| {
        let mut flown = 0.0;
        for _ in 0..TICKS {
            fleet.tick(method, &params, &obstacles, &robots, &goals, &mut out);
            flown += integrate(&mut robots, &out);
        }
        flown
    })
}

fn policy(kind: PolicyKind) -> Arc<FastPolicy> {
    Arc::new(FastPolicy::new(&PolicyWeights::random(kind, 17)))
}

#[test]
fn the_counter_sees_allocations_on_this_thread() {
    let (n, v) = allocations_in(|| vec![1u8; 100]);
    assert_eq!(n, 1);
    assert_eq!(v.len(), 100);
    // Building a policy boxes its two hidden layers.
    let (n, _) = allocations_in(|| FastPolicy::new(&PolicyWeights::random(PolicyKind::Gains, 0)));
    assert!(n >= 2, "{n}");
}

/// ORCA (a baseline) allocates inside `dodgy_2d` every tick: the same harness sees it, so
/// the zeros below are not an artefact of the measurement.
#[test]
fn orca_fleet_ticks_do_allocate() {
    let (n, _) = fleet_allocations(&mut Orca::default());
    assert!(n >= TICKS, "{n} allocations in {TICKS} ORCA ticks");
}

#[test]
fn rpf_paper_fleet_ticks_allocate_nothing() {
    let mut rpf = RpfPaper::new(policy(PolicyKind::Gains)).unwrap();
    let (n, flown) = fleet_allocations(&mut rpf);
    assert_eq!(n, 0, "{n} allocations in {TICKS} RPF ticks of {ROBOTS} robots");
    assert!(flown > 10.0, "the robots hardly moved: {flown} m");
}

#[test]
fn sampled_rpf_fleet_ticks_allocate_nothing() {
    let c = Correlated::new(Some([-1.5, -1.5]), Correlated::DEFAULT_CORRELATION_S, 0.1, 0).unwrap();
    let mut rpf = RpfPaper::with_sampling(policy(PolicyKind::Gains), Sampling::Correlated(c)).unwrap();
    rpf.reserve(ROBOTS);
    let (n, flown) = fleet_allocations(&mut rpf);
    assert_eq!(n, 0, "{n} allocations in {TICKS} sampled RPF ticks of {ROBOTS} robots");
    assert!(flown > 10.0, "the robots hardly moved: {flown} m");
}

/// The product planner: sampled gains, goal relief, unsticking and the safety layer.
#[test]
fn product_rpf_fleet_ticks_allocate_nothing() {
    let c = Correlated::new(Some([-1.5, -1.5]), Correlated::DEFAULT_CORRELATION_S, 0.1, 0).unwrap();
    let paper = RpfPaper::with_sampling(policy(PolicyKind::Gains), Sampling::Correlated(c)).unwrap();
    let mut rpf = Rpf::new(paper, RpfOptions::default().with_step(DT)).unwrap();
    rpf.reserve(ROBOTS);
    let (n, flown) = fleet_allocations(&mut rpf);
    assert_eq!(n, 0, "{n} allocations in {TICKS} product RPF ticks of {ROBOTS} robots");
    assert!(flown > 10.0, "the robots hardly moved: {flown} m");
}

#[test]
fn shielded_apf_fleet_ticks_allocate_nothing() {
    let mut apf = Shielded::new(Apf::default(), ShieldOptions::default().with_step(DT)).unwrap();
    let (n, flown) = fleet_allocations(&mut apf);
    assert_eq!(n, 0, "{n} allocations in {TICKS} shielded APF ticks of {ROBOTS} robots");
    assert!(flown > 10.0, "the robots hardly moved: {flown} m");
}

#[test]
fn apf_fleet_ticks_allocate_nothing() {
    let (n, flown) = fleet_allocations(&mut Apf::default());
    assert_eq!(n, 0, "{n} allocations in {TICKS} APF ticks of {ROBOTS} robots");
    assert!(flown > 10.0, "the robots hardly moved: {flown} m");
}

#[test]
fn ppo_fleet_ticks_allocate_nothing() {
    let mut ppo = Ppo::new(policy(PolicyKind::Turn)).unwrap();
    let (n, flown) = fleet_allocations(&mut ppo);
    assert_eq!(n, 0, "{n} allocations in {TICKS} PPO ticks of {ROBOTS} robots");
    assert!(flown > 10.0, "the robots hardly moved: {flown} m");
}

#[test]
fn a_single_rpf_drone_step_allocates_nothing() {
    let Scene { params, obstacles, robots, goals } = scene();
    let mut rpf = RpfPaper::new(policy(PolicyKind::Gains)).unwrap();
    let s =
        Situation { robot: 0, me: robots[0], goal: goals[0], obstacles: &obstacles, others: &robots[1..] };
    let (n, c) = allocations_in(|| plan(&mut rpf, &params, &s));
    assert_eq!(n, 0, "{n} allocations in one drone step");
    assert!(c.info.gains.is_some() && !c.info.arrived);
    assert!((c.velocity.norm() - params.speed).abs() < 1e-12);
}

/// Every leg searches a way (a new goal each time, always behind the central cylinder, so
/// the search runs in full): searches made after the first allocate nothing either.
#[test]
fn guidance_searches_allocate_nothing() {
    let Scene { params, obstacles, robots, .. } = scene();
    let paper = RpfPaper::new(policy(PolicyKind::Gains)).unwrap();
    let mut rpf = Rpf::new(paper, RpfOptions::default().with_step(DT)).unwrap();
    rpf.reserve(1);
    let me = robots[0];
    let goal = |k: usize| -me.position + Vec2::new(0.0, 0.01 * k as f64);
    let situation = |k: usize| Situation { robot: 0, me, goal: goal(k), obstacles: &obstacles, others: &[] };
    plan(&mut rpf, &params, &situation(0));
    let (allocations, searches) = allocations_in(|| {
        for k in 1..200 {
            plan(&mut rpf, &params, &situation(k));
        }
        rpf.guidance().searches(0)
    });
    assert_eq!(searches, 200, "one search per leg");
    assert!(rpf.guidance().way(0).len() >= 2, "the goal is behind the cylinder: {:?}", rpf.guidance().way(0));
    assert_eq!(allocations, 0);
}
