//! The kinematic world of the paper: first-order point masses, `p ← p + v·dt`, stepped
//! synchronously from one snapshot.

use rpf_planner::{Command, Obstacles, Params, RobotState, Vec2};

use crate::scenario::ScenarioLayout;

/// N robots among obstacles, stepped with a fixed dt.
#[derive(Clone, Debug)]
pub struct KinematicWorld {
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

impl KinematicWorld {
    /// The world at the start of an episode: robots at rest at their starts, facing their
    /// goals.
    pub fn new(layout: &ScenarioLayout, dt: f64) -> Self {
        let robots: Vec<RobotState> =
            layout.starts.iter().zip(&layout.goals).map(|(s, g)| RobotState::facing(*s, *g)).collect();
        let mut world = KinematicWorld {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Scenario;
    use rpf_planner::{Apf, FleetTick};

    /// The symmetric trap of `docs/rpf.md`: from an exactly symmetric circle, vanilla APF
    /// drives all eight robots onto the ring where attraction and the inter-robot force
    /// cancel, R* = 7 / (1 + ½·cot(π/16)) ≈ 1.992 m (λ = 2), and holds them there.
    #[test]
    fn exact_symmetric_circle_settles_on_the_equilibrium_ring() {
        let mut s = Scenario::load("circle-8-r3").unwrap();
        s.start_perturbation = 0.0;
        let layout = s.layout(0).unwrap();
        let mut world = KinematicWorld::new(&layout, s.dt);
        let mut fleet = FleetTick::with_capacity(8);
        let mut commands: Vec<Command> = world.robots.iter().map(Command::hold).collect();
        let ring = 7.0 / (1.0 + 0.5 / (std::f64::consts::PI / 16.0).tan());
        assert!((ring - 1.992).abs() < 1e-3);
        for step in 1..=40 {
            fleet.tick(
                &mut Apf::default(),
                &world.params,
                &world.obstacles,
                &world.robots,
                &world.goals,
                &mut commands,
            );
            world.apply(&commands);
            if step >= 25 {
                for r in &world.robots {
                    // Constant speed: the robots dither ±½ step (0.025 m) about R*.
                    assert!(
                        (r.position.norm() - ring).abs() < 0.05,
                        "step {step}: r = {}",
                        r.position.norm()
                    );
                }
            }
        }
    }
}
