//! `rpf eval`: its progress bar and what it prints, around rpf-eval's sweep
//! (every scenario or family × method × seed, into `results.json`, `results.md` and one
//! trajectory SVG per scenario × method).

use std::process::ExitCode;

use indicatif::{ProgressBar, ProgressStyle};
pub use rpf_eval::args::EvalArgs;
use rpf_eval::{Sweep, SweepProgress};

use crate::UsageError;

/// Runs `rpf eval`.
pub fn run(args: &EvalArgs) -> anyhow::Result<ExitCode> {
    let sweep = Sweep::new(&args.settings().map_err(usage)?).map_err(usage)?;
    let bar = ProgressBar::new(sweep.runs() as u64).with_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} runs, ETA {eta} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let records = sweep
        .run(&args.out, |p| match p {
            SweepProgress::Runs { family, method } => bar.set_message(format!("{family} × {method}")),
            _ => bar.inc(1),
        })
        .map_err(usage)?;
    bar.finish_and_clear();
    let command: Vec<String> = std::env::args().skip(1).collect();
    let written = sweep.write(&args.out, &records, &format!("rpf {}", command.join(" "))).map_err(usage)?;
    println!("{}", written.table);
    println!(
        "wrote {}, {} and {} trajectory plots",
        written.json.display(),
        written.markdown.display(),
        sweep.plots()
    );
    Ok(ExitCode::SUCCESS)
}

/// An error in what was asked for exits with 2 ([`UsageError`]); any other keeps its chain.
fn usage(e: rpf_eval::EvalError) -> anyhow::Error {
    if e.is_usage() { UsageError(e.to_string()).into() } else { e.into() }
}
