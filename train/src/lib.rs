//! PPO training of the RPF policy (and of the paper's vanilla-PPO baseline), with export
//! to the planner's ONNX interface.
//!
//! Rollouts run the planner's allocation-free forward ([`rpf_planner::FastPolicy`]), so
//! training and flight use the same network code; candle computes only the gradient step.
//! The world and the reward are rpf-kinematic's (the reward's settings are re-exported
//! here, as [`TrainConfig`]'s fields name them); progress is reported through an event
//! callback, and the caller decides how to show it.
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
//!
//! Feature `learner` (default): the training itself, everything that needs candle
//! ([`train`], its checkpoints, validation and logs: `curve`, `log_file`, `recent`).
//! Without it the crate is the settings ([`TrainConfig`]), the training environment
//! ([`env`](mod@env)) and the PPO arithmetic ([`ppo`]): candle is most of a cold build, and the
//! flight binary, which never trains, leaves it out (`rpf` builds the learner only with its
//! `train` feature).
#![forbid(unsafe_code)]
#![deny(missing_docs)]

#[cfg(feature = "clap")]
pub mod args;
#[cfg(feature = "learner")]
mod checkpoints;
mod config;
#[cfg(feature = "learner")]
pub mod curve;
pub mod env;
#[cfg(feature = "learner")]
mod episode;
mod error;
#[cfg(feature = "learner")]
mod learner;
#[cfg(feature = "learner")]
pub mod log_file;
#[cfg(feature = "learner")]
mod net;
pub mod ppo;
#[cfg(feature = "learner")]
pub mod recent;
#[cfg(feature = "learner")]
mod trainer;
#[cfg(feature = "learner")]
mod validation;

pub use config::{ConfigError, TrainConfig, TrainMethod};
pub use env::CriticView;
#[cfg(feature = "learner")]
pub use episode::EpisodeLog;
pub use error::TrainError;
#[cfg(feature = "learner")]
pub use log_file::LogError;
pub use rpf_kinematic::reward::{AfterArrival, Collision, ProgressTerm, Reward, Terms};
#[cfg(feature = "learner")]
pub use trainer::{TrainEvent, TrainOutcome, arenas, train};
#[cfg(feature = "learner")]
pub use validation::{Score, Validation};
