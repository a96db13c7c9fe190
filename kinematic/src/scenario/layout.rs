//! Laying a scenario out for one seed: starts, goals and obstacles.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rpf_planner::{Obstacle, Obstacles, Params, Vec2};

use super::{ObstacleSpec, RobotsSpec, Scenario, ScenarioError, v2};

/// A scenario laid out for one seed: what an episode starts from.
#[derive(Clone, Debug, PartialEq)]
pub struct ScenarioLayout {
    /// Planner constants.
    pub params: Params,
    /// Starts, m.
    pub starts: Vec<Vec2>,
    /// Goals, m.
    pub goals: Vec<Vec2>,
    /// Obstacles, the border included when it is one.
    pub obstacles: Obstacles,
    /// The flight area, for plots.
    pub arena: Option<(Vec2, Vec2)>,
}

impl Scenario {
    /// The obstacles, the border included when it is one.
    pub fn obstacles(&self) -> Obstacles {
        let mut items: Vec<Obstacle> = self
            .obstacles
            .iter()
            .map(|o| match o {
                ObstacleSpec::Circle { center, radius } => {
                    Obstacle::Circle { center: v2(*center), radius: *radius }
                }
                ObstacleSpec::Rect { center, size, yaw_deg } => Obstacle::Rect {
                    center: v2(*center),
                    half_extents: Vec2::new(size[0] / 2.0, size[1] / 2.0),
                    yaw: yaw_deg.to_radians(),
                },
            })
            .collect();
        if let Some(a) = self.arena.as_ref().filter(|a| a.border_is_obstacle) {
            items.push(Obstacle::Border { min: v2(a.min), max: v2(a.max) });
        }
        Obstacles::new(items)
    }

    /// Starts and goals for `seed`; the same seed always gives the same layout.
    pub fn layout(&self, seed: u64) -> Result<ScenarioLayout, ScenarioError> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let obstacles = self.obstacles();
        let (mut starts, goals) = match &self.robots {
            RobotsSpec::Circle { count, radius, center, random_phase } => {
                let phase = if *random_phase { rng.random_range(0.0..std::f64::consts::TAU) } else { 0.0 };
                let c = v2(*center);
                let at = |k: usize| {
                    let a = phase + std::f64::consts::TAU * k as f64 / *count as f64;
                    c + Vec2::new(a.cos(), a.sin()) * *radius
                };
                let starts: Vec<Vec2> = (0..*count).map(at).collect();
                let goals = starts.iter().map(|s| c * 2.0 - s).collect();
                (starts, goals)
            }
            RobotsSpec::Random { count, min_separation, min_clearance, min_travel } => self.random_layout(
                &mut rng,
                seed,
                &obstacles,
                *count,
                *min_separation,
                *min_clearance,
                *min_travel,
            )?,
            RobotsSpec::List { robots } => {
                (robots.iter().map(|r| v2(r.start)).collect(), robots.iter().map(|r| v2(r.goal)).collect())
            }
        };
        if self.start_perturbation > 0.0 {
            for s in &mut starts {
                // Uniform in a disc of radius start_perturbation.
                let r = self.start_perturbation * rng.random_range(0.0f64..1.0).sqrt();
                let a = rng.random_range(0.0..std::f64::consts::TAU);
                *s += Vec2::new(a.cos(), a.sin()) * r;
            }
        }
        Ok(ScenarioLayout {
            params: self.params(),
            starts,
            goals,
            obstacles,
            arena: self.arena.as_ref().map(|a| (v2(a.min), v2(a.max))),
        })
    }

    #[allow(clippy::too_many_arguments)]
    fn random_layout(
        &self,
        rng: &mut ChaCha8Rng,
        seed: u64,
        obstacles: &Obstacles,
        count: usize,
        min_separation: f64,
        min_clearance: f64,
        min_travel: f64,
    ) -> Result<(Vec<Vec2>, Vec<Vec2>), ScenarioError> {
        const ATTEMPTS: usize = 10_000;
        let Some(arena) = &self.arena else {
            return Err(ScenarioError::Invalid {
                origin: self.name.clone(),
                reason: "random layout without an arena".into(),
            });
        };
        let (lo, hi) = (v2(arena.min), v2(arena.max));
        // Clear of obstacle surfaces and, whether or not it repels, of the arena border.
        let clear = |p: &Vec2| {
            let border = (p.x - lo.x).min(hi.x - p.x).min(p.y - lo.y).min(hi.y - p.y);
            border >= min_clearance && obstacles.nearest(p).is_none_or(|s| s.distance >= min_clearance)
        };
        let mut starts: Vec<Vec2> = Vec::with_capacity(count);
        let mut goals: Vec<Vec2> = Vec::with_capacity(count);
        for robot in 0..count {
            let mut placed = false;
            for _ in 0..ATTEMPTS {
                let s = Vec2::new(rng.random_range(lo.x..hi.x), rng.random_range(lo.y..hi.y));
                let g = Vec2::new(rng.random_range(lo.x..hi.x), rng.random_range(lo.y..hi.y));
                let ok = clear(&s)
                    && clear(&g)
                    && (g - s).norm() >= min_travel
                    && starts.iter().all(|o| (o - s).norm() >= min_separation)
                    && goals.iter().all(|o| (o - g).norm() >= min_separation);
                if ok {
                    starts.push(s);
                    goals.push(g);
                    placed = true;
                    break;
                }
            }
            if !placed {
                return Err(ScenarioError::Infeasible {
                    origin: self.name.clone(),
                    seed,
                    robot,
                    attempts: ATTEMPTS,
                });
            }
        }
        Ok((starts, goals))
    }
}
