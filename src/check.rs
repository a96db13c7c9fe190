//! `rpf check [FILE]`: validate a fleet file without flying. Errors are printed rustc-style
//! (file:line:column, the line, a caret, what to change) and exit with code 2; a valid
//! fleet prints a summary (drones, radios, each radio's packet budget) and exits 0.

use std::path::PathBuf;
use std::process::ExitCode;

use rpf_fleet::{Fleet, Gains, Severity, budget};
use rpf_planner::MethodName;

use crate::UsageError;

/// Arguments of `rpf check`.
#[derive(Debug, clap::Args)]
pub struct CheckArgs {
    /// The fleet file (docs/fleet.md).
    #[arg(default_value = "fleet.toml")]
    pub file: PathBuf,
}

/// Checks the fleet file and reports.
pub fn run(args: &CheckArgs) -> anyhow::Result<ExitCode> {
    let checked = rpf_fleet::check_file(&args.file).map_err(|e| UsageError(e.to_string()))?;
    let d = &checked.diagnostics;
    let mut items: Vec<_> = d.items.iter().collect();
    items.sort_by_key(|i| (i.span.start, std::cmp::Reverse(i.severity)));
    for item in &items {
        eprintln!("{}", d.render(item));
    }
    let warnings = items.iter().filter(|i| i.severity == Severity::Warning).count();
    match &checked.fleet {
        None => {
            let errors = d.error_count();
            Err(UsageError(format!(
                "{}: {errors} error{}{}; nothing takes off until they are fixed",
                d.origin,
                if errors == 1 { "" } else { "s" },
                if warnings > 0 { format!(", {warnings} warning(s)") } else { String::new() }
            ))
            .into())
        }
        Some(fleet) => {
            print!("{}", summary(&d.origin, fleet));
            if warnings > 0 {
                println!("{warnings} warning(s), printed on stderr");
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// The fleet in a few lines: what flies, through which radio, at what load.
fn summary(origin: &str, fleet: &Fleet) -> String {
    let enabled = fleet.enabled().count();
    let spares = fleet.drones.len() - enabled;
    let mut s = format!(
        "{origin}: ok: {enabled} drone{}{} on {} radio{}, method {} at {} Hz, arena {}×{} m, {} obstacle{}\n",
        if enabled == 1 { "" } else { "s" },
        if spares > 0 { format!(" (+{spares} disabled)") } else { String::new() },
        fleet.radios.len(),
        if fleet.radios.len() == 1 { "" } else { "s" },
        match (fleet.planner.method, fleet.planner.gains) {
            (m @ (MethodName::Rpf | MethodName::RpfPaper), Gains::Sampled { correlation_s, .. }) =>
                format!("{m} (gains sampled over {correlation_s} s)"),
            (m @ (MethodName::Rpf | MethodName::RpfPaper), Gains::Mean) => format!("{m} (gains its mean)"),
            (m, _) => m.to_string(),
        },
        fleet.planner.rate_hz,
        fleet.arena.max.x - fleet.arena.min.x,
        fleet.arena.max.y - fleet.arena.min.y,
        fleet.arena.obstacles.len(),
        if fleet.arena.obstacles.len() == 1 { "" } else { "s" },
    );
    if fleet.planner.method.needs_policy() {
        let built_in = if fleet.planner.policy.path().is_none() { ", built into rpf" } else { "" };
        s.push_str(&format!("policy: {}{built_in}\n", fleet.planner.policy));
    }
    s.push_str("\nradio         drones  poses/s  setpoints/s  logs/s  total/s  budget  use\n");
    for (i, r) in fleet.radios.iter().enumerate() {
        let l = budget::load(fleet, i);
        s.push_str(&format!(
            "{:<13} {:>6}  {:>7.0}  {:>11.0}  {:>6.0}  {:>7.0}  {:>6.0}  {:>3.0}%\n",
            format!("{}/{}/{}", r.dongle, r.channel, r.datarate),
            l.drones,
            l.poses,
            l.setpoints,
            l.logs,
            l.total(),
            l.budget,
            100.0 * l.total() / l.budget
        ));
    }
    s.push_str(
        "\ndrone       uri                          rigid body  start           goal            height\n",
    );
    for d in fleet.enabled() {
        s.push_str(&format!(
            "{:<11} {:<28} {:<11} [{:>5.2}, {:>5.2}]  [{:>5.2}, {:>5.2}]  {:.2}\n",
            d.name,
            d.uri.to_string(),
            d.rigid_body.to_string(),
            d.start.x,
            d.start.y,
            d.goal().x,
            d.goal().y,
            d.takeoff_height
        ));
    }
    s
}
