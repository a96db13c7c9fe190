//! `rpf train`: PPO training with a progress bar, a JSON-lines log and a training-curve SVG.
//!
//! The learner (candle) is built only with the binary's `train` feature; without it the
//! command still takes its flags (`rpf train --help`) and says how to get the trainer.

use std::path::PathBuf;
use std::process::ExitCode;

#[cfg(feature = "train")]
use anyhow::Context;
#[cfg(feature = "train")]
use indicatif::{ProgressBar, ProgressStyle};
#[cfg(feature = "train")]
use rpf_train::recent::Recent;
use rpf_train::{AfterArrival, Collision, CriticView, ProgressTerm, TrainMethod};
#[cfg(feature = "train")]
use rpf_train::{ConfigError, TrainConfig, TrainEvent, log_file, train};

use crate::UsageError;

/// Arguments of `rpf train`. Each flag is named after the
/// [`TrainConfig`](rpf_train::TrainConfig) field it sets; the names before that
/// (`--gae-tau`, `--init-lambda`, `--collisions`) still work, as hidden aliases, so old
/// commands run unchanged.
#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// `rpf` trains the gains policy; `ppo` the paper's vanilla PPO baseline.
    #[arg(long, value_enum, default_value_t = TrainMethod::Rpf)]
    method: TrainMethod,
    /// Episodes (the paper: 1000; at most 1 000 000).
    #[arg(long, value_parser = crate::bounds::count(0, 1_000_000))]
    episodes: Option<usize>,
    /// Steps per episode (the paper: 1000; at most 100 000).
    #[arg(long, value_parser = crate::bounds::count(0, 100_000))]
    steps: Option<usize>,
    /// Seed of the weights, arenas and exploration noise.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output directory: policy.onnx, checkpoints, train.jsonl, training.svg.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// The dense goal reward: `paper` (1 − d_g/d_m every step) or `potential`
    /// (potential-based shaping of the same term; docs/training.md).
    #[arg(long, value_enum)]
    progress: Option<ProgressTerm>,
    /// What a collision does: `terminal` (the robot leaves the episode) or `continue` (it
    /// flies on and is charged at every step of contact; docs/training.md).
    #[arg(long, value_enum, alias = "collisions")]
    collision: Option<Collision>,
    /// What an arrived robot earns: `stay` (it sits on its goal and earns R_p there to the
    /// end of the episode) or `leave` (nothing more; docs/training.md).
    #[arg(long, value_enum)]
    after_arrival: Option<AfterArrival>,
    /// R_s, the reward for a heading change above 45° (the paper: −5; within ±10⁶).
    #[arg(long, allow_negative_numbers = true, value_parser = reward())]
    turn_penalty: Option<f32>,
    /// The reward for a collision with a robot or an obstacle (the paper: −100; within ±10⁶).
    #[arg(long, allow_negative_numbers = true, value_parser = reward())]
    collision_penalty: Option<f32>,
    /// An arena to train in (built-in name or scenario file); repeat for several, which
    /// episodes then cycle through. Default: arena-dense-6 and swap-6-r2 (the paper's),
    /// swap-8-r4, swap-8-r7 and swap-8-r10 (eight robots, as in the paper's evaluation) and
    /// room-6 (six robots in a lab-sized room).
    #[arg(long = "arena", value_name = "NAME|FILE")]
    arenas: Vec<String>,
    /// Epochs per update K (the paper: 1; at most 1000).
    #[arg(long, value_parser = crate::bounds::count(0, 1000))]
    epochs: Option<usize>,
    /// Discount γ (the paper: 0.999), in (0, 1].
    #[arg(long, allow_negative_numbers = true)]
    gamma: Option<f32>,
    /// GAE parameter λ, the paper's τ (0.9), in [0, 1]: how far back an advantage reaches;
    /// a reward k steps later weighs (γλ)^k in it.
    #[arg(long, allow_negative_numbers = true, alias = "gae-tau", value_name = "LAMBDA")]
    gae_lambda: Option<f32>,
    /// Share of each robot's advantage taken from the robots it senses, in [0, 1] (default
    /// 0, the paper's independent credit; docs/training.md finding 17).
    #[arg(long, allow_negative_numbers = true)]
    team_credit: Option<f32>,
    /// What the critic sees: `local` (the actor's observation, neighbours within d_r) or
    /// `global` (every robot of the arena, however far; docs/training.md finding 17).
    #[arg(long, value_enum)]
    critic: Option<CriticView>,
    /// λ of the action the untrained policy takes everywhere, (η, λ) (RPF only; default
    /// 2.5, the middle of [0, 5]).
    #[arg(long, allow_negative_numbers = true, alias = "init-lambda", value_name = "LAMBDA")]
    init_action_lambda: Option<f32>,
    /// Initial log standard deviation of the exploration noise on the raw outputs (default
    /// −1.5, within [-5, 1]). The exported policy is the noise-free mean, so a policy that
    /// only avoids collisions thanks to the noise does not avoid them when flown
    /// (docs/training.md).
    #[arg(long, allow_negative_numbers = true)]
    init_log_std: Option<f32>,
    /// Schedule the noise instead of learning it: its log standard deviation moves linearly
    /// from --init-log-std to this (within [-5, 1]) over the run (docs/training.md finding
    /// 17).
    #[arg(long, allow_negative_numbers = true)]
    final_log_std: Option<f32>,
    /// Validation episodes per arena at every checkpoint, flown with the noise-free policy;
    /// the checkpoint that solves the most, by return among equals, is kept as DIR/best.onnx
    /// (default 10; 0: no validation; at most 10 000).
    #[arg(long, value_parser = crate::bounds::count(0, 10_000))]
    validation_episodes: Option<usize>,
    /// Continue from a checkpoint (DIR/checkpoint.safetensors).
    #[arg(long, value_name = "CKPT")]
    resume: Option<PathBuf>,
}

/// A reward: finite, within ±10⁶.
fn reward() -> impl clap::builder::TypedValueParser<Value = f32> {
    crate::bounds::f32_in(-1e6, 1e6)
}

/// The paper's settings for `--method`, with every flag given applied; not yet validated.
#[cfg(feature = "train")]
fn config(args: &TrainArgs) -> Result<TrainConfig, UsageError> {
    let mut config = TrainConfig::paper(args.method);
    config.seed = args.seed;
    set(&mut config.episodes, args.episodes);
    set(&mut config.steps, args.steps);
    set(&mut config.progress, args.progress);
    set(&mut config.collision, args.collision);
    set(&mut config.after_arrival, args.after_arrival);
    set(&mut config.turn_penalty, args.turn_penalty);
    set(&mut config.collision_penalty, args.collision_penalty);
    if !args.arenas.is_empty() {
        config.arenas = args.arenas.clone();
    }
    set(&mut config.epochs, args.epochs);
    set(&mut config.gamma, args.gamma);
    set(&mut config.team_credit, args.team_credit);
    set(&mut config.critic, args.critic);
    if let Some(s) = args.final_log_std {
        config.final_log_std = Some(s);
    }
    set(&mut config.gae_lambda, args.gae_lambda);
    if let Some(l) = args.init_action_lambda {
        // λ is the second value of RPF's (η, λ); PPO's action is one turn.
        if args.method != TrainMethod::Rpf {
            return Err(UsageError("--init-action-lambda sets RPF's λ: only with --method rpf".into()));
        }
        config.init_action[1] = l;
    }
    set(&mut config.init_log_std, args.init_log_std);
    set(&mut config.validation_episodes, args.validation_episodes);
    Ok(config)
}

/// `*field = value` if the flag was given.
#[cfg(feature = "train")]
fn set<T>(field: &mut T, value: Option<T>) {
    if let Some(v) = value {
        *field = v;
    }
}

/// A setting [`TrainConfig::validate`] refuses, as a usage error naming the flag that set
/// it: every flag is named after its field but `--arena`, given once per arena, and
/// `--init-action-lambda`, which sets one value of `init_action`. (The fields no flag sets
/// keep the paper's values, which validate.)
#[cfg(feature = "train")]
fn usage(e: &ConfigError) -> UsageError {
    let flag = match e.field() {
        "init_action" => "init-action-lambda".to_owned(),
        "arenas" => "arena".to_owned(),
        field => field.replace('_', "-"),
    };
    UsageError(format!("--{flag}: {e}"))
}

/// Runs `rpf train`.
#[cfg(feature = "train")]
pub fn run(args: &TrainArgs) -> anyhow::Result<ExitCode> {
    let config = config(args)?;
    config.validate().map_err(|e| usage(&e))?;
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
