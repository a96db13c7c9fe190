//! `rpf train`: PPO training with a progress bar, a JSON-lines log and a training-curve SVG.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use plotters::prelude::*;
use rpf_train::{EpisodeLog, Event, TrainConfig, TrainMethod, train};

use crate::UsageError;

/// Arguments of `rpf train`.
#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// `rpf` trains the gains policy; `ppo` the paper's vanilla PPO baseline.
    #[arg(long, default_value = "rpf", value_parser = ["rpf", "ppo"])]
    method: String,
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
    #[arg(long, value_parser = ["paper", "potential"])]
    progress: Option<String>,
    /// What a collision does: `terminal` (the robot leaves the episode) or `continue` (it
    /// flies on and is charged at every step of contact; docs/training.md).
    #[arg(long, value_parser = ["terminal", "continue"])]
    collisions: Option<String>,
    /// What an arrived robot earns: `stay` (it sits on its goal and earns R_p there to the
    /// end of the episode) or `leave` (nothing more; docs/training.md).
    #[arg(long, value_parser = ["stay", "leave"])]
    after_arrival: Option<String>,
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
    /// Discount γ (the paper: 0.999).
    #[arg(long)]
    gamma: Option<f32>,
    /// GAE parameter τ (the paper: 0.9): how far back an advantage reaches; a reward k
    /// steps later weighs (γτ)^k in it.
    #[arg(long)]
    gae_tau: Option<f32>,
    /// Share of each robot's advantage taken from the robots it senses, in [0, 1] (default
    /// 0, the paper's independent credit; docs/training.md finding 17).
    #[arg(long)]
    team_credit: Option<f32>,
    /// What the critic sees: `local` (the actor's observation, neighbours within d_r) or
    /// `global` (every robot of the arena, however far; docs/training.md finding 17).
    #[arg(long, value_parser = ["local", "global"])]
    critic: Option<String>,
    /// The untrained policy's λ (RPF only; default 2.5, the middle of [0, 5]).
    #[arg(long)]
    init_lambda: Option<f32>,
    /// Initial log standard deviation of the exploration noise on the raw outputs (default
    /// −1.5). The exported policy is the noise-free mean, so a policy that only avoids
    /// collisions thanks to the noise does not avoid them when flown (docs/training.md).
    #[arg(long, allow_negative_numbers = true)]
    init_log_std: Option<f32>,
    /// Schedule the noise instead of learning it: its log standard deviation moves linearly
    /// from --init-log-std to this over the run (docs/training.md finding 17).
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

/// Runs `rpf train`.
pub fn run(args: &TrainArgs) -> anyhow::Result<ExitCode> {
    let method = if args.method == "ppo" { TrainMethod::Ppo } else { TrainMethod::Rpf };
    let mut config = TrainConfig::paper(method);
    config.seed = args.seed;
    if let Some(e) = args.episodes {
        config.episodes = e;
    }
    if let Some(s) = args.steps {
        config.steps = s;
    }
    match args.progress.as_deref() {
        Some("paper") => config.progress = rpf_train::Progress::Paper,
        Some("potential") => config.progress = rpf_train::Progress::Potential,
        _ => {}
    }
    match args.collisions.as_deref() {
        Some("terminal") => config.collision = rpf_train::Collision::Terminal,
        Some("continue") => config.collision = rpf_train::Collision::Continue,
        _ => {}
    }
    match args.after_arrival.as_deref() {
        Some("stay") => config.after_arrival = rpf_train::AfterArrival::Stay,
        Some("leave") => config.after_arrival = rpf_train::AfterArrival::Leave,
        _ => {}
    }
    if let Some(t) = args.turn_penalty {
        config.turn_penalty = t;
    }
    if let Some(c) = args.collision_penalty {
        config.collision_penalty = c;
    }
    if !args.arenas.is_empty() {
        config.arenas = args.arenas.clone();
    }
    if let Some(k) = args.epochs {
        if k == 0 {
            return Err(UsageError("--epochs must be at least 1".into()).into());
        }
        config.epochs = k;
    }
    if let Some(g) = args.gamma {
        if !(g > 0.0 && g <= 1.0) {
            return Err(UsageError(format!("--gamma must lie in (0, 1], is {g}")).into());
        }
        config.gamma = g;
    }
    if let Some(w) = args.team_credit {
        if !(0.0..=1.0).contains(&w) {
            return Err(UsageError(format!("--team-credit must lie in [0, 1], is {w}")).into());
        }
        config.team_credit = w;
    }
    match args.critic.as_deref() {
        Some("local") => config.critic = rpf_train::CriticView::Local,
        Some("global") => config.critic = rpf_train::CriticView::Global,
        _ => {}
    }
    if let Some(s) = args.final_log_std {
        if !(-5.0..=1.0).contains(&s) {
            return Err(UsageError(format!("--final-log-std must lie in [-5, 1], is {s}")).into());
        }
        config.final_log_std = Some(s);
    }
    if let Some(t) = args.gae_tau {
        if !(0.0..=1.0).contains(&t) {
            return Err(UsageError(format!("--gae-tau must lie in [0, 1], is {t}")).into());
        }
        config.gae_lambda = t;
    }
    if let Some(l) = args.init_lambda {
        if method != TrainMethod::Rpf || !(0.0..=5.0).contains(&l) {
            return Err(UsageError(
                "--init-lambda takes a value in [0, 5] and only with --method rpf".into(),
            )
            .into());
        }
        config.init_action[1] = l;
    }
    if let Some(s) = args.init_log_std {
        if !(-5.0..=1.0).contains(&s) {
            return Err(UsageError(format!("--init-log-std must lie in [-5, 1], is {s}")).into());
        }
        config.init_log_std = s;
    }
    if let Some(v) = args.validation_episodes {
        config.validation_episodes = v;
    }
    if config.episodes == 0 || config.steps == 0 {
        return Err(UsageError("--episodes and --steps must be at least 1".into()).into());
    }
    let out = args.out.clone().unwrap_or_else(|| PathBuf::from(format!("out/train-{}", args.method)));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let log_path = out.join("train.jsonl");
    let mut log_file = std::fs::OpenOptions::new()
        .create(true)
        .append(args.resume.is_some())
        .write(true)
        .truncate(args.resume.is_none())
        .open(&log_path)
        .with_context(|| format!("opening {}", log_path.display()))?;

    let val_path = out.join("validation.jsonl");
    let mut val_file = std::fs::OpenOptions::new()
        .create(true)
        .append(args.resume.is_some())
        .write(true)
        .truncate(args.resume.is_none())
        .open(&val_path)
        .with_context(|| format!("opening {}", val_path.display()))?;

    let bar = ProgressBar::new(config.episodes as u64).with_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} episodes, ETA {eta} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut window: Vec<EpisodeLog> = Vec::new();
    let mut io_error = None;
    let outcome = train(&config, &out, args.resume.as_deref(), &mut |e| match e {
        Event::Episode(l) => {
            if bar.position() == 0 {
                bar.set_position(l.episode as u64);
            }
            window.push(l.clone());
            if window.len() > 20 {
                window.remove(0);
            }
            let n = window.len() as f32;
            let ret = window.iter().map(|l| l.return_mean).sum::<f32>() / n;
            let success = window.iter().filter(|l| l.success).count() as f32 / n;
            let coll =
                window.iter().map(|l| (l.collisions_robot + l.collisions_obstacle) as f32).sum::<f32>() / n;
            bar.set_message(format!(
                "return {ret:.1}, success {:.0} %, collisions {coll:.2} (last 20)",
                success * 100.0
            ));
            bar.inc(1);
            let line = serde_json::to_string(l).unwrap_or_default();
            if let Err(err) = writeln!(log_file, "{line}") {
                io_error.get_or_insert(err);
            }
        }
        Event::Checkpoint { episodes, policy } => {
            bar.println(format!("checkpoint after {episodes} episodes: {}", policy.display()))
        }
        Event::Validation(v) => {
            bar.println(format!(
                "  validation: return {:.1}, {}/{} successes, {} collisions{}",
                v.return_mean,
                v.successes,
                v.runs,
                v.collisions,
                if v.best { " (best so far: best.onnx)" } else { "" }
            ));
            let line = serde_json::to_string(v).unwrap_or_default();
            if let Err(err) = writeln!(val_file, "{line}") {
                io_error.get_or_insert(err);
            }
        }
    });
    bar.finish_and_clear();
    let outcome = outcome.map_err(|e| anyhow::anyhow!(e))?;
    if let Some(e) = io_error {
        return Err(anyhow::anyhow!(e).context(format!("writing {}", log_path.display())));
    }
    let all = read_log(&log_path)?;
    let svg = out.join("training.svg");
    curve(&svg, &all, &args.method).map_err(|e| anyhow::anyhow!("writing {}: {e}", svg.display()))?;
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

fn read_log(path: &Path) -> anyhow::Result<Vec<EpisodeLog>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(k, l)| serde_json::from_str(l).with_context(|| format!("{}:{}", path.display(), k + 1)))
        .collect()
}

/// Return (moving average over 20 episodes) and success rate against episode.
fn curve(
    path: &Path,
    log: &[EpisodeLog],
    method: &str,
) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let avg = |f: &dyn Fn(&EpisodeLog) -> f64| -> Vec<(f64, f64)> {
        (0..log.len())
            .map(|i| {
                let w = &log[i.saturating_sub(19)..=i];
                (log[i].episode as f64, w.iter().map(f).sum::<f64>() / w.len() as f64)
            })
            .collect()
    };
    let ret = avg(&|l| f64::from(l.return_mean));
    let success = avg(&|l| if l.success { 1.0 } else { 0.0 });
    let x1 = log.last().map_or(1.0, |l| l.episode as f64 + 1.0);
    let (lo, hi) =
        ret.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (_, y)| (a.min(*y), b.max(*y)));
    let (lo, hi) = if lo.is_finite() && hi > lo { (lo, hi) } else { (-1.0, 1.0) };
    let root = SVGBackend::new(path, (900, 560)).into_drawing_area();
    root.fill(&WHITE)?;
    let (top, bottom) = root.split_vertically(300);
    let mut c = ChartBuilder::on(&top)
        .caption(
            format!("rpf train --method {method}: return per robot (mean of 20 episodes)"),
            ("sans-serif", 15),
        )
        .margin(10)
        .x_label_area_size(28)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..x1, lo..hi)?;
    c.configure_mesh()
        .y_desc("return")
        .x_label_formatter(&|x| format!("{x:.0}"))
        .y_label_formatter(&|y| format!("{y:.0}"))
        .draw()?;
    c.draw_series(LineSeries::new(ret, BLUE.stroke_width(2)))?;
    let mut c = ChartBuilder::on(&bottom)
        .caption("success rate (mean of 20 episodes)", ("sans-serif", 15))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..x1, 0.0..1.0)?;
    c.configure_mesh()
        .x_desc("episode")
        .y_desc("success")
        .x_label_formatter(&|x| format!("{x:.0}"))
        .draw()?;
    c.draw_series(LineSeries::new(success, RED.stroke_width(2)))?;
    root.present()?;
    Ok(())
}
