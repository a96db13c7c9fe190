//! `rpf eval`: every scenario (or family) × method × seed, into `results.json`,
//! `results.md` (a table per family) and one trajectory SVG per scenario × method.

mod plot;
mod report;

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use rpf_planner::{
    Apf, Correlated, FastPolicy, Method, MethodName, Orca, OrcaOptions, PolicyError, PolicyKind,
    PolicySource, Ppo, Rpf, RpfOptions, RpfPaper, Sampling, SamplingError, ShieldOptions, Shielded, Shipped,
};
use rpf_sim::scenario::{Source, Suite};
use rpf_sim::{Scenario, run_episode};
use rpf_train::{TrainConfig, TrainMethod, path_return};

use crate::UsageError;
pub use report::Record;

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
    #[arg(long, value_enum, default_value_t = Gains::Sampled)]
    gains: Gains,
    /// Correlation time of sampled gains, s.
    #[arg(long, default_value_t = Correlated::DEFAULT_CORRELATION_S, value_name = "S")]
    correlation: f64,
    /// Put the safety layer (docs/rpf.md, "The safety layer") under every method, to
    /// compare them with it; `rpf` always has it.
    #[arg(long)]
    shield: bool,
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
    if args.seeds == Some(0) {
        return Err(UsageError("--seeds must be at least 1".into()).into());
    }
    // Every run is laid out before the first flies: a bound keeps that allocation sane.
    if let Some(n) = args.seeds.filter(|n| *n > MAX_SEEDS) {
        return Err(UsageError(format!("--seeds must be at most {MAX_SEEDS}, is {n}")).into());
    }
    if !(args.correlation.is_finite() && args.correlation > 0.0 && args.correlation <= 3600.0) {
        return Err(UsageError(format!(
            "--correlation must be a positive time in seconds, at most 3600, is {}",
            args.correlation
        ))
        .into());
    }
    let (sources, suite) = load_sources(args)?;
    let seeds = args.seeds.or(suite.map(|s| s.seeds)).unwrap_or(DEFAULT_SEEDS);
    let families = lay_out(&sources, seeds)?;
    let planners = Planners::resolve(args)?;
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;

    let records = run_all(args, &families, &planners)?;
    let json = args.out.join("results.json");
    report::write_json(&json, &records).with_context(|| format!("writing {}", json.display()))?;
    let md = args.out.join("results.md");
    let command: Vec<String> = std::env::args().skip(1).collect();
    let described: Vec<(String, String)> =
        families.iter().map(|f| (f.name.clone(), f.runs[0].description.clone())).collect();
    let table = report::markdown(
        &records,
        &planners.describe(),
        &format!("rpf {}", command.join(" ")),
        suite.map(|s| s.name),
        &described,
    );
    std::fs::write(&md, &table).with_context(|| format!("writing {}", md.display()))?;
    println!("{table}");
    println!(
        "wrote {}, {} and {} trajectory plots",
        json.display(),
        md.display(),
        families.len() * planners.methods.len()
    );
    Ok(ExitCode::SUCCESS)
}

/// The most seeds `--seeds` takes.
const MAX_SEEDS: u64 = 100_000;

/// Seeds per scenario and method without `--seeds` or `--suite`.
const DEFAULT_SEEDS: u64 = 20;

/// A scenario or family with the scenario of every seed laid out.
struct Laid {
    /// The name its results are filed under.
    name: String,
    /// `runs[seed]`.
    runs: Vec<Scenario>,
}

/// The suite's members, then every `--scenario`; the paper's four without either.
fn load_sources(args: &EvalArgs) -> anyhow::Result<(Vec<Source>, Option<&'static Suite>)> {
    let usage = |e: rpf_sim::ScenarioError| anyhow::Error::from(UsageError(e.to_string()));
    let suite = args.suite.as_deref().map(Suite::find).transpose().map_err(usage)?;
    let mut names: Vec<&str> = suite.map(|s| s.members.to_vec()).unwrap_or_default();
    names.extend(args.scenarios.iter().map(String::as_str));
    if names.is_empty() {
        names.extend(rpf_sim::scenario::EVALUATION);
    }
    let mut sources: Vec<Source> = Vec::with_capacity(names.len());
    for n in names {
        let s = Source::resolve(n).map_err(usage)?;
        if !sources.iter().any(|o| o.name() == s.name()) {
            sources.push(s);
        }
    }
    Ok((sources, suite))
}

/// Lays out every run before the first, so that a family that cannot draw a passable
/// layout for some seed is refused as bad input at once, not after hours of runs.
fn lay_out(sources: &[Source], seeds: u64) -> anyhow::Result<Vec<Laid>> {
    sources
        .iter()
        .map(|s| {
            let runs = (0..seeds).map(|seed| s.instance(seed)).collect::<Result<Vec<_>, _>>();
            let runs = runs.map_err(|e| UsageError(e.to_string()))?;
            Ok(Laid { name: s.name().to_owned(), runs })
        })
        .collect()
}

/// Every family × method × seed, with a progress bar.
fn run_all(args: &EvalArgs, families: &[Laid], planners: &Planners) -> anyhow::Result<Vec<Record>> {
    let runs: usize = families.iter().map(|f| f.runs.len()).sum();
    let total = runs * planners.methods.len();
    let bar = ProgressBar::new(total as u64).with_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} runs, ETA {eta} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    // Every run is also scored as `rpf train` would pay it, with the default settings.
    let train = TrainConfig::paper(TrainMethod::Rpf);
    let reward = train.reward();
    let mut records = Vec::with_capacity(total);
    for family in families {
        for &method in &planners.methods {
            bar.set_message(format!("{} × {method}", family.name));
            for (seed, scenario) in (0u64..).zip(&family.runs) {
                let mut planner = planners.build(method, seed, scenario.dt)?;
                // Paths are kept for scoring under the training reward; the first seed's run
                // is also plotted.
                let episode = run_episode(scenario, seed, planner.as_mut(), true)
                    .with_context(|| format!("scenario {} with {method}, seed {seed}", family.name))?;
                let paid = path_return(&episode.layout, &episode.paths, &reward, scenario.dt, train.steps);
                if seed == 0 {
                    let path = args.out.join(format!("{}-{method}.svg", family.name));
                    plot::trajectories(&path, scenario, method, seed, &episode)
                        .map_err(|e| anyhow::anyhow!("writing {}: {e}", path.display()))?;
                }
                records.push(Record::new(&family.name, scenario, method, seed, &episode.metrics, &paid));
                bar.inc(1);
            }
        }
    }
    bar.finish_and_clear();
    Ok(records)
}

/// The methods to run and the policies they need.
struct Planners {
    methods: Vec<MethodName>,
    rpf: Option<(PolicySource, Arc<FastPolicy>)>,
    ppo: Option<(PolicySource, Arc<FastPolicy>)>,
    /// RPF's `--gains` and `--correlation`.
    gains: Gains,
    correlation_s: f64,
    /// `--shield`.
    shield: bool,
}

impl Planners {
    fn resolve(args: &EvalArgs) -> anyhow::Result<Self> {
        let mut methods =
            if args.methods.is_empty() { MethodName::ALL.to_vec() } else { args.methods.clone() };
        methods.sort();
        methods.dedup();
        let mut planners = Planners {
            methods: Vec::new(),
            rpf: None,
            ppo: None,
            gains: args.gains,
            correlation_s: args.correlation,
            shield: args.shield,
        };
        for m in methods {
            let (given, kind) = match m {
                MethodName::Rpf | MethodName::RpfPaper => (&args.policy, PolicyKind::Gains),
                MethodName::Ppo => (&args.ppo_policy, PolicyKind::Turn),
                MethodName::Apf | MethodName::Orca => {
                    planners.methods.push(m);
                    continue;
                }
            };
            let slot = if m == MethodName::Ppo { &mut planners.ppo } else { &mut planners.rpf };
            // rpf and rpf-paper share one policy: load it once.
            if slot.is_none() {
                let source =
                    given.clone().map_or(PolicySource::Shipped(Shipped::of_kind(kind)), PolicySource::File);
                let policy = open_policy(&source, kind)?;
                if m != MethodName::Ppo && args.gains == Gains::Sampled && policy.log_std().is_none() {
                    // Refused here, before any run, rather than in the first one.
                    let e = SamplingError::NoNoise;
                    return Err(UsageError(format!("{source}: {e}; fly its mean with --gains mean")).into());
                }
                *slot = Some((source, policy));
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
        let policy = |p: &Option<(PolicySource, Arc<FastPolicy>)>| match p {
            Some((_, policy)) => policy.clone(),
            None => unreachable!("resolve() loads a policy for every method that needs one"),
        };
        let paper = || -> anyhow::Result<RpfPaper> {
            let policy = policy(&self.rpf);
            let sampling = match self.gains {
                Gains::Mean => Sampling::Mean,
                Gains::Sampled => Sampling::Correlated(
                    Correlated::new(policy.log_std(), self.correlation_s, tick_s, seed)
                        .context("sampled RPF gains")?,
                ),
            };
            // The kind was checked at load, so this cannot fail.
            Ok(RpfPaper::with_sampling(policy, sampling).unwrap_or_else(|e| unreachable!("{e}")))
        };
        let planner: Box<dyn Method> = match method {
            MethodName::Apf => Box::new(Apf::default()),
            MethodName::Orca => Box::new(Orca::new(OrcaOptions::default())),
            MethodName::RpfPaper => Box::new(paper()?),
            MethodName::Rpf => {
                return Ok(Box::new(
                    Rpf::new(paper()?, RpfOptions::default().with_step(tick_s)).context("the rpf planner")?,
                ));
            }
            MethodName::Ppo => Box::new(Ppo::new(policy(&self.ppo)).unwrap_or_else(|e| unreachable!("{e}"))),
        };
        Ok(if self.shield {
            Box::new(Shielded::new(planner, ShieldOptions::default().with_step(tick_s)).context("--shield")?)
        } else {
            planner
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
                MethodName::Rpf | MethodName::RpfPaper => {
                    let (path, policy) = match &self.rpf {
                        Some((source, policy)) => (describe_policy(source), policy.log_std()),
                        None => ("policy ?".into(), None),
                    };
                    let gains = match (self.gains, policy) {
                        (Gains::Sampled, Some(log_std)) => format!(
                            "gains sampled from its Gaussian (σ = {:.3}, {:.3} on the raw outputs), correlated \
                             over {} s",
                            log_std[0].exp(),
                            log_std[1].exp(),
                            self.correlation_s
                        ),
                        _ => "gains its mean".to_owned(),
                    };
                    if *m == MethodName::Rpf {
                        let o = RpfOptions::default();
                        format!(
                            "rpf: {path}, {gains}; goal relief within {} m, detour of {:.0}° after {} s \
                             without {} m of progress, safety layer (margins {} m / {} m, γ = {})",
                            o.goal_relief_m,
                            o.detour_rad.to_degrees(),
                            o.stall_s,
                            o.progress_m,
                            o.shield.robot_margin_m,
                            o.shield.obstacle_margin_m,
                            o.shield.closing_rate
                        )
                    } else {
                        format!("rpf-paper: {path}, {gains}")
                    }
                }
                MethodName::Ppo => {
                    format!("ppo: {}", self.ppo.as_ref().map_or("policy ?".into(), |p| describe_policy(&p.0)))
                }
            })
            .chain(self.shield.then(|| {
                let o = ShieldOptions::default();
                format!(
                    "--shield: every method above runs over the safety layer (margins {} m / {} m, γ = {})",
                    o.robot_margin_m, o.obstacle_margin_m, o.closing_rate
                )
            }))
            .collect()
    }
}

/// How the report names a policy: "policy FILE", or "the shipped policy rpf.onnx".
fn describe_policy(source: &PolicySource) -> String {
    match source {
        PolicySource::Shipped(s) => s.to_string(),
        PolicySource::File(path) => format!("policy {}", path.display()),
    }
}

fn open_policy(source: &PolicySource, kind: PolicyKind) -> anyhow::Result<Arc<FastPolicy>> {
    let loaded = source.load().map_err(|e| UsageError(e.to_string()))?;
    if loaded.weights.kind != kind {
        let e = PolicyError::WrongKind {
            path: loaded.path.clone(),
            expected: kind.name(),
            found: loaded.weights.kind.name(),
        };
        return Err(UsageError(e.to_string()).into());
    }
    Ok(Arc::new(loaded.fast))
}
