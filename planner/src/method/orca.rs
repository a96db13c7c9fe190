//! ORCA as RVO2 runs it: `dodgy_2d`'s ORCA lines, corrected to RVO2's reciprocity, solved by
//! this crate's linear program ([`crate::shield::lp`]), with our own neighbour search.
//!
//! `dodgy_2d` 0.5.5 builds the ORCA half-plane of a neighbour whose velocity obstacle the
//! relative velocity is outside of through `v + u` (the agent takes the whole correction);
//! RVO2's `Agent.cc` and the ORCA paper (van den Berg et al. 2011, eq. 7) always take half,
//! `v + u/2`. Agents then close in twice as fast as ORCA allows and pass closer. The lines
//! are taken from dodgy's `debug` output, each neighbour line outside its velocity
//! obstacle is moved to `v + u/2` (`u`'s sign against the line's normal says which case
//! dodgy was in), and the program is solved as RVO2 solves it: obstacle lines hard,
//! neighbour lines relaxed by the third program when they cannot all hold. Obstacle lines
//! are dodgy's, which follow RVO2's. `dodgy_2d::Simulator` is not used: its neighbour
//! filter keeps the *far* agents and it passes no obstacles.

use std::borrow::Cow;

use dodgy_2d::debug::{DebugData, Line};
use dodgy_2d::{Agent, AvoidanceOptions, Obstacle as DodgyObstacle, Vec2 as DVec2};

use super::{Command, Info, Method};
use crate::geometry::{Obstacle, Obstacles, Vec2};
use crate::params::Params;
use crate::shield::lp::{self, HalfPlane};
use crate::situation::Situation;

/// ORCA's knobs. ORCA's outcome hinges on them (a short horizon freezes a symmetric
/// circle), so they are fixed here and reported with every result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrcaOptions {
    /// How far ahead collisions with other robots count, s.
    pub time_horizon: f64,
    /// How far ahead collisions with obstacles count, s.
    pub obstacle_time_horizon: f64,
    /// Neighbours closer than this are avoided, m (the detection range d_r by default).
    pub neighbour_range: Option<f64>,
    /// Sides of the polygon a circular obstacle becomes (circumscribed, so the polygon
    /// contains the circle).
    pub circle_sides: usize,
    /// Simulation step ORCA assumes for resolving existing overlaps, s.
    pub time_step: f64,
    /// Added to the safety radius r for ORCA's agent radius, m. ORCA keeps agents exactly
    /// 2·radius apart in continuous time, and a discrete step then lands a hair inside:
    /// without a margin robots touch at 0.199 m and every close pass counts as a collision.
    pub radius_margin: f64,
}

impl Default for OrcaOptions {
    /// RVO2's Circle example horizon (10 s) for robots, 2 s for obstacles (longer makes
    /// robots in a dense arena crawl far from every wall), d_r for neighbours, 16-gons,
    /// the paper's dt = 0.1 s and a 1 cm radius margin.
    fn default() -> Self {
        OrcaOptions {
            time_horizon: 10.0,
            obstacle_time_horizon: 2.0,
            neighbour_range: None,
            circle_sides: 16,
            time_step: 0.1,
            radius_margin: 0.01,
        }
    }
}

/// ORCA at the paper's speed: preferred velocity v towards the goal, speed at most v.
#[derive(Clone, Debug, Default)]
pub struct Orca {
    options: OrcaOptions,
    /// The obstacles `polygons` was made from; rebuilt when a situation brings others.
    converted: Obstacles,
    polygons: Vec<DodgyObstacle>,
    agents: Vec<Agent>,
    planes: Vec<HalfPlane>,
    scratch: Vec<HalfPlane>,
}

impl Orca {
    /// ORCA with `options`.
    pub fn new(options: OrcaOptions) -> Self {
        Orca { options, ..Orca::default() }
    }

    fn convert(&mut self, obstacles: &Obstacles) {
        if self.converted == *obstacles && self.polygons.len() == obstacles.items().len() {
            return;
        }
        self.converted = obstacles.clone();
        self.polygons = obstacles.items().iter().map(|o| polygon(o, self.options.circle_sides)).collect();
    }
}

fn dv(v: &Vec2) -> DVec2 {
    DVec2::new(v.x as f32, v.y as f32)
}

/// A dodgy obstacle: counter-clockwise vertices keep agents out, clockwise keep them in.
fn polygon(o: &Obstacle, sides: usize) -> DodgyObstacle {
    let mut vertices: Vec<DVec2> = o.outline(sides).iter().map(dv).collect();
    if matches!(o, Obstacle::Border { .. }) {
        vertices.reverse();
    }
    DodgyObstacle::Closed { vertices }
}

fn half_plane(line: &Line) -> HalfPlane {
    HalfPlane {
        point: Vec2::new(f64::from(line.point.x), f64::from(line.point.y)),
        direction: Vec2::new(f64::from(line.direction.x), f64::from(line.direction.y)).normalize(),
    }
}

/// A neighbour's line through `v + u` moved to RVO2's `v + u/2`, for a line dodgy built from
/// outside the velocity obstacle; one from inside already has the half.
///
/// The line's left normal n is the velocity obstacle's outward normal, and the line passes
/// through `v + k u` with k = 1 outside (u points into the obstacle, `u·n < 0`) and
/// k = ½ inside (`u·n > 0`), so the sign of `(point − v)·n` tells the two apart.
fn reciprocal(plane: HalfPlane, velocity: &Vec2) -> HalfPlane {
    let normal = Vec2::new(-plane.direction.y, plane.direction.x);
    let u = plane.point - velocity;
    if u.dot(&normal) < 0.0 { HalfPlane { point: velocity + u * 0.5, ..plane } } else { plane }
}

impl Method for Orca {
    fn plan(&mut self, params: &Params, s: &Situation<'_>) -> Command {
        self.convert(s.obstacles);
        let range = self.options.neighbour_range.unwrap_or(params.detection_range);
        let agent = |position: &Vec2, velocity: &Vec2| Agent {
            position: dv(position),
            velocity: dv(velocity),
            radius: (params.safety_radius + self.options.radius_margin) as f32,
            avoidance_responsibility: 1.0,
        };
        self.agents.clear();
        for o in s.others {
            if (o.position - s.me.position).norm() < range {
                self.agents.push(agent(&o.position, &o.velocity));
            }
        }
        let neighbours: Vec<Cow<'_, Agent>> = self.agents.iter().map(Cow::Borrowed).collect();
        let obstacles: Vec<Cow<'_, DodgyObstacle>> = self.polygons.iter().map(Cow::Borrowed).collect();
        let to_goal = s.goal - s.me.position;
        let d = to_goal.norm();
        // Never aim past the goal within one step.
        let preferred =
            if d > 0.0 { to_goal / d * params.speed.min(d / self.options.time_step) } else { Vec2::zeros() };
        let me = agent(&s.me.position, &s.me.velocity);
        let (_, debug) = me.compute_avoiding_velocity_with_debug(
            &neighbours,
            &obstacles,
            dv(&preferred),
            params.speed as f32,
            self.options.time_step as f32,
            &AvoidanceOptions {
                obstacle_margin: (params.safety_radius + self.options.radius_margin) as f32,
                time_horizon: self.options.time_horizon as f32,
                obstacle_time_horizon: self.options.obstacle_time_horizon as f32,
            },
        );
        // dodgy's lines for the agent as it is (its fallback, pretending the agent stands
        // still, is its own, not RVO2's): obstacle lines first, then one per neighbour.
        let lines = match debug {
            DebugData::Satisfied { constraints } => constraints,
            DebugData::Fallback { original_constraints, .. } => original_constraints,
        };
        let hard = lines.len().saturating_sub(self.agents.len());
        self.planes.clear();
        for (k, line) in lines.iter().enumerate() {
            let plane = half_plane(line);
            self.planes.push(if k < hard { plane } else { reciprocal(plane, &s.me.velocity) });
        }
        let v = lp::solve(&self.planes, hard, params.speed, preferred, &mut self.scratch);
        let velocity = v;
        let heading = if velocity.norm() > 1e-9 { velocity.y.atan2(velocity.x) } else { s.me.heading };
        Command { velocity, heading, info: Info::default() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::situation::RobotState;

    #[test]
    fn free_robot_flies_straight_at_full_speed() {
        let params = Params::default();
        let me = RobotState::facing(Vec2::zeros(), Vec2::new(3.0, 4.0));
        let s =
            Situation { robot: 0, me, goal: Vec2::new(3.0, 4.0), obstacles: &Obstacles::none(), others: &[] };
        let c = Orca::default().plan(&params, &s);
        assert!((c.velocity - Vec2::new(0.3, 0.4)).norm() < 1e-6);
    }

    #[test]
    fn head_on_robots_sidestep() {
        let params = Params::default();
        let me = RobotState { position: Vec2::zeros(), heading: 0.0, velocity: Vec2::new(0.5, 0.0) };
        let other = RobotState {
            position: Vec2::new(1.0, 0.0),
            heading: std::f64::consts::PI,
            velocity: Vec2::new(-0.5, 0.0),
        };
        let c = Orca::default().plan(&params, &towards_x5(me, &[other]));
        assert!(c.velocity.y.abs() > 0.01, "no sidestep: {:?}", c.velocity);
        assert!(c.velocity.norm() <= 0.5 + 1e-6);
    }

    /// `me` bound for (5, 0) in an open field among `others`.
    fn towards_x5<'a>(me: RobotState, others: &'a [RobotState]) -> Situation<'a> {
        Situation { robot: 0, me, goal: Vec2::new(5.0, 0.0), obstacles: &NONE, others }
    }

    static NONE: std::sync::LazyLock<Obstacles> = std::sync::LazyLock::new(Obstacles::none);

    /// RVO2's rule by hand. A at rest at the origin, B at rest at (2, 0), radii
    /// 0.11 + 0.11 = 0.22 m, horizon τ = 10 s: the velocity obstacle's cut-off circle has
    /// centre (2, 0)/τ = (0.2, 0) and radius 0.22/τ = 0.022. A's relative velocity (0, 0)
    /// is outside it, nearest the cap: u = (0.2 − 0.022, 0) = (0.178, 0), n = (−1, 0).
    /// ORCA (eq. 7): (v − (0 + u/2))·n ≥ 0, i.e. v.x ≤ 0.089; dodgy alone gives v.x ≤ 0.178.
    #[test]
    fn orca_takes_half_the_correction_outside_the_velocity_obstacle() {
        let params = Params::default();
        let me = RobotState::at_rest(Vec2::zeros(), 0.0);
        let other = RobotState::at_rest(Vec2::new(2.0, 0.0), 0.0);
        let c = Orca::default().plan(&params, &towards_x5(me, &[other]));
        assert!((c.velocity - Vec2::new(0.089, 0.0)).norm() < 1e-5, "{:?}", c.velocity);
        // Inside the obstacle dodgy already takes half: A flying at B at 0.5 m/s, 1 m apart.
        let me = RobotState { velocity: Vec2::new(0.5, 0.0), ..me };
        let other = RobotState::at_rest(Vec2::new(1.0, 0.0), 0.0);
        let plane = reciprocal(HalfPlane::at_least(-Vec2::x(), -0.3), &me.velocity);
        // The line x ≤ 0.3 seen from v = (0.5, 0): u = (−0.2, 0), n = (−1, 0), u·n > 0: inside.
        assert_eq!(plane, HalfPlane::at_least(-Vec2::x(), -0.3));
        let v = Orca::default().plan(&params, &towards_x5(me, &[other])).velocity;
        assert!(v.x < 0.5 && v.norm() <= 0.5 + 1e-9, "{v:?}");
    }

    #[test]
    fn polygon_contains_the_circle() {
        let DodgyObstacle::Closed { vertices } =
            polygon(&Obstacle::Circle { center: Vec2::new(1.0, 2.0), radius: 0.5 }, 16)
        else {
            panic!("closed expected")
        };
        // Edge midpoints lie on the circle: the polygon is circumscribed.
        let mid = (vertices[0] + vertices[1]) / 2.0;
        assert!(((mid - DVec2::new(1.0, 2.0)).length() - 0.5).abs() < 1e-5);
    }
}
