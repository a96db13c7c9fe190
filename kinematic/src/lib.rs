//! The kinematic multi-robot world the RPF paper trains and evaluates in, and its
//! scenarios.
//!
//! Robots are first-order point masses stepped synchronously (dt = 0.1 s) from one
//! snapshot; a robot collides with an obstacle below the safety radius r of its surface and
//! with another robot below 2r; it has arrived when its goal is within r, and then stays
//! put. [`Scenario`] describes a run (TOML files under `scenarios/`, the paper's four built
//! in by name), [`run_episode`] steps one with any [`rpf_planner::Method`] and returns the
//! paper's metrics and ours. Everything is deterministic for a given seed; only the
//! planner-time metric reads a clock.
//!
//! [`reward`] is the paper's reward: what a robot's step of an episode pays, and what
//! flown paths would have been paid ([`path_return`]); rpf-train trains with it, rpf-eval
//! scores every run with it.
//!
//! Nothing here knows of Crazyflies, radios, Motive or tokio: the crate's dependencies are
//! the planner, seeded random numbers, serde and TOML for scenario files, and rpf-files for
//! reading them, so the trainer and the evaluation build no radio stack. rpf-train,
//! rpf-eval and the binary depend on it; the simulated lab (rpf-sim) does not.
//!
//! ```
//! use rpf_kinematic::{Scenario, run_episode};
//! use rpf_planner::Orca;
//!
//! let scenario = Scenario::load("circle-8-r3").unwrap();
//! let episode = run_episode(&scenario, 0, &mut Orca::default(), false).unwrap();
//! assert_eq!(episode.metrics.robots, 8);
//! ```

#![forbid(unsafe_code)]
#![deny(missing_docs)]

mod episode;
pub mod reward;
pub mod scenario;
mod world;

pub use episode::{Episode, Metrics, run_episode};
pub use reward::{PathReturn, Reward, Terms, path_return};
pub use scenario::{Scenario, ScenarioError, ScenarioLayout};
pub use world::KinematicWorld;
