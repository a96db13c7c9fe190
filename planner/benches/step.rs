//! One drone's step and whole fleet ticks.
//!
//! * `drone_step`: `plan` with RPF (observation, fast forward, forces, wall-following).
//! * `drone_step_sampled`: the same step with sampled gains (the default in flight).
//! * `drone_step_product`, `…_crowded`, `…_passage`, `…_single_file`: the product planner,
//!   eight neighbours 0.8–5 m away, eight 0.26–0.4 m away, and nose to nose with one in a
//!   narrow corridor and in a single-file one.
//! * `drone_step_product_unguided`: `drone_step_product` without guidance.
//!
//! The same step with the policy run by tract (`drone_step_tract`) and the network alone
//! (`policy_forward/{fast,tract}`) are rpf-policy's bench (`policy/benches/tract.rs`): tract
//! is not a dependency of this crate.
//! * `fleet_tick/rpf/N`: `FleetTick::tick` for N robots at one robot per 10 m².
//! * `guidance_way/20`: one leg's way (`Search::find`) across a 20 m room among 20 boxes
//!   and cylinders, the goal out of sight.

use std::hint::black_box;
use std::sync::Arc;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rpf_planner::guidance::Search;
use rpf_planner::method::Method;
use rpf_planner::{
    Command, Correlated, FastPolicy, FleetTick, Observation, Obstacle, Obstacles, Params, PolicyKind,
    PolicyWeights, RobotState, Rpf, RpfOptions, RpfPaper, Sampling, Situation, Vec2, plan,
};

/// A drone at the origin bound for (12, 3), eight neighbours within 5 m, a cylinder just
/// ahead, a box and the arena border.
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

fn drone(c: &mut Criterion) {
    let weights = PolicyWeights::random(PolicyKind::Gains, 42);
    let fast = Arc::new(FastPolicy::new(&weights));
    let mut rpf = RpfPaper::new(fast.clone()).expect("a gains policy");

    let d = Drone::new();
    let s = d.situation();
    let nearest = d.obstacles.nearest(&d.me.position);
    let obs = Observation::new(&d.params, &s, nearest.as_ref());
    assert_eq!(obs.neighbours.len(), 8);
    assert!(nearest.is_some_and(|n| n.distance < d.params.detection_range));

    c.bench_function("drone_step", |bench| bench.iter(|| plan(&mut rpf, &d.params, black_box(&s))));
    let c5 = Correlated::new(Some([-1.5; 2]), Correlated::DEFAULT_CORRELATION_S, 0.1, 0).expect("noise");
    let mut sampled =
        RpfPaper::with_sampling(fast.clone(), Sampling::Correlated(c5)).expect("a gains policy");
    sampled.reserve(1);
    c.bench_function("drone_step_sampled", |bench| {
        bench.iter(|| plan(&mut sampled, &d.params, black_box(&s)))
    });
    // The product planner: sampled gains, goal relief, unsticking and the safety layer.
    let mut product = Rpf::new(sampled.clone(), RpfOptions::default()).expect("default options");
    product.reserve(1);
    c.bench_function("drone_step_product", |bench| {
        bench.iter(|| plan(&mut product, &d.params, black_box(&s)))
    });
    // The same without guidance, for the cost of following a way (the cylinder ahead hides
    // the goal, so the guided drone flies to a waypoint), measured in the same run.
    let unguided = RpfOptions { guidance: false, ..RpfOptions::default() };
    let mut product_unguided = Rpf::new(sampled.clone(), unguided).expect("default options");
    product_unguided.reserve(1);
    c.bench_function("drone_step_product_unguided", |bench| {
        bench.iter(|| plan(&mut product_unguided, &d.params, black_box(&s)))
    });
    // The same in a crowd: eight neighbours 0.26–0.4 m away, every one a live constraint.
    let crowd: Vec<RobotState> = (0..8)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / 8.0 + 0.2;
            let r = 0.26 + 0.02 * k as f64;
            RobotState::at_rest(Vec2::new(r * a.cos(), r * a.sin()), a)
        })
        .collect();
    let crowded = Situation { others: &crowd, ..s };
    assert!(plan(&mut product, &d.params, &crowded).info.shielded, "the crowd binds the safety layer");
    c.bench_function("drone_step_product_crowded", |bench| {
        bench.iter(|| plan(&mut product, &d.params, black_box(&crowded)))
    });
    // In a corridor 0.6 m wide, nose to nose with a robot coming the other way: the rule
    // for passages applies (obstacle term dropped, a turn to the right).
    // Two walls 4 m long along x, `width_m` apart about the robot.
    let corridor_of = |width_m: f64| {
        Obstacles::new(
            [1.0, -1.0]
                .map(|sign| Obstacle::Rect {
                    center: Vec2::new(0.0, sign * (1.0 + width_m / 2.0)),
                    half_extents: Vec2::new(2.0, 1.0),
                    yaw: 0.0,
                })
                .to_vec(),
        )
    };
    let corridor = corridor_of(0.6);
    let oncoming = [RobotState::at_rest(Vec2::new(0.24, 0.01), std::f64::consts::PI)];
    let passage = Situation { obstacles: &corridor, others: &oncoming, ..s };
    assert!(plan(&mut product, &d.params, &passage).info.detour, "the rule for passages applies");
    c.bench_function("drone_step_product_passage", |bench| {
        bench.iter(|| plan(&mut product, &d.params, black_box(&passage)))
    });
    // The same pair in a corridor 0.4 m wide: single file, so this robot (the one further
    // back) gives way, and both walls repel.
    let narrow = corridor_of(0.4);
    let single_file = Situation { obstacles: &narrow, others: &oncoming, ..s };
    assert!(plan(&mut product, &d.params, &single_file).velocity.x < 0.0, "this robot gives way");
    c.bench_function("drone_step_product_single_file", |bench| {
        bench.iter(|| plan(&mut product, &d.params, black_box(&single_file)))
    });
}

/// `n` robots uniformly at random at one per 10 m², goals likewise, five cylinders and
/// the border.
fn fleet_scene(n: usize) -> (Obstacles, Vec<RobotState>, Vec<Vec2>) {
    let half = (10.0 * n as f64).sqrt() / 2.0;
    let mut rng = ChaCha8Rng::seed_from_u64(n as u64);
    let mut point = || Vec2::new(rng.random_range(-half..half), rng.random_range(-half..half));
    let mut items: Vec<Obstacle> =
        (0..5).map(|_| Obstacle::Circle { center: point(), radius: 0.4 }).collect();
    items.push(Obstacle::Border {
        min: Vec2::new(-half - 1.0, -half - 1.0),
        max: Vec2::new(half + 1.0, half + 1.0),
    });
    let starts: Vec<Vec2> = (0..n).map(|_| point()).collect();
    let goals: Vec<Vec2> = (0..n).map(|_| point()).collect();
    let robots = starts.iter().zip(&goals).map(|(p, g)| RobotState::facing(*p, *g)).collect();
    (Obstacles::new(items), robots, goals)
}

fn fleet(c: &mut Criterion) {
    let params = Params::default();
    let policy = Arc::new(FastPolicy::new(&PolicyWeights::random(PolicyKind::Gains, 42)));
    let c5 = Correlated::new(Some([-1.5; 2]), Correlated::DEFAULT_CORRELATION_S, 0.1, 0).expect("noise");
    let sampled = RpfPaper::with_sampling(policy, Sampling::Correlated(c5)).expect("a gains policy");
    let mut rpf = Rpf::new(sampled, RpfOptions::default()).expect("default options");
    let mut g = c.benchmark_group("fleet_tick");
    for n in [10usize, 100, 1000] {
        let (obstacles, robots, goals) = fleet_scene(n);
        let pairs: usize = robots
            .iter()
            .map(|a| {
                robots.iter().filter(|b| (a.position - b.position).norm() < params.detection_range).count()
                    - 1
            })
            .sum();
        eprintln!("fleet_tick/rpf/{n}: {:.1} neighbours within d_r on average", pairs as f64 / n as f64);
        let mut out = vec![Command::hold(&robots[0]); n];
        let mut fleet = FleetTick::with_capacity(n);
        g.throughput(Throughput::Elements(n as u64));
        g.bench_with_input(BenchmarkId::new("rpf", n), &n, |bench, _| {
            bench.iter(|| {
                fleet.tick(&mut rpf, &params, &obstacles, black_box(&robots), &goals, &mut out);
                black_box(&out);
            })
        });
    }
    g.finish();
}

/// Twenty obstacles, boxes and cylinders alternating on a jittered 5 × 4 grid in a 20 m
/// room, and a leg from one corner to the other with a wall in front of the goal.
fn guidance(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut items: Vec<Obstacle> = (0..19)
        .map(|k| {
            let center = Vec2::new(
                -8.0 + 4.0 * (k % 5) as f64 + rng.random_range(-0.5..0.5),
                -6.0 + 4.0 * (k / 5) as f64 + rng.random_range(-0.5..0.5),
            );
            if k % 2 == 0 {
                Obstacle::Circle { center, radius: rng.random_range(0.3..0.8) }
            } else {
                let half_extents = Vec2::new(rng.random_range(0.3..1.2), rng.random_range(0.1..0.6));
                Obstacle::Rect { center, half_extents, yaw: rng.random_range(0.0..3.0) }
            }
        })
        .collect();
    items.push(Obstacle::Rect { center: Vec2::new(8.0, 7.5), half_extents: Vec2::new(0.1, 2.5), yaw: 0.0 });
    items.push(Obstacle::Border { min: Vec2::repeat(-10.0), max: Vec2::repeat(10.0) });
    let obstacles = Obstacles::new(items);
    let (start, goal) = (Vec2::new(-9.5, -9.5), Vec2::new(9.5, 9.0));
    let mut search = Search::default();
    let mut way = heapless::Vec::new();
    assert!(search.find(&obstacles, start, goal, 0.18, &mut way), "a way exists");
    eprintln!("guidance_way/20: {} waypoints", way.len());
    c.bench_function("guidance_way/20", |bench| {
        bench.iter(|| search.find(&obstacles, black_box(start), goal, 0.18, &mut way))
    });
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(30)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
}

criterion_group! {
    name = benches;
    config = config();
    targets = drone, fleet, guidance
}
criterion_main!(benches);
