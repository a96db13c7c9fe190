//! Why an evaluation could not run.

use std::path::PathBuf;

use rpf_kinematic::ScenarioError;
use rpf_planner::method::UnknownGains;
use rpf_planner::{BuildError, MethodName, PolicySource, SamplingError, ShieldError};
use rpf_plot::PlotError;
use rpf_policy::PolicyError;

/// Why an evaluation could not run. [`EvalError::is_usage`] sorts the errors a user fixes by
/// changing what was asked for (bad settings, scenarios, policies) from those of the run
/// itself (the output folder, a failing episode).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EvalError {
    /// `--gains` names no way of reading the gains.
    #[error(transparent)]
    Gains(#[from] UnknownGains),
    /// `seeds` is 0.
    #[error("--seeds must be at least 1")]
    NoSeeds,
    /// `seeds` is above [`crate::MAX_SEEDS`].
    #[error("--seeds must be at most {}, is {given}", crate::MAX_SEEDS)]
    TooManySeeds {
        /// What was asked for.
        given: u64,
    },
    /// The correlation time of sampled gains is not a positive number of seconds up to an
    /// hour.
    #[error("--correlation must be a positive time in seconds, at most 3600, is {given}")]
    Correlation {
        /// What was asked for.
        given: f64,
    },
    /// A scenario, family or suite could not be found or laid out (the error names it).
    #[error(transparent)]
    Scenario(ScenarioError),
    /// A policy could not be loaded, or is of the wrong kind (the error names the file).
    #[error(transparent)]
    Policy(#[from] PolicyError),
    /// Sampled gains with a policy that records no noise.
    #[error("{policy}: {source}; fly its mean with --gains mean")]
    NoNoise {
        /// The policy.
        policy: PolicySource,
        /// Why.
        source: SamplingError,
    },
    /// No method was left to run.
    #[error("no method to run")]
    NoMethod,
    /// The output folder could not be made.
    #[error("creating {}", path.display())]
    Create {
        /// The folder.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A result file could not be written.
    #[error("writing {}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A trajectory plot could not be drawn.
    #[error("writing {}", path.display())]
    Plot {
        /// The plot's file.
        path: PathBuf,
        /// Why.
        source: PlotError,
    },
    /// A run's planner could not be built (settings checked before the first run make this
    /// a bug, not bad input).
    #[error("building {method} for seed {seed}")]
    Build {
        /// The method.
        method: MethodName,
        /// The run's seed.
        seed: u64,
        /// Why.
        source: BuildError,
    },
    /// The safety layer `shield` puts under every method refused the scenario's tick.
    #[error("--shield")]
    Shield(#[source] ShieldError),
    /// A run failed.
    #[error("scenario {family} with {method}, seed {seed}")]
    Episode {
        /// The family (or scenario) it belongs to.
        family: String,
        /// The method.
        method: MethodName,
        /// The seed.
        seed: u64,
        /// Why.
        source: ScenarioError,
    },
}

impl EvalError {
    /// Whether the error is in what was asked for (the command line's exit code 2), not in
    /// the run itself.
    pub fn is_usage(&self) -> bool {
        matches!(
            self,
            EvalError::NoSeeds
                | EvalError::Gains(_)
                | EvalError::TooManySeeds { .. }
                | EvalError::Correlation { .. }
                | EvalError::Scenario(_)
                | EvalError::Policy(_)
                | EvalError::NoNoise { .. }
                | EvalError::NoMethod
        )
    }
}
