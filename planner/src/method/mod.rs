//! The four planners the paper compares, behind one trait and chosen by name.
//!
//! * [`RpfPaper`]: the paper's method: a policy sets (η, λ) every tick, then APF with soft
//!   wall-following.
//! * [`Rpf`]: the product's planner: the paper's method with goal relief, unsticking and the
//!   safety layer ([`crate::shield`]); what the station flies by default.
//! * [`Apf`]: the paper's vanilla APF: fixed η = 0.05, λ = 2, the plain force sum.
//! * [`Ppo`]: the paper's vanilla PPO: a policy turns the current velocity,
//!   `F = norm(v + a v⊥)`.
//! * [`Orca`]: ORCA (optimal reciprocal collision avoidance) with RVO2's reciprocity, on
//!   `dodgy_2d`'s lines, as the outside baseline.
//!
//! [`MethodBuilder`] builds any of them from its [`MethodName`], its [`Gains`] and its
//! options: the station and `rpf eval` both build through it.

mod arrival;
mod build;
mod fields;
mod orca;
mod passage;
mod queue;
mod rest;
mod rpf;
mod shielded;
mod traffic;

pub use build::{BuildError, Gains, MethodBuilder, UnknownGains};
pub use fields::{Apf, KindMismatch, Ppo, RpfPaper, rpf_command, turn_command};
pub use orca::{Orca, OrcaOptions};
pub use rpf::{Rpf, RpfOptions};
pub use shielded::Shielded;

use crate::geometry::Vec2;
use crate::params::Params;
use crate::policy::PolicyKind;
use crate::situation::{RobotState, Situation};
use crate::wall::Area;

/// One robot's decision for one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    /// Velocity to fly until the next tick, m/s, world frame.
    pub velocity: Vec2,
    /// Heading after this tick (the direction of `velocity`, or the old heading when the
    /// robot does not move).
    pub heading: f64,
    /// What the method decided on the way, for logs and plots.
    pub info: Info,
}

/// Diagnostics of a decision.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Info {
    /// The gains (η, λ) used, for the field methods.
    pub gains: Option<(f64, f64)>,
    /// The wall-following rule that applied, for RPF.
    pub area: Option<Area>,
    /// The heading change a, for vanilla PPO.
    pub turn: Option<f64>,
    /// The robot had arrived and holds still.
    pub arrived: bool,
    /// The safety layer changed the planned velocity.
    pub shielded: bool,
    /// The robot is detouring to get unstuck ([`Rpf`]).
    pub detour: bool,
}

impl Command {
    /// Hold position (arrived, or nowhere to go).
    pub fn hold(me: &RobotState) -> Self {
        Command {
            velocity: Vec2::zeros(),
            heading: me.heading,
            info: Info { arrived: true, ..Info::default() },
        }
    }

    /// Fly at the constant speed along `force`; a zero force (an exact equilibrium of the
    /// field) keeps the current heading rather than inventing a direction.
    pub fn along(params: &Params, me: &RobotState, force: &Vec2, info: Info) -> Self {
        let n = force.norm();
        let dir = if n > 1e-12 && n.is_finite() { force / n } else { me.direction() };
        Command { velocity: dir * params.speed, heading: dir.y.atan2(dir.x), info }
    }

    /// Fly `velocity` as it is; the heading follows it, or stays while the robot (nearly)
    /// stops, so the observation's frame does not spin on rounding noise.
    pub fn flying(me: &RobotState, velocity: Vec2, info: Info) -> Self {
        let heading = if velocity.norm() > 1e-6 { velocity.y.atan2(velocity.x) } else { me.heading };
        Command { velocity, heading, info }
    }
}

/// A motion planner for one robot.
///
/// Implementations plan a robot that has not yet arrived; [`plan`] adds the arrival
/// check every caller needs. The per-tick path of [`Rpf`], [`Apf`] and [`Ppo`] allocates
/// nothing; [`Orca`] (a baseline) allocates inside `dodgy_2d`.
pub trait Method {
    /// The decision of `s.me` for this tick.
    fn plan(&mut self, params: &Params, s: &Situation<'_>) -> Command;

    /// Makes whatever per-robot state robots `0..robots` need now, so that their ticks
    /// allocate nothing (RPF's sampled gains keep a random stream per robot).
    fn reserve(&mut self, robots: usize) {
        let _ = robots;
    }

    /// Robot `robot`'s planned way as of its last tick: the waypoints from the one it flies
    /// to on, its goal last, for the station to show. Empty for a method without guidance,
    /// before the robot's first tick, and where no way through the map was found. Borrowed
    /// from the planner's own buffers: reading it allocates nothing.
    fn way(&self, robot: usize) -> &[Vec2] {
        let _ = robot;
        &[]
    }
}

impl<M: Method + ?Sized> Method for Box<M> {
    fn plan(&mut self, params: &Params, s: &Situation<'_>) -> Command {
        (**self).plan(params, s)
    }

    fn reserve(&mut self, robots: usize) {
        (**self).reserve(robots);
    }

    fn way(&self, robot: usize) -> &[Vec2] {
        (**self).way(robot)
    }
}

/// One tick of one robot: hold once the goal is within the safety radius r, otherwise
/// ask `method`.
pub fn plan(method: &mut (impl Method + ?Sized), params: &Params, s: &Situation<'_>) -> Command {
    if s.goal_distance() < params.safety_radius { Command::hold(&s.me) } else { method.plan(params, s) }
}

/// The names `rpf eval --method` and `fleet.toml` accept.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum MethodName {
    /// [`Apf`].
    Apf,
    /// [`Ppo`].
    Ppo,
    /// [`Rpf`], the product's planner.
    Rpf,
    /// [`RpfPaper`], the paper's method as published.
    RpfPaper,
    /// [`Orca`].
    Orca,
}

impl MethodName {
    /// Every method, in the order results are reported.
    pub const ALL: [MethodName; 5] =
        [MethodName::Apf, MethodName::Ppo, MethodName::RpfPaper, MethodName::Rpf, MethodName::Orca];

    /// The name on the command line.
    pub const fn as_str(self) -> &'static str {
        match self {
            MethodName::Apf => "apf",
            MethodName::Ppo => "ppo",
            MethodName::Rpf => "rpf",
            MethodName::RpfPaper => "rpf-paper",
            MethodName::Orca => "orca",
        }
    }

    /// The kind of trained policy the method flies, if any: the one rule of which method
    /// needs which policy (the fleet file's default, the loader's kind check and the
    /// builder all ask here; a new method must answer, there is no default arm).
    pub const fn policy_kind(self) -> Option<PolicyKind> {
        match self {
            MethodName::Ppo => Some(PolicyKind::Turn),
            MethodName::Rpf | MethodName::RpfPaper => Some(PolicyKind::Gains),
            MethodName::Apf | MethodName::Orca => None,
        }
    }

    /// Whether the method needs a trained policy file.
    pub const fn needs_policy(self) -> bool {
        self.policy_kind().is_some()
    }
}

impl std::fmt::Display for MethodName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for MethodName {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        MethodName::ALL
            .into_iter()
            .find(|m| m.as_str() == s)
            .ok_or_else(|| format!("unknown method `{s}`: expected one of apf, ppo, rpf-paper, rpf, orca"))
    }
}
