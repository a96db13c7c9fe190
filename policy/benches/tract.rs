//! The policy run by tract against the hand-written forward, on the drone of rpf-planner's
//! `step` bench (`planner/benches/step.rs`: its `drone_step` is the same step with the fast
//! forward).
//!
//! * `drone_step_tract`: RPF's step with the gains from tract: what flying tract would cost.
//! * `policy_forward/{fast,tract}`: the network alone on the same observation.

use std::hint::black_box;
use std::sync::Arc;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rpf_planner::apf::Forces;
use rpf_planner::method::Info;
use rpf_planner::wall::soft_wall_following;
use rpf_planner::{
    Command, FastPolicy, Observation, Obstacle, Obstacles, Params, PolicyKind, PolicyWeights, RobotState,
    RpfPaper, Situation, Vec2, plan,
};
use rpf_policy::{TractPolicy, load_policy, save_policy};

/// A drone at the origin bound for (12, 3), eight neighbours within 5 m, a cylinder just
/// ahead, a box and the arena border (as in rpf-planner's `step` bench).
struct Drone {
    params: Params,
    obstacles: Obstacles,
    me: RobotState,
    goal: Vec2,
    others: Vec<RobotState>,
}

impl Drone {
    fn new() -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let others = (0..8)
            .map(|_| {
                let (r, a) = (rng.random_range(0.8..5.0), rng.random_range(0.0..std::f64::consts::TAU));
                RobotState::at_rest(Vec2::new(r * a.cos(), r * a.sin()), rng.random_range(-3.0..3.0))
            })
            .collect();
        let goal = Vec2::new(12.0, 3.0);
        Drone {
            params: Params::default(),
            obstacles: Obstacles::new(vec![
                Obstacle::Circle { center: Vec2::new(1.5, 0.4), radius: 0.5 },
                Obstacle::Circle { center: Vec2::new(-4.0, 6.0), radius: 1.0 },
                Obstacle::Rect { center: Vec2::new(6.0, -2.0), half_extents: Vec2::new(1.0, 0.3), yaw: 0.4 },
                Obstacle::Border { min: Vec2::new(-15.0, -15.0), max: Vec2::new(15.0, 15.0) },
            ]),
            me: RobotState::facing(Vec2::zeros(), goal),
            goal,
            others,
        }
    }

    fn situation(&self) -> Situation<'_> {
        Situation { robot: 0, me: self.me, goal: self.goal, obstacles: &self.obstacles, others: &self.others }
    }
}

/// RPF's step by hand, with the gains from tract.
fn tract_step(tract: &mut TractPolicy, params: &Params, s: &Situation<'_>) -> Command {
    let nearest = s.obstacles.nearest(&s.me.position);
    let obs = Observation::new(params, s, nearest.as_ref());
    let y = match tract.forward(&obs) {
        Ok(y) => y,
        Err(e) => panic!("tract forward: {e:#}"),
    };
    let (eta, lambda) = (f64::from(y[0]), f64::from(y[1]));
    let forces = Forces::compute(params, &s.me, &s.goal, nearest.as_ref(), s.others, eta, lambda);
    let steer = soft_wall_following(&forces, &s.me.direction(), params.wall_threshold);
    let info = Info { gains: Some((eta, lambda)), area: Some(steer.area), ..Info::default() };
    Command::along(params, &s.me, &steer.force, info)
}

fn tract(c: &mut Criterion) {
    let weights = PolicyWeights::random(PolicyKind::Gains, 42);
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("gains.onnx");
    save_policy(&path, &weights).expect("save");
    let mut loaded = load_policy(&path).expect("load");
    let fast = Arc::new(FastPolicy::new(&weights));
    let mut rpf = RpfPaper::new(fast.clone()).expect("a gains policy");

    let d = Drone::new();
    let s = d.situation();
    let nearest = d.obstacles.nearest(&d.me.position);
    let obs = Observation::new(&d.params, &s, nearest.as_ref());
    assert_eq!(obs.neighbours.len(), 8);
    assert!(nearest.is_some_and(|n| n.distance < d.params.detection_range));
    // Both paths plan the same command.
    let a = plan(&mut rpf, &d.params, &s);
    let b = tract_step(&mut loaded.tract, &d.params, &s);
    assert!((a.velocity - b.velocity).norm() < 1e-4, "{a:?} vs {b:?}");

    c.bench_function("drone_step_tract", |bench| {
        bench.iter(|| tract_step(&mut loaded.tract, &d.params, black_box(&s)))
    });
    let mut g = c.benchmark_group("policy_forward");
    g.bench_function("fast", |bench| bench.iter(|| fast.forward(black_box(&obs))));
    g.bench_function("tract", |bench| bench.iter(|| loaded.tract.forward(black_box(&obs))));
    g.finish();
}

/// As rpf-planner's `step` bench.
fn config() -> Criterion {
    Criterion::default()
        .sample_size(30)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
}

criterion_group! {
    name = benches;
    config = config();
    targets = tract
}
criterion_main!(benches);
