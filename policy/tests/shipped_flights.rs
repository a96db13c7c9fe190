//! The shipped RPF policy flown by the product planner, as the kinematic world flies it: a
//! crowd far beyond training's size brought home, and two robots meeting head on in a
//! corridor. Here because this crate loads the shipped policy; rpf-planner's own flights
//! (`planner/tests/shield.rs`) use random weights.

use std::f64::consts::TAU;
use std::sync::Arc;

use rpf_planner::{
    Command, FastPolicy, Method, Obstacle, Obstacles, Params, PolicyKind, RobotState, Rpf, RpfOptions,
    RpfPaper, Shipped, Situation, Vec2,
};
use rpf_policy::Load;

use rpf_planner::testkit::{DT, fly};

fn circle(n: usize, radius: f64) -> (Vec<Vec2>, Vec<Vec2>) {
    let starts: Vec<Vec2> = (0..n)
        .map(|k| {
            // A millimetre of asymmetry, as the scenarios' start perturbation gives.
            let a = TAU * k as f64 / n as f64 + 1e-3 * (k % 3) as f64;
            Vec2::new(radius * a.cos(), radius * a.sin())
        })
        .collect();
    let goals = starts.iter().map(|s| -s).collect();
    (starts, goals)
}

fn shipped() -> Arc<FastPolicy> {
    Arc::new(Shipped::of_kind(PolicyKind::Gains).load().expect("the shipped policy loads").fast)
}

/// 24 robots on a circle of 8 m, three times training's largest fleet: the paper's method
/// collides there in every run (issue 15); the product planner brings every robot home
/// without a contact.
#[test]
fn the_product_planner_swaps_a_circle_of_24_without_contact() {
    let (starts, goals) = circle(24, 8.0);
    let paper = RpfPaper::new(shipped()).unwrap();
    let mut rpf = Rpf::new(paper, RpfOptions::default().with_step(DT)).unwrap();
    let flown = fly(&mut rpf, &Obstacles::none(), &starts, &goals, 1500);
    assert!(flown.separation >= 0.2, "{flown:?}");
    assert_eq!(flown.arrived, 24, "{flown:?}");
}

/// Two robots swapping ends of a corridor 4 m long, on its centre line. 0.6 m wide:
/// without the rules for passages they stop nose to nose for good (the walls hold both on
/// the line); with them they step to opposite walls and pass. 0.4 m wide (single file):
/// one backs out of the corridor, steps aside and lets the other through. They never
/// touch.
#[test]
fn robots_meeting_head_on_in_a_corridor_pass_or_give_way() {
    let fly = |options: RpfOptions, width: f64| {
        let params = Params::default();
        let wall = |sign: f64| Obstacle::Rect {
            // Wall to wall across the room: the only way is through.
            center: Vec2::new(0.0, sign * (1.5 + width / 2.0)),
            half_extents: Vec2::new(2.0, 1.5),
            yaw: 0.0,
        };
        let room = Obstacles::new(vec![
            wall(1.0),
            wall(-1.0),
            Obstacle::Border { min: Vec2::new(-4.0, -3.0), max: Vec2::new(4.0, 3.0) },
        ]);
        let goals = [Vec2::new(3.0, 0.0), Vec2::new(-3.0, 0.0)];
        let mut robots = [RobotState::facing(goals[1], goals[0]), RobotState::facing(goals[0], goals[1])];
        let mut planner = Rpf::new(RpfPaper::new(shipped()).unwrap(), options).unwrap();
        let mut least = f64::INFINITY;
        // 150 s: in single file the one giving way steps aside at the mouth, and the
        // paper's field may run it along the wall face before it finds the mouth again
        // (as both robots do before they first enter).
        for _ in 0..1500 {
            let planned: Vec<Command> = (0..2)
                .map(|i| {
                    let others = [robots[1 - i]];
                    let s = Situation {
                        robot: i,
                        me: robots[i],
                        goal: goals[i],
                        obstacles: &room,
                        others: &others,
                    };
                    planner.plan(&params, &s)
                })
                .collect();
            for ((r, c), g) in robots.iter_mut().zip(&planned).zip(&goals) {
                // As in the kinematic world: a robot within r of its goal has arrived and stays.
                if (r.position - g).norm() >= params.safety_radius {
                    *r = RobotState {
                        position: r.position + c.velocity * 0.1,
                        heading: c.heading,
                        velocity: c.velocity,
                    };
                }
            }
            least = least.min((robots[0].position - robots[1].position).norm());
        }
        let home = robots.iter().zip(&goals).all(|(r, g)| (r.position - g).norm() < params.safety_radius);
        (home, least)
    };
    for width in [0.6, 0.4] {
        let (home, least) = fly(RpfOptions::default(), width);
        assert!(home, "{width} m: both reach their goals");
        assert!(least >= 0.2, "{width} m: no contact: {least}");
        // Guidance alone brings a pair through single file now and then; without it and
        // the rules, never.
        let (home, _) = fly(RpfOptions { passage_m: 0.0, guidance: false, ..RpfOptions::default() }, width);
        assert!(!home, "{width} m: without the rules the pair deadlocks, so the test tests them");
    }
}
