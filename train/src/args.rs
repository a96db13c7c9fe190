//! `rpf train`'s flags: each is named after the [`TrainConfig`] field it sets, so the
//! flags live beside the settings (a new field and its flag are one change here).

use std::path::PathBuf;

use crate::{AfterArrival, Collision, ConfigError, CriticView, ProgressTerm, TrainConfig, TrainMethod};

/// A flag's value the settings refuse (exit code 2 in the binary).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct FlagError {
    /// The flag, with its dashes: `--gamma`.
    pub flag: String,
    /// What is wrong, starting with the flag.
    message: String,
}

/// Arguments of `rpf train`. Each flag is named after the
/// [`TrainConfig`](crate::TrainConfig) field it sets; the names before that
/// (`--gae-tau`, `--init-lambda`, `--collisions`) still work, as hidden aliases, so old
/// commands run unchanged.
#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// `rpf` trains the gains policy; `ppo` the paper's vanilla PPO baseline.
    #[arg(long, value_enum, default_value_t = TrainMethod::Rpf)]
    pub method: TrainMethod,
    /// Episodes (the paper: 1000; at most 1 000 000).
    #[arg(long, value_parser = rpf_flags::count(0, 1_000_000))]
    episodes: Option<usize>,
    /// Steps per episode (the paper: 1000; at most 100 000).
    #[arg(long, value_parser = rpf_flags::count(0, 100_000))]
    steps: Option<usize>,
    /// Seed of the weights, arenas and exploration noise.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output directory: policy.onnx, checkpoints, train.jsonl, training.svg.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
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
    #[arg(long, value_parser = rpf_flags::count(0, 1000))]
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
    #[arg(long, value_parser = rpf_flags::count(0, 10_000))]
    validation_episodes: Option<usize>,
    /// Continue from a checkpoint (DIR/checkpoint.safetensors).
    #[arg(long, value_name = "CKPT")]
    pub resume: Option<PathBuf>,
}

/// A reward: finite, within ±10⁶.
fn reward() -> impl clap::builder::TypedValueParser<Value = f32> {
    rpf_flags::f32_in(-1e6, 1e6)
}

impl TrainArgs {
    /// The paper's settings for `--method` with every flag given applied, validated; a
    /// setting refused names the flag that set it.
    pub fn config(&self) -> Result<TrainConfig, FlagError> {
        let config = self.unvalidated()?;
        config.validate().map_err(|e| FlagError::from_config(&e))?;
        Ok(config)
    }

    fn unvalidated(&self) -> Result<TrainConfig, FlagError> {
        let args = self;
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
                let flag = "--init-action-lambda".to_owned();
                let message = format!("{flag} sets RPF's λ: only with --method rpf");
                return Err(FlagError { flag, message });
            }
            config.init_action[1] = l;
        }
        set(&mut config.init_log_std, args.init_log_std);
        set(&mut config.validation_episodes, args.validation_episodes);
        Ok(config)
    }
}

/// `*field = value` if the flag was given.
fn set<T>(field: &mut T, value: Option<T>) {
    if let Some(v) = value {
        *field = v;
    }
}

impl FlagError {
    /// A setting [`TrainConfig::validate`] refuses, naming the flag that set it: every flag
    /// is named after its field but `--arena`, given once per arena, and
    /// `--init-action-lambda`, which sets one value of `init_action`. (The fields no flag
    /// sets keep the paper's values, which validate.)
    fn from_config(e: &ConfigError) -> Self {
        let flag = match e.field() {
            "init_action" => "init-action-lambda".to_owned(),
            "arenas" => "arena".to_owned(),
            field => field.replace('_', "-"),
        };
        let flag = format!("--{flag}");
        FlagError { message: format!("{flag}: {e}"), flag }
    }
}
