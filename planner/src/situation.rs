//! What one robot knows when it plans: itself, its goal, the obstacles and the others.

use crate::geometry::{Obstacles, Vec2, heading_vector};

/// A robot's kinematic state, as the planner sees it in one snapshot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotState {
    /// Position in metres, world frame.
    pub position: Vec2,
    /// Direction of motion in radians; kept while the robot hovers so the local frame of
    /// the observation stays defined.
    pub heading: f64,
    /// Velocity in m/s, world frame (ORCA needs it; the field methods only need `heading`).
    pub velocity: Vec2,
}

impl RobotState {
    /// A robot at rest at `position` facing `heading`.
    pub fn at_rest(position: Vec2, heading: f64) -> Self {
        RobotState { position, heading, velocity: Vec2::zeros() }
    }

    /// A robot at `position` facing `target`, the way every episode starts: the paper's
    /// robots begin by heading for their goal, which fixes "the current heading" that the
    /// first wall-following choice compares against.
    pub fn facing(position: Vec2, target: Vec2) -> Self {
        let d = target - position;
        let heading = if d.norm() > 0.0 { d.y.atan2(d.x) } else { 0.0 };
        RobotState::at_rest(position, heading)
    }

    /// The unit vector of the heading.
    pub fn direction(&self) -> Vec2 {
        heading_vector(self.heading)
    }
}

/// Everything one robot plans from in one tick.
#[derive(Clone, Copy, Debug)]
pub struct Situation<'a> {
    /// The planning robot's index in its fleet, the same from tick to tick: methods that
    /// keep state per robot (RPF's sampled gains) key it by this.
    pub robot: usize,
    /// The planning robot.
    pub me: RobotState,
    /// Its goal.
    pub goal: Vec2,
    /// The static obstacles.
    pub obstacles: &'a Obstacles,
    /// Other robots: any superset of those within the detection range (methods filter by
    /// range themselves), never the planning robot itself.
    pub others: &'a [RobotState],
}

impl Situation<'_> {
    /// Distance to the goal d_g.
    pub fn goal_distance(&self) -> f64 {
        (self.goal - self.me.position).norm()
    }
}
