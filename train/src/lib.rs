//! PPO training of the RPF policy (and of the paper's vanilla-PPO baseline), with export
//! to the planner's ONNX interface.
//!
//! Rollouts run the planner's allocation-free forward ([`rpf_planner::FastPolicy`]), so
//! training and flight use the same network code; candle computes only the gradient step.
//! The world is `rpf-sim`'s; progress is reported through an event callback, and the
//! caller decides how to show it.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod env;
mod net;
pub mod ppo;
pub mod score;
mod trainer;

use std::path::PathBuf;

pub use env::{AfterArrival, Collision, CriticView, Progress, Reward, Terms};
pub use score::{PathReturn, path_return};
pub use trainer::{
    EpisodeLog, Event, Score, TrainConfig, TrainMethod, TrainOutcome, Validation, arenas, train,
};

/// Why training stopped.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TrainError {
    /// A tensor operation failed.
    #[error("tensor operation: {0}")]
    Tensor(#[from] candle_core::Error),
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A checkpoint is unusable.
    #[error("{}: {reason}", path.display())]
    Checkpoint {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// A scenario could not be laid out.
    #[error(transparent)]
    Scenario(#[from] rpf_sim::ScenarioError),
    /// The settings are unusable.
    #[error("{0}")]
    Config(String),
    /// The policy could not be exported.
    #[error(transparent)]
    Policy(#[from] rpf_planner::PolicyError),
}
