//! Why training stops.

use std::path::PathBuf;

use crate::config::ConfigError;

/// Why training stopped.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TrainError {
    /// A tensor operation failed.
    #[cfg(feature = "learner")]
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
    Scenario(#[from] rpf_kinematic::ScenarioError),
    /// The settings are unusable ([`TrainConfig::validate`](crate::TrainConfig::validate)).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The policy could not be exported.
    #[error(transparent)]
    Policy(#[from] rpf_policy::PolicyError),
}
