//! The training settings ([`TrainConfig`], the paper's by default), the one place that
//! says which settings can train ([`TrainConfig::validate`]), and the arenas they name.

use std::fmt;

use rpf_kinematic::reward::{AfterArrival, Collision, PAPER_HORIZON_STEPS, ProgressTerm, Reward};
use rpf_planner::PolicyKind;
use serde::{Deserialize, Serialize};

use crate::env::CriticView;

/// Which policy is trained.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "lowercase")]
pub enum TrainMethod {
    /// RPF: the policy sets (η, λ) of APF with soft wall-following.
    Rpf,
    /// The paper's vanilla PPO: the policy turns the heading.
    Ppo,
}

impl TrainMethod {
    /// The policy kind it trains.
    pub fn kind(self) -> PolicyKind {
        match self {
            TrainMethod::Rpf => PolicyKind::Gains,
            TrainMethod::Ppo => PolicyKind::Turn,
        }
    }

    /// Its name, as `rpf train --method` and the checkpoint's JSON spell it.
    pub const fn name(self) -> &'static str {
        match self {
            TrainMethod::Rpf => "rpf",
            TrainMethod::Ppo => "ppo",
        }
    }
}

impl fmt::Display for TrainMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Training settings; the defaults are the paper's training table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// Which policy.
    pub method: TrainMethod,
    /// Episodes (the paper: 1000).
    pub episodes: usize,
    /// Steps per episode (the paper: 1000).
    pub steps: usize,
    /// Seed of the initial weights, the arenas and the exploration noise.
    pub seed: u64,
    /// Initial learning rate α₀ (3e-4).
    pub lr: f64,
    /// Learning-rate decay β per episode: α = α₀ β^episode (0.999).
    pub lr_decay: f64,
    /// Discount γ (0.999).
    pub gamma: f32,
    /// GAE parameter λ, the paper's τ (0.9): a reward k steps later weighs (γλ)^k in an
    /// advantage.
    pub gae_lambda: f32,
    /// Clip ε (0.2).
    pub clip: f32,
    /// Value-loss coefficient c₁ (0.5).
    pub value_coef: f32,
    /// Entropy coefficient c₂ (0.001).
    pub entropy_coef: f32,
    /// Steps between updates Z (100).
    pub update_every: usize,
    /// Epochs per update K (1).
    pub epochs: usize,
    /// Global gradient-norm clip (our choice, docs/training.md).
    pub max_grad_norm: f32,
    /// Factor applied to rewards before the critic sees them (our choice).
    pub reward_scale: f32,
    /// Initial log standard deviation of the exploration noise on raw outputs.
    pub init_log_std: f32,
    /// With a value, the log standard deviation is not learned but moves linearly from
    /// `init_log_std` at the first episode to this at the last, so that what training
    /// optimises late in a run is close to the noise-free policy that flies (our choice,
    /// docs/training.md finding 17). `None`: learned, from `init_log_std`.
    #[serde(default)]
    pub final_log_std: Option<f32>,
    /// The action the untrained policy takes everywhere, in action units: (η, λ) for RPF
    /// (default the middle of the range, 0.05 and 2.5), a for PPO (default 0).
    pub init_action: Vec<f32>,
    /// Episodes between checkpoints.
    pub checkpoint_every: usize,
    /// Validation episodes per arena flown with the noise-free policy at every checkpoint
    /// (0: none). The checkpoint that validates best is kept as `best.onnx`.
    #[serde(default)]
    pub validation_episodes: usize,
    /// The arenas episodes cycle through (built-in names or scenario files): the paper's
    /// training arenas (a) `arena-dense-6` and (b) `swap-6-r2`; `swap-8-r4`, `swap-8-r7`
    /// and `swap-8-r10`, eight robots as in the paper's evaluation, the last starting out of
    /// each other's sight; and `room-6`, six robots in a room the size of a lab's
    /// (docs/training.md).
    pub arenas: Vec<String>,
    /// How the dense goal reward R_p is paid.
    pub progress: ProgressTerm,
    /// What a collision does to the robot.
    pub collision: Collision,
    /// What an arrived robot earns for the rest of the episode.
    #[serde(default)]
    pub after_arrival: AfterArrival,
    /// R_s, the reward for a heading change above 45° (the paper: −5).
    pub turn_penalty: f32,
    /// R_o and R_c's collision term, the reward for a robot–robot or robot–obstacle
    /// collision (the paper: −100).
    pub collision_penalty: f32,
    /// Share of a robot's advantage taken from the robots it senses (our choice, 0 the
    /// paper's independent credit): the advantage of robot i's action at step t becomes
    /// `(1 − w)·A_i + w·mean(A_j)` over i and the robots within d_r of it then. Without it
    /// a robot is paid for not dodging while its neighbours pay for the dodge
    /// (docs/training.md finding 17).
    #[serde(default)]
    pub team_credit: f32,
    /// What the critic sees (the paper is silent; default the actor's observation).
    #[serde(default)]
    pub critic: CriticView,
    /// Radius every circular obstacle is given, m; the paper trains vanilla PPO among
    /// obstacles of 0.1 m at the places of RPF's 0.5 m ones. `None` keeps the arena's.
    pub obstacle_radius: Option<f64>,
}

impl TrainConfig {
    /// The paper's settings for `method`.
    pub fn paper(method: TrainMethod) -> Self {
        TrainConfig {
            method,
            episodes: 1000,
            steps: PAPER_HORIZON_STEPS,
            seed: 0,
            lr: 3e-4,
            lr_decay: 0.999,
            gamma: 0.999,
            gae_lambda: 0.9,
            clip: 0.2,
            value_coef: 0.5,
            entropy_coef: 0.001,
            update_every: 100,
            epochs: 1,
            max_grad_norm: 0.5,
            reward_scale: 0.01,
            init_log_std: -1.5,
            final_log_std: None,
            init_action: match method {
                TrainMethod::Rpf => vec![0.05, 2.5],
                TrainMethod::Ppo => vec![0.0],
            },
            checkpoint_every: 50,
            validation_episodes: 10,
            arenas: ["arena-dense-6", "swap-6-r2", "swap-8-r4", "swap-8-r7", "swap-8-r10", "room-6"]
                .into_iter()
                .map(String::from)
                .collect(),
            progress: ProgressTerm::Paper,
            collision: Collision::Terminal,
            after_arrival: AfterArrival::Stay,
            turn_penalty: -5.0,
            collision_penalty: -100.0,
            critic: CriticView::Local,
            team_credit: 0.0,
            obstacle_radius: match method {
                TrainMethod::Rpf => None,
                TrainMethod::Ppo => Some(0.1),
            },
        }
    }
}

impl TrainConfig {
    /// The reward these settings define.
    pub fn reward(&self) -> Reward {
        Reward {
            progress: self.progress,
            collision: self.collision,
            after_arrival: self.after_arrival,
            gamma: self.gamma,
            turn: self.turn_penalty,
            robot_collision: self.collision_penalty,
            obstacle_collision: self.collision_penalty,
            ..Reward::default()
        }
    }
}

/// Why a [`TrainConfig`] cannot train. Each variant names the field (see
/// [`ConfigError::field`]), so a caller can point at the flag or key that set it.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// A count is 0 that must be at least 1 (`episodes`, `steps`, `epochs`,
    /// `update_every`).
    #[error("`{field}` must be at least 1")]
    Zero {
        /// The field.
        field: &'static str,
    },
    /// A number lies outside its range, or is not a number.
    #[error("`{field}` must lie in {range}, is {value}")]
    OutOfRange {
        /// The field.
        field: &'static str,
        /// The range, as interval notation.
        range: &'static str,
        /// The value given, as it was typed into the field.
        value: String,
    },
    /// `init_action` gives more values than the method's action has.
    #[error("`init_action` has {given} values, but the {method} policy's action has {expected}")]
    InitActionLength {
        /// The method trained.
        method: TrainMethod,
        /// Values given.
        given: usize,
        /// Values the action has.
        expected: usize,
    },
    /// A value of `init_action` lies outside the action's range.
    #[error("`init_action[{index}]` must lie in [{low}, {high}] for the {method} policy, is {value}")]
    InitActionRange {
        /// The method trained.
        method: TrainMethod,
        /// Which value of the action.
        index: usize,
        /// The least action.
        low: f32,
        /// The largest action.
        high: f32,
        /// The value given.
        value: f32,
    },
    /// `arenas` is empty.
    #[error("no arena to train in")]
    NoArena,
}

impl ConfigError {
    /// The [`TrainConfig`] field at fault.
    pub fn field(&self) -> &'static str {
        match self {
            ConfigError::Zero { field } | ConfigError::OutOfRange { field, .. } => field,
            ConfigError::InitActionLength { .. } | ConfigError::InitActionRange { .. } => "init_action",
            ConfigError::NoArena => "arenas",
        }
    }
}

/// Where a number must lie; `Display` is the interval notation of the messages.
#[derive(Clone, Copy)]
enum Range {
    /// `[low, high]`.
    Closed(f64, f64, &'static str),
    /// `(low, high]`.
    OpenBelow(f64, f64, &'static str),
}

impl Range {
    /// Zero or more (and finite).
    const NON_NEGATIVE: Range = Range::Closed(0.0, f64::MAX, "[0, ∞)");
    /// More than zero (and finite).
    const POSITIVE: Range = Range::OpenBelow(0.0, f64::MAX, "(0, ∞)");
    /// A share or a probability.
    const UNIT: Range = Range::Closed(0.0, 1.0, "[0, 1]");
    /// A discount or a decay: above 0, at most 1.
    const UNIT_OPEN_BELOW: Range = Range::OpenBelow(0.0, 1.0, "(0, 1]");
    /// A log standard deviation: σ from 0.007 to 2.7, wider than any run has wanted and
    /// narrow enough that `exp` of it stays a usable noise.
    const LOG_STD: Range = Range::Closed(-5.0, 1.0, "[-5, 1]");
    /// A reward: within ±10⁶, so that scaled returns stay far from f32's limits.
    const REWARD: Range = Range::Closed(-1e6, 1e6, "[-1000000, 1000000]");

    fn contains(self, v: f64) -> bool {
        match self {
            Range::Closed(lo, hi, _) => (lo..=hi).contains(&v),
            Range::OpenBelow(lo, hi, _) => v > lo && v <= hi,
        }
    }

    fn text(self) -> &'static str {
        match self {
            Range::Closed(.., t) | Range::OpenBelow(.., t) => t,
        }
    }
}

/// `Err` unless `value` lies in `range` (NaN lies nowhere).
fn check<T: Into<f64> + fmt::Display + Copy>(
    field: &'static str,
    value: T,
    range: Range,
) -> Result<(), ConfigError> {
    if range.contains(value.into()) {
        Ok(())
    } else {
        Err(ConfigError::OutOfRange { field, range: range.text(), value: value.to_string() })
    }
}

/// `Err` if `value` is 0.
fn at_least_one(field: &'static str, value: usize) -> Result<(), ConfigError> {
    if value == 0 { Err(ConfigError::Zero { field }) } else { Ok(()) }
}

impl TrainConfig {
    /// Whether these settings can train: every count at least 1, every number finite and
    /// in its range, `init_action` within the method's action, an arena to train in.
    /// [`train`](crate::train) checks it first; callers that want to report a bad setting
    /// as their own (the binary names the flag) check it before. The first fault found, in
    /// the order of the fields.
    pub fn validate(&self) -> Result<(), ConfigError> {
        at_least_one("episodes", self.episodes)?;
        at_least_one("steps", self.steps)?;
        check("lr", self.lr, Range::POSITIVE)?;
        check("lr_decay", self.lr_decay, Range::UNIT_OPEN_BELOW)?;
        check("gamma", self.gamma, Range::UNIT_OPEN_BELOW)?;
        check("gae_lambda", self.gae_lambda, Range::UNIT)?;
        check("clip", self.clip, Range::POSITIVE)?;
        check("value_coef", self.value_coef, Range::NON_NEGATIVE)?;
        check("entropy_coef", self.entropy_coef, Range::NON_NEGATIVE)?;
        // `update_every` divides the step count.
        at_least_one("update_every", self.update_every)?;
        at_least_one("epochs", self.epochs)?;
        check("max_grad_norm", self.max_grad_norm, Range::POSITIVE)?;
        check("reward_scale", self.reward_scale, Range::POSITIVE)?;
        check("init_log_std", self.init_log_std, Range::LOG_STD)?;
        if let Some(s) = self.final_log_std {
            check("final_log_std", s, Range::LOG_STD)?;
        }
        self.validate_init_action()?;
        if self.arenas.is_empty() {
            return Err(ConfigError::NoArena);
        }
        check("turn_penalty", self.turn_penalty, Range::REWARD)?;
        check("collision_penalty", self.collision_penalty, Range::REWARD)?;
        check("team_credit", self.team_credit, Range::UNIT)?;
        if let Some(r) = self.obstacle_radius {
            check("obstacle_radius", r, Range::POSITIVE)?;
        }
        Ok(())
    }

    /// At most one value per dimension of the action (a missing one defaults to the middle
    /// of the range), each within what the policy's squash can reach: [0, scale] for the
    /// gains, ±scale for the turn.
    fn validate_init_action(&self) -> Result<(), ConfigError> {
        let method = self.method;
        let kind = method.kind();
        let expected = kind.action_dim();
        if self.init_action.len() > expected {
            return Err(ConfigError::InitActionLength { method, given: self.init_action.len(), expected });
        }
        let scale = kind.scale();
        for (index, &value) in self.init_action.iter().enumerate() {
            let (low, high) = match kind {
                PolicyKind::Gains => (0.0, scale[index]),
                PolicyKind::Turn => (-scale[index], scale[index]),
            };
            if !(low..=high).contains(&value) {
                return Err(ConfigError::InitActionRange { method, index, low, high, value });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_settings_give_the_paper_reward() {
        assert_eq!(TrainConfig::paper(TrainMethod::Rpf).reward(), Reward::default());
    }

    #[test]
    fn every_reward_setting_reaches_the_reward() {
        let c = TrainConfig {
            progress: ProgressTerm::Potential,
            collision: Collision::Continue,
            after_arrival: AfterArrival::Leave,
            gamma: 0.9,
            turn_penalty: 0.0,
            collision_penalty: -1000.0,
            ..TrainConfig::paper(TrainMethod::Rpf)
        };
        let r = c.reward();
        assert_eq!(
            (r.progress, r.collision, r.after_arrival, r.gamma, r.turn),
            (ProgressTerm::Potential, Collision::Continue, AfterArrival::Leave, 0.9, 0.0)
        );
        assert_eq!((r.robot_collision, r.obstacle_collision), (-1000.0, -1000.0));
    }

    #[test]
    fn the_paper_settings_are_valid() {
        for method in [TrainMethod::Rpf, TrainMethod::Ppo] {
            assert_eq!(TrainConfig::paper(method).validate(), Ok(()));
        }
    }

    #[test]
    fn every_bad_setting_is_named() {
        let rpf = || TrainConfig::paper(TrainMethod::Rpf);
        let field = |c: TrainConfig| c.validate().map_err(|e| e.field());
        assert_eq!(field(TrainConfig { episodes: 0, ..rpf() }), Err("episodes"));
        assert_eq!(field(TrainConfig { steps: 0, ..rpf() }), Err("steps"));
        assert_eq!(field(TrainConfig { epochs: 0, ..rpf() }), Err("epochs"));
        assert_eq!(field(TrainConfig { update_every: 0, ..rpf() }), Err("update_every"));
        assert_eq!(field(TrainConfig { gamma: 0.0, ..rpf() }), Err("gamma"));
        assert_eq!(field(TrainConfig { gamma: 1.0, ..rpf() }), Ok(()));
        assert_eq!(field(TrainConfig { gamma: f32::NAN, ..rpf() }), Err("gamma"));
        assert_eq!(field(TrainConfig { gae_lambda: 1.5, ..rpf() }), Err("gae_lambda"));
        assert_eq!(field(TrainConfig { gae_lambda: 0.0, ..rpf() }), Ok(()));
        assert_eq!(field(TrainConfig { team_credit: -0.1, ..rpf() }), Err("team_credit"));
        assert_eq!(field(TrainConfig { init_log_std: -9.0, ..rpf() }), Err("init_log_std"));
        assert_eq!(field(TrainConfig { final_log_std: Some(3.0), ..rpf() }), Err("final_log_std"));
        assert_eq!(field(TrainConfig { lr: 0.0, ..rpf() }), Err("lr"));
        assert_eq!(field(TrainConfig { turn_penalty: 1e7, ..rpf() }), Err("turn_penalty"));
        assert_eq!(field(TrainConfig { obstacle_radius: Some(-1.0), ..rpf() }), Err("obstacle_radius"));
        assert_eq!(field(TrainConfig { arenas: Vec::new(), ..rpf() }), Err("arenas"));
        assert_eq!(
            field(TrainConfig { checkpoint_every: 0, ..rpf() }),
            Ok(()),
            "0 checkpoints every episode"
        );
    }

    #[test]
    fn the_initial_action_lies_in_the_methods_action() {
        let rpf = |init_action: Vec<f32>| TrainConfig { init_action, ..TrainConfig::paper(TrainMethod::Rpf) };
        assert_eq!(rpf(vec![0.05, 5.0]).validate(), Ok(()));
        assert_eq!(rpf(vec![0.05]).validate(), Ok(()), "a missing value defaults");
        let e = rpf(vec![0.05, 6.0]).validate().unwrap_err();
        assert_eq!(e.to_string(), "`init_action[1]` must lie in [0, 5] for the rpf policy, is 6");
        assert_eq!(e.field(), "init_action");
        let mut ppo = TrainConfig::paper(TrainMethod::Ppo);
        ppo.init_action.push(2.5);
        assert_eq!(
            ppo.validate(),
            Err(ConfigError::InitActionLength { method: TrainMethod::Ppo, given: 2, expected: 1 })
        );
    }

    #[test]
    fn a_range_error_says_what_was_given() {
        let c = TrainConfig { gae_lambda: 2.0, ..TrainConfig::paper(TrainMethod::Rpf) };
        assert_eq!(c.validate().unwrap_err().to_string(), "`gae_lambda` must lie in [0, 1], is 2");
        let c = TrainConfig { gamma: 0.0, ..TrainConfig::paper(TrainMethod::Rpf) };
        assert_eq!(c.validate().unwrap_err().to_string(), "`gamma` must lie in (0, 1], is 0");
    }
}
