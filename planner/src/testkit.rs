//! A flight of robots as the kinematic world flies them, without it: the tests of this
//! crate and of rpf-policy (which flies the shipped policy) share it. rpf-kinematic's world
//! depends on this crate, so the planner's own tests cannot use it.

use crate::{Command, FleetTick, Method, Obstacles, Params, RobotState, Vec2};

/// The tick period the flights use, s.
pub const DT: f64 = 0.1;

/// What a flight measured.
#[derive(Debug)]
pub struct Flown {
    /// Least centre distance of two robots, m.
    pub separation: f64,
    /// Least distance of a robot to an obstacle surface, m.
    pub clearance: f64,
    /// Robots within r of their goal at the end.
    pub arrived: usize,
}

/// Flies `method` for `ticks` ticks, as the kinematic world does: every robot planned from
/// one snapshot, `p ← p + v Δt`, an arrived robot holding still.
pub fn fly(
    method: &mut impl Method,
    obstacles: &Obstacles,
    starts: &[Vec2],
    goals: &[Vec2],
    ticks: usize,
) -> Flown {
    let params = Params::default();
    let mut robots: Vec<RobotState> =
        starts.iter().zip(goals).map(|(s, g)| RobotState::facing(*s, *g)).collect();
    let mut out = vec![Command::hold(&robots[0]); robots.len()];
    let mut fleet = FleetTick::with_capacity(robots.len());
    let mut flown = Flown { separation: f64::INFINITY, clearance: f64::INFINITY, arrived: 0 };
    for _ in 0..ticks {
        fleet.tick(method, &params, obstacles, &robots, goals, &mut out);
        for ((r, c), g) in robots.iter_mut().zip(&out).zip(goals) {
            if (g - r.position).norm() < params.safety_radius {
                r.velocity = Vec2::zeros();
                continue;
            }
            assert!(c.velocity.norm() <= params.speed + 1e-9, "faster than v: {c:?}");
            r.position += c.velocity * DT;
            r.velocity = c.velocity;
            r.heading = c.heading;
        }
        for (i, a) in robots.iter().enumerate() {
            for b in &robots[i + 1..] {
                flown.separation = flown.separation.min((a.position - b.position).norm());
            }
            if let Some(s) = obstacles.nearest(&a.position) {
                flown.clearance = flown.clearance.min(s.distance);
            }
        }
    }
    flown.arrived =
        robots.iter().zip(goals).filter(|(r, g)| (*g - r.position).norm() < params.safety_radius).count();
    flown
}
