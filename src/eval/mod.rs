//! `rpf eval`: every scenario × method × seed, into `results.json`, `results.md` and one
//! trajectory SVG per scenario × method.

mod plot;
mod report;

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use rpf_planner::{
    Apf, Correlated, FastPolicy, Method, MethodName, Orca, OrcaOptions, PolicyError, PolicyKind, Ppo, Rpf,
    Sampling, SamplingError, load_policy,
};
use rpf_sim::{Scenario, run_episode};
use rpf_train::{TrainConfig, TrainMethod, path_return};

use crate::UsageError;
pub use report::Record;

/// Where `rpf eval` looks for the RPF policy when `--policy` is not given.
pub const DEFAULT_RPF_POLICY: &str = "models/rpf.onnx";
/// Where `rpf eval` looks for the vanilla PPO policy when `--ppo-policy` is not given.
pub const DEFAULT_PPO_POLICY: &str = "models/ppo.onnx";

/// Arguments of `rpf eval`.
#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// A built-in scenario (circle-8-r3, circle-8-r8, swap-6-r2, arena-dense-6) or a
    /// scenario TOML file; repeat for several. Default: the four built-ins.
    #[arg(long = "scenario", value_name = "NAME|FILE")]
    scenarios: Vec<String>,
    /// A planner: apf, ppo, rpf or orca; repeat for several. Default: all four, skipping
    /// (with a note) those whose policy file does not exist yet.
    #[arg(long = "method", value_name = "METHOD")]
    methods: Vec<MethodName>,
    /// Seeds per scenario and method (0, 1, …, N−1).
    #[arg(long, default_value_t = 20, value_name = "N")]
    seeds: u64,
    /// The RPF policy (ONNX, docs/policy-onnx.md). Default: models/rpf.onnx.
    #[arg(long, value_name = "FILE")]
    policy: Option<PathBuf>,
    /// The vanilla PPO policy (ONNX, kind `turn`). Default: models/ppo.onnx.
    #[arg(long, value_name = "FILE")]
    ppo_policy: Option<PathBuf>,
    /// How RPF reads its gains from the policy: `sampled` draws them from the Gaussian the
    /// policy was trained with, correlated in time, one stream per robot and seed; `mean`
    /// takes the network's mean (docs/rpf.md, "Sampled gains").
    #[arg(long, value_enum, default_value_t = Gains::Sampled)]
    gains: Gains,
    /// Correlation time of sampled gains, s.
    #[arg(long, default_value_t = Correlated::DEFAULT_CORRELATION_S, value_name = "S")]
    correlation: f64,
    /// Output directory.
    #[arg(long, default_value = "out/eval", value_name = "DIR")]
    out: PathBuf,
}

/// `--gains`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Gains {
    /// Draws from the policy's Gaussian, correlated in time.
    Sampled,
    /// The network's mean.
    Mean,
}

/// Runs `rpf eval`.
pub fn run(args: &EvalArgs) -> anyhow::Result<ExitCode> {
    if args.seeds == 0 {
        return Err(UsageError("--seeds must be at least 1".into()).into());
    }
    if !(args.correlation.is_finite() && args.correlation > 0.0) {
        return Err(UsageError(format!(
            "--correlation must be a positive time in seconds, is {}",
            args.correlation
        ))
        .into());
    }
    let scenarios = load_scenarios(&args.scenarios)?;
    let planners = Planners::resolve(args)?;
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;

    let total = scenarios.len() as u64 * planners.methods.len() as u64 * args.seeds;
    let bar = ProgressBar::new(total).with_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} runs, ETA {eta} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    // Every run is also scored as `rpf train` would pay it, with the default settings.
    let train = TrainConfig::paper(TrainMethod::Rpf);
    let reward = train.reward();
    let mut records = Vec::with_capacity(total as usize);
    for scenario in &scenarios {
        for &method in &planners.methods {
            bar.set_message(format!("{} × {method}", scenario.name));
            for seed in 0..args.seeds {
                let mut planner = planners.build(method, seed, scenario.dt)?;
                // Paths are kept for scoring under the training reward; the first seed's run
                // is also plotted.
                let episode = run_episode(scenario, seed, planner.as_mut(), true)
                    .with_context(|| format!("scenario {} with {method}, seed {seed}", scenario.name))?;
                let paid = path_return(&episode.layout, &episode.paths, &reward, scenario.dt, train.steps);
                if seed == 0 {
                    let path = args.out.join(format!("{}-{method}.svg", scenario.name));
                    plot::trajectories(&path, scenario, method, seed, &episode)
                        .map_err(|e| anyhow::anyhow!("writing {}: {e}", path.display()))?;
                }
                records.push(Record::new(scenario, method, seed, &episode.metrics, &paid));
                bar.inc(1);
            }
        }
    }
    bar.finish_and_clear();

    let json = args.out.join("results.json");
    report::write_json(&json, &records).with_context(|| format!("writing {}", json.display()))?;
    let md = args.out.join("results.md");
    let command: Vec<String> = std::env::args().skip(1).collect();
    let table = report::markdown(&records, &planners.describe(), &format!("rpf {}", command.join(" ")));
    std::fs::write(&md, &table).with_context(|| format!("writing {}", md.display()))?;
    println!("{table}");
    println!(
        "wrote {}, {} and {} trajectory plots",
        json.display(),
        md.display(),
        scenarios.len() * planners.methods.len()
    );
    Ok(ExitCode::SUCCESS)
}

fn load_scenarios(names: &[String]) -> anyhow::Result<Vec<Scenario>> {
    if names.is_empty() {
        return Ok(Scenario::evaluation());
    }
    names.iter().map(|n| Scenario::load(n).map_err(|e| UsageError(e.to_string()).into())).collect()
}

/// The methods to run and the policies they need.
struct Planners {
    methods: Vec<MethodName>,
    rpf: Option<(PathBuf, Arc<FastPolicy>)>,
    ppo: Option<(PathBuf, Arc<FastPolicy>)>,
    /// RPF's `--gains` and `--correlation`.
    gains: Gains,
    correlation_s: f64,
}

impl Planners {
    fn resolve(args: &EvalArgs) -> anyhow::Result<Self> {
        let explicit = !args.methods.is_empty();
        let mut methods = if explicit { args.methods.clone() } else { MethodName::ALL.to_vec() };
        methods.sort();
        methods.dedup();
        let mut planners = Planners {
            methods: Vec::new(),
            rpf: None,
            ppo: None,
            gains: args.gains,
            correlation_s: args.correlation,
        };
        for m in methods {
            let (given, default, kind) = match m {
                MethodName::Rpf => (&args.policy, DEFAULT_RPF_POLICY, PolicyKind::Gains),
                MethodName::Ppo => (&args.ppo_policy, DEFAULT_PPO_POLICY, PolicyKind::Turn),
                MethodName::Apf | MethodName::Orca => {
                    planners.methods.push(m);
                    continue;
                }
            };
            let path = given.clone().unwrap_or_else(|| PathBuf::from(default));
            if given.is_none() && !path.exists() {
                let flag = if m == MethodName::Rpf { "--policy" } else { "--ppo-policy" };
                let why = format!(
                    "method {m} needs a trained policy and {} does not exist yet (train one with `rpf train`, \
                     or pass {flag} FILE)",
                    path.display()
                );
                if explicit {
                    return Err(UsageError(why).into());
                }
                eprintln!("note: skipping {why}");
                continue;
            }
            let policy = open_policy(&path, kind)?;
            if m == MethodName::Rpf && args.gains == Gains::Sampled && policy.log_std().is_none() {
                // Refused here, before any run, rather than in the first one.
                let e = SamplingError::NoNoise;
                return Err(
                    UsageError(format!("{}: {e}; fly its mean with --gains mean", path.display())).into()
                );
            }
            match m {
                MethodName::Rpf => planners.rpf = Some((path, policy)),
                _ => planners.ppo = Some((path, policy)),
            }
            planners.methods.push(m);
        }
        if planners.methods.is_empty() {
            return Err(UsageError("no method to run".into()).into());
        }
        Ok(planners)
    }

    /// The planner of one run: `seed` also seeds RPF's sampled gains, for a scenario that
    /// ticks every `tick_s`.
    fn build(&self, method: MethodName, seed: u64, tick_s: f64) -> anyhow::Result<Box<dyn Method>> {
        let policy = |p: &Option<(PathBuf, Arc<FastPolicy>)>| match p {
            Some((_, policy)) => policy.clone(),
            None => unreachable!("resolve() loads a policy for every method that needs one"),
        };
        Ok(match method {
            MethodName::Apf => Box::new(Apf::default()),
            MethodName::Orca => Box::new(Orca::new(OrcaOptions::default())),
            // The kinds were checked at load, so these constructors cannot fail.
            MethodName::Rpf => {
                let policy = policy(&self.rpf);
                let sampling = match self.gains {
                    Gains::Mean => Sampling::Mean,
                    Gains::Sampled => Sampling::Correlated(
                        Correlated::new(policy.log_std(), self.correlation_s, tick_s, seed)
                            .context("sampled RPF gains")?,
                    ),
                };
                Box::new(Rpf::with_sampling(policy, sampling).unwrap_or_else(|e| unreachable!("{e}")))
            }
            MethodName::Ppo => Box::new(Ppo::new(policy(&self.ppo)).unwrap_or_else(|e| unreachable!("{e}"))),
        })
    }

    /// One line per method on how it was configured, for the report.
    fn describe(&self) -> Vec<String> {
        let o = OrcaOptions::default();
        let apf = Apf::default();
        self.methods
            .iter()
            .map(|m| match m {
                MethodName::Apf => {
                    format!("apf: vanilla APF, η = {}, λ = {}, no wall-following", apf.eta, apf.lambda)
                }
                MethodName::Orca => format!(
                    "orca: dodgy_2d ORCA, time horizon {} s, obstacle horizon {} s, neighbours within d_r, \
                     circles as circumscribed {}-gons",
                    o.time_horizon, o.obstacle_time_horizon, o.circle_sides
                ),
                MethodName::Rpf => {
                    let (path, policy) = match &self.rpf {
                        Some((path, policy)) => (path.display().to_string(), policy.log_std()),
                        None => ("?".into(), None),
                    };
                    match (self.gains, policy) {
                        (Gains::Sampled, Some(log_std)) => format!(
                            "rpf: policy {path}, gains sampled from its Gaussian (σ = {:.3}, {:.3} on the raw \
                             outputs), correlated over {} s",
                            log_std[0].exp(),
                            log_std[1].exp(),
                            self.correlation_s
                        ),
                        _ => format!("rpf: policy {path}, gains its mean"),
                    }
                }
                MethodName::Ppo => {
                    format!("ppo: policy {}", self.ppo.as_ref().map_or(Path::new("?"), |p| &p.0).display())
                }
            })
            .collect()
    }
}

fn open_policy(path: &Path, kind: PolicyKind) -> anyhow::Result<Arc<FastPolicy>> {
    let loaded = load_policy(path).map_err(|e| UsageError(e.to_string()))?;
    if loaded.weights.kind != kind {
        let e = PolicyError::WrongKind {
            path: path.to_owned(),
            expected: kind.name(),
            found: loaded.weights.kind.name(),
        };
        return Err(UsageError(e.to_string()).into());
    }
    Ok(Arc::new(loaded.fast))
}
