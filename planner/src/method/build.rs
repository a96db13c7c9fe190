//! A method built from its name: the one place that knows which policy, gains and options
//! each [`MethodName`] takes, so that the station's `[planner]` and `rpf eval --method`
//! build the same planner from the same settings.

use std::sync::Arc;

use super::{Apf, KindMismatch, Method, MethodName, Orca, OrcaOptions, Ppo, Rpf, RpfOptions, RpfPaper};
use crate::policy::{Correlated, FastPolicy, Sampling, SamplingError};
use crate::shield::ShieldError;

/// How `rpf` and `rpf-paper` read their gains from the policy (docs/rpf.md, "Sampled
/// gains"): `[planner] gains` in `fleet.toml`, `--gains` of `rpf eval`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Gains {
    /// Drawn from the Gaussian the policy was trained with, correlated over
    /// `correlation_s`; robot i draws from stream i of `seed`.
    Sampled {
        /// Correlation time, s.
        correlation_s: f64,
        /// The seed of the robots' streams.
        seed: u64,
    },
    /// The network's mean.
    Mean,
}

impl Default for Gains {
    /// Sampled, correlated over [`Correlated::DEFAULT_CORRELATION_S`], seed 0: how the
    /// policy was trained to be flown.
    fn default() -> Self {
        Gains::Sampled { correlation_s: Correlated::DEFAULT_CORRELATION_S, seed: 0 }
    }
}

/// A `gains` name that is neither `sampled` nor `mean`.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown gains `{0}`: expected sampled or mean")]
pub struct UnknownGains(pub String);

impl Gains {
    /// The names a fleet file and the command line accept, [`Gains::name`] of each kind.
    pub const NAMES: [&'static str; 2] = ["sampled", "mean"];

    /// `sampled` or `mean`.
    pub const fn name(&self) -> &'static str {
        match self {
            Gains::Sampled { .. } => "sampled",
            Gains::Mean => "mean",
        }
    }

    /// The gains called `name`; `correlation_s` and `seed` matter only to `sampled`.
    pub fn from_name(name: &str, correlation_s: f64, seed: u64) -> Result<Gains, UnknownGains> {
        match name {
            "sampled" => Ok(Gains::Sampled { correlation_s, seed }),
            "mean" => Ok(Gains::Mean),
            other => Err(UnknownGains(other.to_owned())),
        }
    }

    /// The same gains with the robots' streams drawn from `seed` (an evaluation seeds each
    /// run's draws with the run's seed); `mean` has nothing to seed.
    #[must_use]
    pub fn with_seed(self, seed: u64) -> Gains {
        match self {
            Gains::Sampled { correlation_s, .. } => Gains::Sampled { correlation_s, seed },
            Gains::Mean => Gains::Mean,
        }
    }

    /// How a planner ticking every `tick_s` samples `policy` with these gains.
    pub fn sampling(&self, policy: &FastPolicy, tick_s: f64) -> Result<Sampling, SamplingError> {
        Ok(match *self {
            Gains::Mean => Sampling::Mean,
            Gains::Sampled { correlation_s, seed } => {
                Sampling::Correlated(Correlated::new(policy.log_std(), correlation_s, tick_s, seed)?)
            }
        })
    }
}

/// Why [`MethodBuilder::build`] could not build the method.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BuildError {
    /// A method that needs a policy was given none.
    #[error("method {0} needs a trained policy and none was given")]
    NoPolicy(MethodName),
    /// The policy is of the other kind (a `turn` policy for `rpf`, a `gains` one for `ppo`).
    #[error(transparent)]
    Kind(#[from] KindMismatch),
    /// Sampled gains with a policy that records no noise, or times out of range.
    #[error(transparent)]
    Sampling(#[from] SamplingError),
    /// The product planner's safety layer refused the tick length.
    #[error(transparent)]
    Shield(#[from] ShieldError),
}

/// Builds the planner a [`MethodName`] stands for, with the settings each method reads:
/// `apf` its fixed gains, `orca` its options, `rpf-paper` the policy and [`Gains`], `rpf`
/// those and [`RpfOptions`], `ppo` the policy. Settings a method does not read are ignored,
/// so one builder serves a sweep over every method.
///
/// ```
/// use rpf_planner::{Gains, MethodBuilder, MethodName};
///
/// let mut b = MethodBuilder::new(MethodName::Apf, 0.1);
/// b.gains(Gains::Mean); // ignored by apf
/// assert!(b.build(None).is_ok());
/// assert!(MethodBuilder::new(MethodName::Rpf, 0.1).build(None).is_err()); // needs a policy
/// ```
#[derive(Clone, Debug)]
pub struct MethodBuilder {
    method: MethodName,
    tick_s: f64,
    gains: Gains,
    apf: Apf,
    orca: OrcaOptions,
    rpf: RpfOptions,
}

impl MethodBuilder {
    /// `method` for a planner that ticks every `tick_s`, with the defaults: sampled
    /// [`Gains`], the paper's APF gains, [`OrcaOptions::default`] and
    /// [`RpfOptions::default`] stepped at `tick_s`.
    pub fn new(method: MethodName, tick_s: f64) -> Self {
        MethodBuilder {
            method,
            tick_s,
            gains: Gains::default(),
            apf: Apf::default(),
            orca: OrcaOptions::default(),
            rpf: RpfOptions::default().with_step(tick_s),
        }
    }

    /// How `rpf` and `rpf-paper` read their gains.
    pub fn gains(&mut self, gains: Gains) -> &mut Self {
        self.gains = gains;
        self
    }

    /// `apf`'s fixed gains.
    pub fn apf(&mut self, apf: Apf) -> &mut Self {
        self.apf = apf;
        self
    }

    /// `orca`'s options.
    pub fn orca(&mut self, options: OrcaOptions) -> &mut Self {
        self.orca = options;
        self
    }

    /// `rpf`'s goal relief, unsticking and safety layer.
    pub fn rpf(&mut self, options: RpfOptions) -> &mut Self {
        self.rpf = options;
        self
    }

    /// The method, ready to tick. `policy` is the trained policy for `rpf`, `rpf-paper`
    /// (kind `gains`) and `ppo` (kind `turn`); `apf` and `orca` ignore it.
    pub fn build(&self, policy: Option<Arc<FastPolicy>>) -> Result<Box<dyn Method + Send>, BuildError> {
        let policy = || policy.clone().ok_or(BuildError::NoPolicy(self.method));
        Ok(match self.method {
            MethodName::Apf => Box::new(self.apf),
            MethodName::Orca => Box::new(Orca::new(self.orca)),
            MethodName::Rpf | MethodName::RpfPaper => {
                let policy = policy()?;
                let sampling = self.gains.sampling(&policy, self.tick_s)?;
                let paper = RpfPaper::with_sampling(policy, sampling)?;
                if self.method == MethodName::RpfPaper {
                    Box::new(paper)
                } else {
                    Box::new(Rpf::new(paper, self.rpf)?)
                }
            }
            MethodName::Ppo => Box::new(Ppo::new(policy()?)?),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::{PolicyKind, PolicyWeights};

    fn policy(kind: PolicyKind, noise: bool) -> Option<Arc<FastPolicy>> {
        let mut w = PolicyWeights::random(kind, 3);
        w.log_std = noise.then_some([-1.5, -1.5]);
        Some(Arc::new(FastPolicy::new(&w)))
    }

    #[test]
    fn gains_by_name() {
        assert_eq!(Gains::from_name("mean", 1.0, 2), Ok(Gains::Mean));
        assert_eq!(Gains::from_name("sampled", 1.0, 2), Ok(Gains::Sampled { correlation_s: 1.0, seed: 2 }));
        assert!(Gains::from_name("noisy", 1.0, 2).unwrap_err().to_string().contains("`noisy`"));
        for g in [Gains::default(), Gains::Mean] {
            assert_eq!(Gains::from_name(g.name(), 5.0, 0), Ok(g));
            assert!(Gains::NAMES.contains(&g.name()));
        }
        assert_eq!(Gains::default().with_seed(7), Gains::Sampled { correlation_s: 5.0, seed: 7 });
        assert_eq!(Gains::Mean.with_seed(7), Gains::Mean);
    }

    #[test]
    fn every_method_builds_with_the_policy_it_needs() {
        for m in MethodName::ALL {
            let kind = m.policy_kind().unwrap_or(PolicyKind::Gains);
            let b = MethodBuilder::new(m, 0.1);
            assert!(b.build(policy(kind, true)).is_ok(), "{m}");
            assert_eq!(b.build(None).is_ok(), !m.needs_policy(), "{m} without a policy");
        }
    }

    #[test]
    fn a_wrong_or_noiseless_policy_is_refused() {
        let b = MethodBuilder::new(MethodName::Ppo, 0.1);
        assert!(matches!(b.build(policy(PolicyKind::Gains, true)), Err(BuildError::Kind(_))));
        let mut b = MethodBuilder::new(MethodName::Rpf, 0.1);
        let e = b.build(policy(PolicyKind::Gains, false)).err();
        assert!(matches!(e, Some(BuildError::Sampling(SamplingError::NoNoise))), "{e:?}");
        assert!(b.gains(Gains::Mean).build(policy(PolicyKind::Gains, false)).is_ok());
    }
}
