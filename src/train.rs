//! `rpf train`: PPO training with a progress bar, a JSON-lines log and a training-curve SVG.
//!
//! The learner (candle) is built only with the binary's `train` feature; without it the
//! command still takes its flags (`rpf train --help`) and says how to get the trainer.

#[cfg(feature = "train")]
use std::path::PathBuf;
use std::process::ExitCode;

#[cfg(feature = "train")]
use anyhow::Context;
#[cfg(feature = "train")]
use indicatif::{ProgressBar, ProgressStyle};
pub use rpf_train::args::TrainArgs;
#[cfg(feature = "train")]
use rpf_train::recent::Recent;
#[cfg(feature = "train")]
use rpf_train::{TrainEvent, log_file, train};

use crate::UsageError;

/// Runs `rpf train`.
#[cfg(feature = "train")]
pub fn run(args: &TrainArgs) -> anyhow::Result<ExitCode> {
    let config = args.config().map_err(|e| UsageError(e.to_string()))?;
    let out = args.out.clone().unwrap_or_else(|| PathBuf::from(format!("out/train-{}", args.method.name())));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let log_path = out.join("train.jsonl");
    let mut log = log_file::open(&log_path, args.resume.is_some())?;
    let val_path = out.join("validation.jsonl");
    let mut val_log = log_file::open(&val_path, args.resume.is_some())?;

    let bar = ProgressBar::new(config.episodes as u64).with_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} episodes, ETA {eta} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut recent = Recent::default();
    let mut io_error = None;
    let outcome = train(&config, &out, args.resume.as_deref(), &mut |e| match e {
        TrainEvent::Episode(l) => {
            if bar.position() == 0 {
                bar.set_position(l.episode as u64);
            }
            let m = recent.push(l);
            bar.set_message(format!(
                "return {:.1}, success {:.0} %, collisions {:.2} (last 20)",
                m.return_mean,
                m.success_rate * 100.0,
                m.collisions
            ));
            bar.inc(1);
            if let Err(err) = log_file::append(&mut log, l) {
                io_error.get_or_insert(err);
            }
        }
        TrainEvent::Checkpoint { episodes, policy } => {
            bar.println(format!("checkpoint after {episodes} episodes: {}", policy.display()))
        }
        TrainEvent::Validation(v) => {
            bar.println(format!(
                "  validation: return {:.1}, {}/{} successes, {} collisions{}",
                v.return_mean,
                v.successes,
                v.runs,
                v.collisions,
                if v.best { " (best so far: best.onnx)" } else { "" }
            ));
            if let Err(err) = log_file::append(&mut val_log, v) {
                io_error.get_or_insert(err);
            }
        }
    });
    bar.finish_and_clear();
    let outcome = outcome.map_err(|e| anyhow::anyhow!(e))?;
    if let Some(e) = io_error {
        return Err(anyhow::anyhow!(e).context(format!("writing {}", log_path.display())));
    }
    let all = log_file::read(&log_path)?;
    let svg = out.join("training.svg");
    rpf_train::curve::svg(&all, args.method.name())
        .map_err(anyhow::Error::new)
        .and_then(|text| std::fs::write(&svg, text).map_err(anyhow::Error::new))
        .map_err(|e| anyhow::anyhow!("writing {}: {e}", svg.display()))?;
    if let Some(last) = outcome.log.last() {
        println!(
            "trained {} episodes in {:.0} s ({:.0} robot-steps/s in rollouts, {:.1} ms per update)",
            last.episode + 1,
            last.wall_s,
            last.env_steps_per_s,
            last.update_ms
        );
    }
    if let Some(best) = &outcome.best {
        println!("best policy by validation: {} (validation log: {})", best.display(), val_path.display());
    }
    println!(
        "policy: {}\ncheckpoint: {}\nlog: {}\ncurve: {}",
        outcome.policy.display(),
        outcome.checkpoint.display(),
        log_path.display(),
        svg.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// `rpf train` in a build without the trainer: a usage error saying how to build it.
#[cfg(not(feature = "train"))]
pub fn run(_args: &TrainArgs) -> anyhow::Result<ExitCode> {
    Err(UsageError(
        "this rpf was built without the trainer: build it with `cargo run --release --features train -- train …` \
         (or `cargo install --path . --features train`)"
            .into(),
    )
    .into())
}
