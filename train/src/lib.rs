//! PPO training of the RPF policy (and of the paper's vanilla-PPO baseline), with export
//! to the planner's ONNX interface.
//!
//! Rollouts run the planner's allocation-free forward ([`rpf_planner::FastPolicy`]), so
//! training and flight use the same network code; candle computes only the gradient step.
//! The world is `rpf-sim`'s; progress is reported through an event callback, and the
//! caller decides how to show it.
//!
//! [`train`] runs [`TrainConfig`] (checked by [`TrainConfig::validate`]): episodes in
//! turn (`episode`: the noisy policy acts, the world steps, the `learner` updates the
//! actor and critic), a checkpoint every `checkpoint_every` episodes (`checkpoints`), each
//! flown noise-free on fixed layouts (`validation`) to keep the best as `best.onnx`.
//!
//! [`log_file`] writes and reads back the JSON-lines logs a caller keeps of the events;
//! [`curve`] draws the training curve of a log; [`recent`] keeps the means of the last
//! episodes for a progress display.
//!
//! Feature `clap` (default): [`clap::ValueEnum`] for the enumerated settings, so a command
//! line takes the names their serde form has.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

mod checkpoints;
mod config;
pub mod curve;
pub mod env;
mod episode;
mod error;
mod learner;
pub mod log_file;
mod net;
pub mod ppo;
pub mod recent;
pub mod score;
mod trainer;
mod validation;

pub use config::{ConfigError, TrainConfig, TrainMethod};
pub use env::{AfterArrival, Collision, CriticView, Progress, Reward, Terms};
pub use episode::EpisodeLog;
pub use error::TrainError;
pub use log_file::LogError;
pub use score::{PathReturn, path_return};
pub use trainer::{Event, TrainOutcome, arenas, train};
pub use validation::{Score, Validation};
