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
//! Nothing here knows of Crazyflies, radios or Motive; nothing of those uses this.
//!
//! ```
//! use rpf_sim::kinematic::{Scenario, run_episode};
//! use rpf_planner::Orca;
//!
//! let scenario = Scenario::load("circle-8-r3").unwrap();
//! let episode = run_episode(&scenario, 0, &mut Orca::default(), false).unwrap();
//! assert_eq!(episode.metrics.robots, 8);
//! ```

mod episode;
pub mod scenario;
mod world;

pub use episode::{Episode, Metrics, run_episode};
pub use scenario::{Layout, Scenario, ScenarioError};
pub use world::World;
