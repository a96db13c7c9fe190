//! `results.json` (one record per run) and `results.md` (means and spread per scenario ×
//! method).

use std::fmt::Write as _;
use std::path::Path;

use rpf_planner::MethodName;
use rpf_sim::{Metrics, Scenario};
use serde::Serialize;

/// One run, as stored in `results.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Record {
    /// Scenario name.
    pub scenario: String,
    /// Method name.
    pub method: String,
    /// Seed.
    pub seed: u64,
    /// All arrived, no collision.
    pub success: bool,
    /// Robot–robot contacts.
    pub collisions_robot: usize,
    /// Robot–obstacle contacts.
    pub collisions_obstacle: usize,
    /// Least robot–robot centre distance, m (null with a single robot).
    pub min_separation: Option<f64>,
    /// Per-robot mean path length, m.
    pub travel_distance: f64,
    /// The paper's ξ.
    pub smoothness: f64,
    /// Time of the last arrival (or the episode length), s.
    pub makespan_s: f64,
    /// Planner time per robot-step, µs.
    pub step_us: f64,
    /// Robots that arrived.
    pub arrived: usize,
    /// Robots in the run.
    pub robots: usize,
    /// Least robot–obstacle surface distance, m (null without obstacles).
    pub min_clearance: Option<f64>,
    /// Steps simulated.
    pub steps: usize,
}

impl Record {
    /// The record of one episode.
    pub fn new(scenario: &Scenario, method: MethodName, seed: u64, m: &Metrics) -> Self {
        let finite = |v: f64| v.is_finite().then_some(v);
        Record {
            scenario: scenario.name.clone(),
            method: method.as_str().to_owned(),
            seed,
            success: m.success,
            collisions_robot: m.collisions_robot,
            collisions_obstacle: m.collisions_obstacle,
            min_separation: finite(m.min_separation),
            travel_distance: m.travel_distance,
            smoothness: m.smoothness,
            makespan_s: m.makespan_s,
            step_us: m.step_us,
            arrived: m.arrived,
            robots: m.robots,
            min_clearance: finite(m.min_clearance),
            steps: m.steps,
        }
    }
}

/// Writes the records as a JSON array.
pub fn write_json(path: &Path, records: &[Record]) -> std::io::Result<()> {
    let text = serde_json::to_string_pretty(records).map_err(std::io::Error::other)?;
    std::fs::write(path, text + "\n")
}

/// Mean and sample standard deviation.
fn mean_std(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let v: Vec<f64> = values.collect();
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = if v.len() > 1 { v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0) } else { 0.0 };
    (mean, var.sqrt())
}

fn cell(values: impl Iterator<Item = f64>, digits: usize) -> String {
    let (m, s) = mean_std(values);
    if m.is_nan() { "–".into() } else { format!("{m:.digits$} ± {s:.digits$}") }
}

/// The table of means (± sample standard deviation over seeds) per scenario × method.
pub fn markdown(records: &[Record], methods: &[String]) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "# rpf eval results\n");
    let _ = writeln!(
        out,
        "Mean ± sample standard deviation over seeds. Success: every robot arrived with no collision. \
         Travel: the paper's traveling distance per robot (m). ξ: the paper's motion smoothness (lower is \
         smoother). Collisions: contacts per run, robot–robot / robot–obstacle. Min sep.: least centre \
         distance between two robots (collision below 0.2 m). Step: planner time per robot-step.\n"
    );
    for m in methods {
        let _ = writeln!(out, "- {m}");
    }
    let _ = writeln!(
        out,
        "\n| scenario | method | runs | success | arrived | travel (m) | ξ | makespan (s) | collisions r/o | min sep. (m) | step (µs) |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|---|---|---|");
    let mut keys: Vec<(&str, &str)> = Vec::new();
    for r in records {
        if !keys.contains(&(&r.scenario, &r.method)) {
            keys.push((&r.scenario, &r.method));
        }
    }
    for (scenario, method) in keys {
        let runs: Vec<&Record> =
            records.iter().filter(|r| r.scenario == scenario && r.method == method).collect();
        let n = runs.len();
        let successes = runs.iter().filter(|r| r.success).count();
        let arrived: usize = runs.iter().map(|r| r.arrived).sum();
        let robots: usize = runs.iter().map(|r| r.robots).sum();
        let _ = writeln!(
            out,
            "| {scenario} | {method} | {n} | {successes}/{n} | {arrived}/{robots} | {} | {} | {} | {} / {} | {} | {} |",
            cell(runs.iter().map(|r| r.travel_distance), 2),
            cell(runs.iter().map(|r| r.smoothness), 3),
            cell(runs.iter().map(|r| r.makespan_s), 1),
            cell(runs.iter().map(|r| r.collisions_robot as f64), 1),
            cell(runs.iter().map(|r| r.collisions_obstacle as f64), 1),
            cell(runs.iter().filter_map(|r| r.min_separation), 3),
            cell(runs.iter().map(|r| r.step_us), 2),
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_sample_deviation() {
        let (m, s) = mean_std([2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0].into_iter());
        assert_eq!(m, 5.0);
        assert!((s - (32.0f64 / 7.0).sqrt()).abs() < 1e-12);
        assert_eq!(mean_std([3.0].into_iter()), (3.0, 0.0));
        assert_eq!(cell(std::iter::empty(), 2), "–");
    }
}
