//! `rpf eval`'s flags, beside the [`Settings`] they fill.

use std::path::PathBuf;

use clap::builder::{PossibleValue, PossibleValuesParser};
use rpf_planner::{Correlated, Gains, MethodName};

use crate::{EvalError, Settings};

/// Arguments of `rpf eval`.
#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// A built-in scenario (circle-8-r3, circle-8-r8, swap-6-r2, arena-dense-6, …), a
    /// family name (circle-24-r8, door-6-w1.2, …; docs/results.md, "Scenario families") or
    /// a scenario TOML file; repeat for several. Default: the paper's four built-ins.
    #[arg(long = "scenario", value_name = "NAME|FILE")]
    scenarios: Vec<String>,
    /// A suite of scenarios and families: paper, generalisation, validation or smoke
    /// (docs/results.md); its members run first, then any --scenario.
    #[arg(long, value_name = "NAME")]
    suite: Option<String>,
    /// A planner: apf, ppo, rpf-paper (the paper's method), rpf (the product's planner:
    /// the paper's with goal relief, unsticking and the safety layer) or orca; repeat for
    /// several. Default: all five.
    #[arg(long = "method", value_name = "METHOD")]
    methods: Vec<MethodName>,
    /// Seeds per scenario and method (0, 1, …, N−1). Default: the suite's (20 for paper,
    /// generalisation and validation), else 20.
    #[arg(long, value_name = "N")]
    seeds: Option<u64>,
    /// The RPF policy (ONNX, docs/policy-onnx.md). Default: the shipped models/rpf.onnx,
    /// built into rpf.
    #[arg(long, value_name = "FILE")]
    policy: Option<PathBuf>,
    /// The vanilla PPO policy (ONNX, kind `turn`). Default: the shipped models/ppo.onnx,
    /// built into rpf.
    #[arg(long, value_name = "FILE")]
    ppo_policy: Option<PathBuf>,
    /// How RPF reads its gains from the policy: `sampled` draws them from the Gaussian the
    /// policy was trained with, correlated in time, one stream per robot and seed; `mean`
    /// takes the network's mean (docs/rpf.md, "Sampled gains").
    #[arg(long, default_value = "sampled", value_parser = gains_names())]
    gains: String,
    /// Correlation time of sampled gains, s.
    #[arg(long, default_value_t = Correlated::DEFAULT_CORRELATION_S, value_name = "S")]
    correlation: f64,
    /// Put the safety layer (docs/rpf.md, "The safety layer") under every method, to
    /// compare them with it; `rpf` always has it.
    #[arg(long)]
    shield: bool,
    /// Output directory.
    #[arg(long, default_value = "out/eval", value_name = "DIR")]
    pub out: PathBuf,
}

/// `--gains`: rpf-planner's names of [`Gains`], each with its help line.
fn gains_names() -> PossibleValuesParser {
    PossibleValuesParser::new(Gains::NAMES.map(|name| {
        let help = match name {
            "sampled" => "Draws from the policy's Gaussian, correlated in time",
            _ => "The network's mean",
        };
        PossibleValue::new(name).help(help)
    }))
}

impl EvalArgs {
    /// The flags as the sweep's settings. `--correlation` is checked even with `--gains
    /// mean`, which does not use it, so that a typo there is not silently ignored; `--seeds`
    /// is checked first, as the sweep checks it.
    pub fn settings(&self) -> Result<Settings, EvalError> {
        let seeds = crate::check_seeds(self.seeds)?;
        let correlation_s = crate::check_correlation(self.correlation)?;
        let gains = Gains::from_name(&self.gains, correlation_s, 0)?;
        Ok(Settings {
            scenarios: self.scenarios.clone(),
            suite: self.suite.clone(),
            methods: self.methods.clone(),
            seeds,
            policy: self.policy.clone(),
            ppo_policy: self.ppo_policy.clone(),
            gains,
            shield: self.shield,
        })
    }
}
