//! The kinematic world of the paper: first-order point masses, `p ← p + v·dt`, stepped
//! synchronously from one snapshot.

use rpf_planner::{Command, Obstacles, Params, RobotState, Vec2};

use crate::scenario::Layout;

/// N robots among obstacles, stepped with a fixed dt.
#[derive(Clone, Debug)]
pub struct World {
    /// Planner constants (speed, radii, ranges).
    pub params: Params,
    /// Step length, s.
    pub dt: f64,
    /// Static obstacles.
    pub obstacles: Obstacles,
    /// Robots in the current snapshot.
    pub robots: Vec<RobotState>,
    /// Their goals.
    pub goals: Vec<Vec2>,
    /// Which robots have arrived (goal within r); an arrived robot stays put.
    pub arrived: Vec<bool>,
    /// Steps taken so far.
    pub step: usize,
}

impl World {
    /// The world at the start of an episode: robots at rest at their starts, facing their
    /// goals.
    pub fn new(layout: &Layout, dt: f64) -> Self {
        let robots: Vec<RobotState> =
            layout.starts.iter().zip(&layout.goals).map(|(s, g)| RobotState::facing(*s, *g)).collect();
        let mut world = World {
            params: layout.params,
            dt,
            obstacles: layout.obstacles.clone(),
            arrived: vec![false; robots.len()],
            robots,
            goals: layout.goals.clone(),
            step: 0,
        };
        world.update_arrivals();
        world
    }

    /// Whether every robot has arrived.
    pub fn all_arrived(&self) -> bool {
        self.arrived.iter().all(|a| *a)
    }

    /// Applies one command per robot for one step. Arrived robots ignore theirs.
    ///
    /// # Panics
    /// If `commands` does not hold one command per robot.
    pub fn apply(&mut self, commands: &[Command]) {
        assert_eq!(commands.len(), self.robots.len(), "one command per robot");
        for ((r, c), arrived) in self.robots.iter_mut().zip(commands).zip(&self.arrived) {
            if *arrived {
                continue;
            }
            r.velocity = c.velocity;
            r.position += c.velocity * self.dt;
            r.heading = c.heading;
        }
        self.step += 1;
        self.update_arrivals();
    }

    fn update_arrivals(&mut self) {
        for ((r, g), arrived) in self.robots.iter_mut().zip(&self.goals).zip(&mut self.arrived) {
            if !*arrived && (g - r.position).norm() < self.params.safety_radius {
                *arrived = true;
                r.velocity = Vec2::zeros();
            }
        }
    }
}
