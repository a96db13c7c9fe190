//! The planned way as the station reads it: through [`Method::way`] on a boxed method,
//! the product planner's waypoints from the one it flies to on, its goal last; nothing for
//! methods without guidance; and reading it allocates nothing.

use std::sync::Arc;

use rpf_planner::{
    Apf, FastPolicy, Method, Obstacle, Obstacles, Params, PolicyKind, PolicyWeights, RobotState, Rpf,
    RpfOptions, RpfPaper, ShieldOptions, Shielded, Situation, Vec2, plan,
};
use rpf_testkit::alloc::{Counting, allocations_in};

#[global_allocator]
static GLOBAL: Counting = Counting;

const DT: f64 = 0.1;

/// A wall 4 m long across x = 0, from y = −2 to 2, in a 10 m room.
fn wall() -> Obstacles {
    Obstacles::new(vec![
        Obstacle::Rect { center: Vec2::zeros(), half_extents: Vec2::new(0.1, 2.0), yaw: 0.0 },
        Obstacle::Border { min: Vec2::repeat(-5.0), max: Vec2::repeat(5.0) },
    ])
}

fn product(options: RpfOptions) -> Rpf {
    let policy = Arc::new(FastPolicy::new(&PolicyWeights::random(PolicyKind::Gains, 3)));
    Rpf::new(RpfPaper::new(policy).unwrap(), options.with_step(DT)).unwrap()
}

/// One tick of robot `robot` at `at` bound for `goal` behind `map`'s wall.
fn tick(method: &mut dyn Method, map: &Obstacles, robot: usize, at: Vec2, goal: Vec2) {
    let s = Situation { robot, me: RobotState::facing(at, goal), goal, obstacles: map, others: &[] };
    plan(method, &Params::default(), &s);
}

#[test]
fn the_product_planner_exposes_its_way_round_the_wall_to_the_goal() {
    let map = wall();
    let (start, goal) = (Vec2::new(-2.0, 0.0), Vec2::new(2.0, 0.0));
    let mut method: Box<dyn Method> = Box::new(product(RpfOptions::default()));
    method.reserve(2);
    assert!(method.way(0).is_empty(), "before the first tick");
    tick(&mut *method, &map, 0, start, goal);
    let way = method.way(0);
    assert!(way.len() >= 2, "round an end of the wall: {way:?}");
    assert_eq!(way.last(), Some(&goal), "the goal last");
    // Every leg, from the robot on, passes an end of the wall, clear of it.
    let mut from = start;
    for p in way {
        let steps = 100;
        for k in 0..=steps {
            let q = from + (p - from) * (k as f64 / steps as f64);
            let d = map.nearest(&q).map_or(f64::INFINITY, |n| n.distance);
            assert!(d > 0.1, "leg {from} → {p} passes {q}, {d} m from a surface");
        }
        from = *p;
    }
    // Robot 1, with its goal in sight, has the goal alone; robot 0's way is its own.
    tick(&mut *method, &map, 1, Vec2::new(-2.0, 3.0), Vec2::new(2.0, 3.0));
    assert_eq!(method.way(1), [Vec2::new(2.0, 3.0)]);
    assert!(method.way(0).len() >= 2);
    // Past the wall's end the way is the goal alone: it starts at the waypoint flown to.
    let first = method.way(0)[0];
    assert!(first.y.abs() > 2.0, "the first waypoint is past an end of the wall: {first}");
    tick(&mut *method, &map, 0, Vec2::new(0.4, first.y), goal);
    assert_eq!(method.way(0), [goal]);
    // A robot never planned has none.
    assert!(method.way(7).is_empty());
}

#[test]
fn methods_without_guidance_have_no_way() {
    let map = wall();
    let (start, goal) = (Vec2::new(-2.0, 0.0), Vec2::new(2.0, 0.0));
    let unguided = product(RpfOptions { guidance: false, ..RpfOptions::default() });
    let apf = Shielded::new(Apf::default(), ShieldOptions::default().with_step(DT)).unwrap();
    let mut methods: Vec<Box<dyn Method>> = vec![Box::new(unguided), Box::new(Apf::default()), Box::new(apf)];
    for m in &mut methods {
        tick(&mut **m, &map, 0, start, goal);
        assert!(m.way(0).is_empty());
    }
    // The safety layer's wrapper passes the way of the method under it through.
    let mut shielded =
        Shielded::new(product(RpfOptions::default()), ShieldOptions::default().with_step(DT)).unwrap();
    tick(&mut shielded, &map, 0, start, goal);
    assert_eq!(shielded.way(0).last(), Some(&goal));
}

#[test]
fn reading_the_way_allocates_nothing() {
    let map = wall();
    let (start, goal) = (Vec2::new(-2.0, 0.0), Vec2::new(2.0, 0.0));
    let mut method: Box<dyn Method> = Box::new(product(RpfOptions::default()));
    method.reserve(1);
    tick(&mut *method, &map, 0, start, goal);
    let (n, points) = allocations_in(|| (0..1000).map(|k| method.way(k % 2).len()).sum::<usize>());
    assert_eq!(n, 0, "{n} allocations reading the way");
    assert!(points >= 1000, "{points}");
}
