//! The reinforced potential field (RPF) planner of Zhang, Zhu and Zhang, "Multi-Robot
//! Motion Planning: A Learning-Based Artificial Potential Field Solution" (arXiv
//! 2306.07647), and the baselines it is compared with.
//!
//! A robot flies at constant speed along the resultant of an artificial potential field:
//! attraction to its goal ([`apf`]), repulsion from the nearest obstacle surface
//! ([`geometry`]) and an inter-robot term. A small policy network ([`policy`]) sets the
//! two gains η and λ every tick from an embedding of what the robot senses
//! ([`observation`]), and soft wall-following ([`wall`]) replaces the sum near obstacles
//! where it would stall. [`method`] puts RPF, vanilla APF, vanilla PPO and ORCA behind one
//! trait; [`fleet_tick`] plans a whole fleet from one snapshot.
//!
//! What this crate does not do: no I/O on the tick path, no async, no threads, no clock.
//! A tick takes a snapshot and writes commands into a slice the caller owns, and the
//! RPF, APF and PPO ticks allocate nothing. No file I/O either: a policy is named by a
//! [`PolicySource`] (a file, or one of the [`Shipped`] ones) and flown as a [`FastPolicy`];
//! reading, writing and cross-checking ONNX files (with tract) is rpf-policy's, so that
//! this crate links no ONNX runtime.
//!
//! ```
//! use rpf_planner::{Apf, Command, FleetTick, Obstacle, Obstacles, Params, RobotState, Vec2};
//!
//! let params = Params::default();
//! let obstacles = Obstacles::new(vec![Obstacle::Circle { center: Vec2::new(2.0, 0.1), radius: 0.5 }]);
//! let goals = [Vec2::new(4.0, 0.0), Vec2::new(0.0, 0.0)];
//! let robots = [RobotState::facing(goals[1], goals[0]), RobotState::facing(goals[0], goals[1])];
//! let mut out = [Command::hold(&robots[0]); 2];
//! FleetTick::with_capacity(2).tick(&mut Apf::default(), &params, &obstacles, &robots, &goals, &mut out);
//! assert!((out[0].velocity.norm() - params.speed).abs() < 1e-12);
//! ```
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod apf;
pub mod fleet_tick;
pub mod geometry;
pub mod guidance;
pub mod method;
pub mod observation;
mod params;
pub mod policy;
pub mod shield;
mod situation;
/// A kinematic flight the tests of this crate and of rpf-policy share.
#[cfg(feature = "testkit")]
#[doc(hidden)]
pub mod testkit;
pub mod wall;

pub use fleet_tick::FleetTick;
pub use geometry::{Obstacle, Obstacles, Surface, Vec2};
pub use method::{
    Apf, BuildError, Command, Gains, Method, MethodBuilder, MethodName, Orca, OrcaOptions, Ppo, Rpf,
    RpfOptions, RpfPaper, Shielded, plan,
};
pub use observation::Observation;
pub use params::{MIN_DISTANCE, Params};
pub use policy::{
    Correlated, FastPolicy, PolicyKind, PolicySource, PolicyWeights, Sampling, SamplingError, Shipped,
};
pub use shield::{Shield, ShieldError, ShieldOptions};
pub use situation::{RobotState, Situation};
