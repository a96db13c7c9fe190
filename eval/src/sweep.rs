//! The sweep: every scenario (or family) × method × seed, laid out before the first run.

use std::path::{Path, PathBuf};

use rpf_kinematic::reward::{PAPER_HORIZON_STEPS, Reward, path_return};
use rpf_kinematic::scenario::{Source, Suite};
use rpf_kinematic::{Scenario, run_episode};
use rpf_planner::{Gains, MethodName};

use crate::planners::Planners;
use crate::report::{self, Record};
use crate::{EvalError, plot};

/// The most seeds an evaluation takes: every run is laid out before the first flies, and
/// this keeps that allocation sane.
pub const MAX_SEEDS: u64 = 100_000;

/// Seeds per scenario and method when neither the settings nor a suite give a number.
pub const DEFAULT_SEEDS: u64 = 20;

/// What to evaluate: `rpf eval`'s flags.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Built-in scenarios, family names or scenario TOML files, run after the suite's members;
    /// the paper's four built-ins when neither is given.
    pub scenarios: Vec<String>,
    /// A suite of scenarios and families (paper, generalisation, validation or smoke).
    pub suite: Option<String>,
    /// The methods; all five when empty.
    pub methods: Vec<MethodName>,
    /// Seeds per scenario and method (0, 1, …, N−1); the suite's, else [`DEFAULT_SEEDS`].
    pub seeds: Option<u64>,
    /// The RPF policy file; the shipped one when `None`.
    pub policy: Option<PathBuf>,
    /// The vanilla PPO policy file; the shipped one when `None`.
    pub ppo_policy: Option<PathBuf>,
    /// How `rpf` and `rpf-paper` read their gains; sampled gains draw from each run's seed,
    /// whatever seed is given here.
    pub gains: Gains,
    /// Put the safety layer under every method.
    pub shield: bool,
}

/// One step of [`Sweep::run`], for a progress bar.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum SweepProgress<'a> {
    /// The runs of `method` on `family` begin.
    Runs {
        /// The family (or scenario).
        family: &'a str,
        /// The method.
        method: MethodName,
    },
    /// One run finished.
    Ran,
}

/// Where [`Sweep::write`] put the results, and the table it wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Written {
    /// `results.json`.
    pub json: PathBuf,
    /// `results.md`.
    pub markdown: PathBuf,
    /// The text of `results.md`.
    pub table: String,
}

/// A scenario or family with the scenario of every seed laid out.
struct Laid {
    /// The name its results are filed under.
    name: String,
    /// `runs[seed]`.
    runs: Vec<Scenario>,
}

/// An evaluation ready to run: its scenarios laid out for every seed and its policies
/// loaded, so that bad input is refused before the first run, not after hours of them.
pub struct Sweep {
    families: Vec<Laid>,
    planners: Planners,
    suite: Option<&'static Suite>,
}

/// The seeds asked for, checked: at least one, at most [`MAX_SEEDS`]; `None` takes the
/// suite's or [`DEFAULT_SEEDS`].
pub fn check_seeds(seeds: Option<u64>) -> Result<Option<u64>, EvalError> {
    match seeds {
        Some(0) => Err(EvalError::NoSeeds),
        Some(n) if n > MAX_SEEDS => Err(EvalError::TooManySeeds { given: n }),
        _ => Ok(seeds),
    }
}

/// The correlation time of sampled gains, `s`, checked: a positive number of seconds, at
/// most an hour. `rpf eval` checks `--correlation` with it whatever `--gains` is.
pub fn check_correlation(s: f64) -> Result<f64, EvalError> {
    if s.is_finite() && s > 0.0 && s <= 3600.0 { Ok(s) } else { Err(EvalError::Correlation { given: s }) }
}

impl Sweep {
    /// Checks `settings`, lays out every run and loads the policies.
    pub fn new(settings: &Settings) -> Result<Sweep, EvalError> {
        check_seeds(settings.seeds)?;
        if let Gains::Sampled { correlation_s, .. } = settings.gains {
            check_correlation(correlation_s)?;
        }
        let (sources, suite) = load_sources(settings)?;
        let seeds = settings.seeds.or(suite.map(|s| s.seeds)).unwrap_or(DEFAULT_SEEDS);
        let families = lay_out(&sources, seeds)?;
        let planners = Planners::resolve(settings)?;
        Ok(Sweep { families, planners, suite })
    }

    /// Runs in all: scenarios × seeds × methods.
    pub fn runs(&self) -> usize {
        self.families.iter().map(|f| f.runs.len()).sum::<usize>() * self.planners.methods.len()
    }

    /// Trajectory plots [`Sweep::run`] writes: one per family × method.
    pub fn plots(&self) -> usize {
        self.families.len() * self.planners.methods.len()
    }

    /// Every family × method × seed, into `out` (made if missing): one record per run, and
    /// the first seed's trajectories as `FAMILY-METHOD.svg`. `progress` hears of each step.
    pub fn run(
        &self,
        out: &Path,
        mut progress: impl FnMut(SweepProgress<'_>),
    ) -> Result<Vec<Record>, EvalError> {
        std::fs::create_dir_all(out).map_err(|source| EvalError::Create { path: out.to_owned(), source })?;
        // Every run is also scored as `rpf train` would pay it, with the default settings:
        // the paper's reward over the paper's episode.
        let reward = Reward::default();
        let mut records = Vec::with_capacity(self.runs());
        for family in &self.families {
            for &method in &self.planners.methods {
                progress(SweepProgress::Runs { family: &family.name, method });
                for (seed, scenario) in (0u64..).zip(&family.runs) {
                    let mut planner = self.planners.build(method, seed, scenario.dt)?;
                    // Paths are kept for scoring under the training reward; the first seed's
                    // run is also plotted.
                    let episode = run_episode(scenario, seed, planner.as_mut(), true).map_err(|source| {
                        EvalError::Episode { family: family.name.clone(), method, seed, source }
                    })?;
                    let paid = path_return(
                        &episode.layout,
                        &episode.paths,
                        &reward,
                        scenario.dt,
                        PAPER_HORIZON_STEPS,
                    );
                    if seed == 0 {
                        let path = out.join(format!("{}-{method}.svg", family.name));
                        let svg = plot::trajectories(scenario, method, seed, &episode)
                            .map_err(|source| EvalError::Plot { path: path.clone(), source })?;
                        std::fs::write(&path, svg).map_err(|source| EvalError::Write { path, source })?;
                    }
                    records.push(Record::new(&family.name, scenario, method, seed, &episode.metrics, &paid));
                    progress(SweepProgress::Ran);
                }
            }
        }
        Ok(records)
    }

    /// One line per method on how it is configured, as the report lists them.
    pub fn planners_described(&self) -> Vec<String> {
        self.planners.describe()
    }

    /// Writes `results.json` and `results.md` into `out`; `command` is how the report says
    /// it was made ("rpf eval --suite smoke").
    pub fn write(&self, out: &Path, records: &[Record], command: &str) -> Result<Written, EvalError> {
        let json = out.join("results.json");
        report::write_json(&json, records)
            .map_err(|source| EvalError::Write { path: json.clone(), source })?;
        let markdown = out.join("results.md");
        let described: Vec<(String, String)> =
            self.families.iter().map(|f| (f.name.clone(), description(f))).collect();
        let table = report::markdown(
            records,
            &self.planners_described(),
            command,
            self.suite.map(|s| s.name),
            &described,
        );
        std::fs::write(&markdown, &table)
            .map_err(|source| EvalError::Write { path: markdown.clone(), source })?;
        Ok(Written { json, markdown, table })
    }
}

/// A family's one-line description, from its first seed's scenario.
fn description(family: &Laid) -> String {
    family.runs.first().map(|s| s.description.clone()).unwrap_or_default()
}

/// The suite's members, then every scenario; the paper's four without either.
fn load_sources(settings: &Settings) -> Result<(Vec<Source>, Option<&'static Suite>), EvalError> {
    let suite = settings.suite.as_deref().map(Suite::find).transpose().map_err(EvalError::Scenario)?;
    let mut names: Vec<&str> = suite.map(|s| s.members.to_vec()).unwrap_or_default();
    names.extend(settings.scenarios.iter().map(String::as_str));
    if names.is_empty() {
        names.extend(rpf_kinematic::scenario::EVALUATION);
    }
    let mut sources: Vec<Source> = Vec::with_capacity(names.len());
    for n in names {
        let s = Source::resolve(n).map_err(EvalError::Scenario)?;
        if !sources.iter().any(|o| o.name() == s.name()) {
            sources.push(s);
        }
    }
    Ok((sources, suite))
}

/// Lays out every run before the first, so that a family that cannot draw a passable
/// layout for some seed is refused as bad input at once, not after hours of runs.
fn lay_out(sources: &[Source], seeds: u64) -> Result<Vec<Laid>, EvalError> {
    sources
        .iter()
        .map(|s| {
            let runs = (0..seeds).map(|seed| s.instance(seed)).collect::<Result<Vec<_>, _>>();
            Ok(Laid { name: s.name().to_owned(), runs: runs.map_err(EvalError::Scenario)? })
        })
        .collect()
}
