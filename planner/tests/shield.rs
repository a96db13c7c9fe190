//! The safety layer's promise, checked by flying: no two robots closer than 2r and no robot
//! closer than r to an obstacle, whatever the policy outputs. Flights with the shipped
//! policy (a crowd far beyond training's size brought home) are rpf-policy's, which loads
//! it (`policy/tests/shipped_flights.rs`).

use std::sync::Arc;

use proptest::prelude::*;
use rpf_planner::{
    Apf, FastPolicy, Obstacle, Obstacles, PolicyKind, PolicyWeights, Rpf, RpfOptions, RpfPaper,
    ShieldOptions, Shielded, Vec2,
};

use rpf_planner::testkit::{DT, fly};

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Random layouts of 12 robots packed in a walled 4 m square with cylinders and a box,
    /// flown by an untrained policy's gains (anything it outputs) and by APF: the shield
    /// keeps every pair at least 2r apart and every robot r off every surface.
    #[test]
    fn no_contact_whatever_the_method_outputs(seed in 0u64..1000, cx in -1.0f64..1.0, cy in -1.0f64..1.0) {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let obstacles = Obstacles::new(vec![
            Obstacle::Border { min: Vec2::new(-2.0, -2.0), max: Vec2::new(2.0, 2.0) },
            Obstacle::Circle { center: Vec2::new(cx, cy), radius: 0.3 },
            Obstacle::Rect { center: Vec2::new(-cx, -cy), half_extents: Vec2::new(0.3, 0.1), yaw: seed as f64 },
        ]);
        let mut points: Vec<Vec2> = Vec::new();
        while points.len() < 24 {
            let p = Vec2::new(rng.random_range(-1.8..1.8), rng.random_range(-1.8..1.8));
            let clear = obstacles.nearest(&p).is_some_and(|s| s.distance > 0.15);
            if clear && points.iter().all(|q| (q - p).norm() > 0.25) {
                points.push(p);
            }
        }
        let (starts, goals) = points.split_at(12);
        let random = Arc::new(FastPolicy::new(&PolicyWeights::random(PolicyKind::Gains, seed)));
        let mut rpf = Rpf::new(RpfPaper::new(random).unwrap(), RpfOptions::default().with_step(DT)).unwrap();
        let flown = fly(&mut rpf, &obstacles, starts, goals, 300);
        prop_assert!(flown.separation >= 0.2 && flown.clearance >= 0.1, "rpf: {:?}", flown);
        let mut apf = Shielded::new(Apf::default(), ShieldOptions::default().with_step(DT)).unwrap();
        let flown = fly(&mut apf, &obstacles, starts, goals, 300);
        prop_assert!(flown.separation >= 0.2 && flown.clearance >= 0.1, "shielded apf: {:?}", flown);
    }
}
