//! PPO-clip with parameter sharing, as the paper's "Optimization by PPO" and Algorithm 1:
//! every robot acts with one shared actor, every transition feeds one update of that actor
//! and one shared critic, every Z steps.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use candle_core::{DType, Device, Tensor, Var};
use candle_nn::{AdamW, Optimizer, ParamsAdamW};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rpf_planner::policy::MAX_ACTION_DIM;
use rpf_planner::{Command, FastPolicy, Observation, PolicyKind, PolicyWeights, save_policy};
use rpf_sim::Scenario;
use serde::{Deserialize, Serialize};

use crate::TrainError;
use crate::env::{AfterArrival, Collision, CriticView, Progress, Reward, Terms, TrainEnv};
use crate::net::{Batch, Net};
use crate::ppo::{gae, gaussian_log_prob};

/// Which policy is trained.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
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
    /// GAE parameter τ (0.9).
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
    pub progress: Progress,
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
            steps: 1000,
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
            progress: Progress::Paper,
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

/// The arenas of `config`, loaded, with obstacles resized where asked.
pub fn arenas(config: &TrainConfig) -> Result<Vec<Scenario>, TrainError> {
    let mut out = Vec::with_capacity(config.arenas.len());
    for name in &config.arenas {
        let mut s = Scenario::load(name)?;
        if let Some(r) = config.obstacle_radius {
            for o in &mut s.obstacles {
                if let rpf_sim::scenario::ObstacleSpec::Circle { radius, .. } = o {
                    *radius = r;
                }
            }
        }
        out.push(s);
    }
    if out.is_empty() {
        return Err(TrainError::Config("no arena to train in".into()));
    }
    Ok(out)
}

/// One episode's numbers, as the training log stores them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeLog {
    /// Episode index, from 0.
    pub episode: usize,
    /// The arena.
    pub scenario: String,
    /// Undiscounted return per robot, averaged over robots.
    pub return_mean: f32,
    /// The same return split into the reward's terms.
    pub terms: Terms,
    /// Every robot arrived and none collided.
    pub success: bool,
    /// Robots that arrived.
    pub arrived: usize,
    /// Robots in the episode.
    pub robots: usize,
    /// Robot–robot collisions.
    pub collisions_robot: usize,
    /// Robot–obstacle collisions.
    pub collisions_obstacle: usize,
    /// Steps the episode ran.
    pub steps: usize,
    /// Learning rate used.
    pub lr: f64,
    /// Mean clipped-surrogate loss over the episode's updates.
    pub policy_loss: f32,
    /// Mean value loss.
    pub value_loss: f32,
    /// Entropy of the exploration noise.
    pub entropy: f32,
    /// Updates made.
    pub updates: usize,
    /// Robot-steps per second of rollout (simulation, observation, forward, sampling).
    pub env_steps_per_s: f64,
    /// Mean wall time of one update, ms.
    pub update_ms: f64,
    /// Wall time since training (or the resumed run) started, s.
    pub wall_s: f64,
}

/// What training reports while it runs.
#[derive(Debug)]
pub enum Event<'a> {
    /// An episode ended.
    Episode(&'a EpisodeLog),
    /// A checkpoint was written.
    Checkpoint {
        /// Episodes done.
        episodes: usize,
        /// The ONNX policy written with it.
        policy: &'a Path,
    },
    /// The policy of a checkpoint was validated.
    Validation(&'a Validation),
}

/// The noise-free policy of one checkpoint on the validation episodes: fixed layouts of
/// every arena, drawn from a stream of their own, the same at every checkpoint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Validation {
    /// Episodes of training done.
    pub episodes: usize,
    /// Undiscounted return per robot, averaged over robots and episodes.
    pub return_mean: f32,
    /// Validation episodes in which every robot arrived and none collided.
    pub successes: usize,
    /// Validation episodes flown.
    pub runs: usize,
    /// Collisions (robot–robot and robot–obstacle) over all of them.
    pub collisions: usize,
    /// This checkpoint is the best validated so far (see [`Validation::score`]) and is
    /// `best.onnx`.
    pub best: bool,
}

impl Validation {
    /// What ranks checkpoints: solved episodes first, the return only among equals.
    ///
    /// The return alone can rank a policy that orbits its goal above one that arrives:
    /// R_p pays about 1 per step near the goal (docs/training.md, finding 13).
    pub fn score(&self) -> Score {
        Score { successes: self.successes, return_mean: self.return_mean }
    }
}

/// A checkpoint's rank by validation: [`Validation::score`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Score {
    /// Validation episodes solved.
    pub successes: usize,
    /// Return per robot.
    pub return_mean: f32,
}

impl Score {
    /// Solves more episodes, or as many with a higher return.
    pub fn beats(&self, other: &Score) -> bool {
        (self.successes, self.return_mean) > (other.successes, other.return_mean)
    }
}

/// Where training ended.
#[derive(Debug)]
pub struct TrainOutcome {
    /// The exported actor.
    pub policy: PathBuf,
    /// The last checkpoint.
    pub checkpoint: PathBuf,
    /// Every episode of this run.
    pub log: Vec<EpisodeLog>,
    /// The checkpoint policy that validated best (`best.onnx`), if validated.
    pub best: Option<PathBuf>,
    /// Every validation of this run.
    pub validations: Vec<Validation>,
}

#[derive(Serialize, Deserialize)]
struct CheckpointMeta {
    config: TrainConfig,
    episodes_done: usize,
    /// The best validation return so far (kept for checkpoints written before
    /// `best_score`), so a resumed run keeps `best.onnx` honest.
    #[serde(default)]
    best_validation: Option<f32>,
    /// The best validation score so far.
    #[serde(default)]
    best_score: Option<Score>,
}

struct Transition {
    obs: Observation,
    /// What the critic sees in the same state.
    value_obs: Observation,
    /// The robots within d_r of this one when it acted (indices into the episode's robots).
    near: Vec<usize>,
    raw: [f32; 2],
    log_prob: f32,
    reward: f32,
    done: bool,
}

/// The learner: actor, critic, noise, optimiser.
struct Learner {
    config: TrainConfig,
    dev: Device,
    actor: Net,
    critic: Net,
    log_std: Var,
    opt: AdamW,
    fast: FastPolicy,
    dim: usize,
}

impl Learner {
    fn new(config: &TrainConfig) -> Result<Self, TrainError> {
        let dev = Device::Cpu;
        let kind = config.method.kind();
        let mut actor_w = PolicyWeights::random(kind, config.seed);
        // A small last layer starts every robot near `init_action` whatever it observes.
        actor_w.output.weight.iter_mut().for_each(|w| *w *= 0.01);
        let scale = kind.scale();
        for (d, b) in actor_w.output.bias.iter_mut().enumerate() {
            let target = config.init_action.get(d).copied().unwrap_or(0.5 * scale[d]);
            *b = inverse_squash(kind, target / scale[d]);
        }
        let critic_w = PolicyWeights::random(PolicyKind::Turn, config.seed.wrapping_add(1));
        let actor = Net::new(&actor_w, &dev)?;
        let critic = Net::new(&critic_w, &dev)?;
        let dim = kind.action_dim();
        let log_std = Var::from_vec(vec![config.init_log_std; dim], dim, &dev)?;
        let opt = AdamW::new(
            trainable(&actor, &critic, &log_std, config.final_log_std.is_none()),
            ParamsAdamW { lr: config.lr, weight_decay: 0.0, ..ParamsAdamW::default() },
        )?;
        Ok(Learner {
            config: config.clone(),
            dev,
            fast: FastPolicy::new(&actor_w),
            actor,
            critic,
            log_std,
            opt,
            dim,
        })
    }

    fn log_std(&self) -> Result<Vec<f32>, TrainError> {
        Ok(self.log_std.as_tensor().to_vec1::<f32>()?)
    }

    fn refresh(&mut self) -> Result<(), TrainError> {
        self.fast = FastPolicy::new(&self.actor.weights()?);
        Ok(())
    }

    fn values(&self, obs: &[&Observation]) -> Result<Vec<f32>, TrainError> {
        if obs.is_empty() {
            return Ok(Vec::new());
        }
        let v = self.critic.forward(&Batch::new(obs, &self.dev)?)?;
        Ok(v.flatten_all()?.to_vec1::<f32>()?)
    }

    /// One PPO update on the transitions of every robot; `bootstrap[i]` is what the critic
    /// sees of robot i now if it is still acting.
    fn update(
        &mut self,
        buffers: &mut [Vec<Transition>],
        bootstrap: &[Option<Observation>],
    ) -> Result<Option<(f32, f32)>, TrainError> {
        let c = &self.config;
        let all: Vec<&Transition> = buffers.iter().flatten().collect();
        if all.is_empty() {
            return Ok(None);
        }
        let obs: Vec<&Observation> = all.iter().map(|t| &t.obs).collect();
        let value_obs: Vec<&Observation> = all.iter().map(|t| &t.value_obs).collect();
        let values = self.values(&value_obs)?;
        let boots: Vec<&Observation> = bootstrap.iter().flatten().collect();
        let boot_values = self.values(&boots)?;
        let mut boot_iter = boot_values.into_iter();
        let (mut per_robot, mut ret) = (Vec::with_capacity(buffers.len()), Vec::with_capacity(all.len()));
        let mut at = 0;
        for (buf, boot) in buffers.iter().zip(bootstrap) {
            let next = if boot.is_some() { boot_iter.next().unwrap_or(0.0) } else { 0.0 };
            let n = buf.len();
            let rewards: Vec<f32> = buf.iter().map(|t| t.reward * c.reward_scale).collect();
            let dones: Vec<bool> = buf.iter().map(|t| t.done).collect();
            let (a, r) = gae(&rewards, &values[at..at + n], &dones, next, c.gamma, c.gae_lambda);
            per_robot.push(a);
            ret.extend(r);
            at += n;
        }
        let mut adv = team_advantages(buffers, &per_robot, c.team_credit);
        // Advantages normalised over the batch (our choice, docs/training.md).
        let n = adv.len() as f32;
        let mean = adv.iter().sum::<f32>() / n;
        let std = (adv.iter().map(|a| (a - mean).powi(2)).sum::<f32>() / n).sqrt().max(1e-6);
        adv.iter_mut().for_each(|a| *a = (*a - mean) / std);

        let b = all.len();
        let batch = Batch::new(&obs, &self.dev)?;
        let value_batch = Batch::new(&value_obs, &self.dev)?;
        let raw: Vec<f32> = all.iter().flat_map(|t| t.raw[..self.dim].to_vec()).collect();
        let raw = Tensor::from_vec(raw, (b, self.dim), &self.dev)?;
        let old = Tensor::from_vec(all.iter().map(|t| t.log_prob).collect::<Vec<_>>(), b, &self.dev)?;
        let adv = Tensor::from_vec(adv, b, &self.dev)?;
        let ret = Tensor::from_vec(ret, b, &self.dev)?;
        let mut last = (0.0, 0.0);
        for _ in 0..c.epochs.max(1) {
            let mu = self.actor.forward(&batch)?;
            let ls = self.log_std.as_tensor();
            let z = raw.sub(&mu)?.broadcast_div(&ls.exp()?)?;
            let log_prob =
                ((z.sqr()? * -0.5)?.broadcast_sub(ls)? - crate::ppo::LN_SQRT_2PI_F32 as f64)?.sum(1)?;
            let ratio = log_prob.sub(&old)?.exp()?;
            let s1 = ratio.mul(&adv)?;
            let s2 = ratio.clamp(1.0 - c.clip, 1.0 + c.clip)?.mul(&adv)?;
            let policy_loss = s1.minimum(&s2)?.mean_all()?.neg()?;
            let v = self.critic.forward(&value_batch)?.flatten_all()?;
            let value_loss = v.sub(&ret)?.sqr()?.mean_all()?;
            let entropy = (ls.sum_all()? + (0.5 + crate::ppo::LN_SQRT_2PI_F32 as f64) * self.dim as f64)?;
            let loss = ((&policy_loss + (&value_loss * f64::from(c.value_coef))?)?
                - (&entropy * f64::from(c.entropy_coef))?)?;
            let mut grads = loss.backward()?;
            clip_gradients(&mut grads, &self.all_vars(), c.max_grad_norm)?;
            self.opt.step(&grads)?;
            last = (policy_loss.to_scalar::<f32>()?, value_loss.to_scalar::<f32>()?);
        }
        for buf in buffers.iter_mut() {
            buf.clear();
        }
        self.refresh()?;
        Ok(Some(last))
    }

    fn all_vars(&self) -> Vec<Var> {
        trainable(&self.actor, &self.critic, &self.log_std, self.config.final_log_std.is_none())
    }

    /// Sets the scheduled noise of `episode`, if the noise is scheduled.
    fn schedule_noise(&mut self, episode: usize) -> Result<(), TrainError> {
        if let Some(last) = self.config.final_log_std {
            let span = self.config.episodes.saturating_sub(1).max(1) as f32;
            let f = (episode as f32 / span).min(1.0);
            let v = self.config.init_log_std + f * (last - self.config.init_log_std);
            self.log_std.set(&Tensor::from_vec(vec![v; self.dim], self.dim, &self.dev)?)?;
        }
        Ok(())
    }

    fn save(
        &self,
        dir: &Path,
        episodes_done: usize,
        best: Option<Score>,
    ) -> Result<(PathBuf, PathBuf), TrainError> {
        let mut tensors: HashMap<String, Tensor> = self.actor.named("actor");
        tensors.extend(self.critic.named("critic"));
        tensors.insert("log_std".into(), self.log_std.as_tensor().clone());
        let ckpt = dir.join("checkpoint.safetensors");
        candle_core::safetensors::save(&tensors, &ckpt)?;
        let meta = CheckpointMeta {
            config: self.config.clone(),
            episodes_done,
            best_validation: best.map(|b| b.return_mean),
            best_score: best,
        };
        let meta_path = dir.join("checkpoint.json");
        let text = serde_json::to_string_pretty(&meta)
            .map_err(|e| TrainError::Checkpoint { path: meta_path.clone(), reason: e.to_string() })?;
        std::fs::write(&meta_path, text)
            .map_err(|source| TrainError::Io { path: meta_path.clone(), source })?;
        let policy = dir.join("policy.onnx");
        let mut weights = self.actor.weights()?;
        // The noise the policy trains with goes into the file, for sampled flight.
        let mut log_std = [0.0; MAX_ACTION_DIM];
        for (slot, v) in log_std.iter_mut().zip(self.log_std()?) {
            *slot = v;
        }
        weights.log_std = Some(log_std);
        save_policy(&policy, &weights)?;
        Ok((ckpt, policy))
    }

    fn load(&mut self, ckpt: &Path) -> Result<(usize, Option<Score>), TrainError> {
        let meta_path = ckpt.with_extension("json");
        let text = std::fs::read_to_string(&meta_path)
            .map_err(|source| TrainError::Io { path: meta_path.clone(), source })?;
        let meta: CheckpointMeta = serde_json::from_str(&text)
            .map_err(|e| TrainError::Checkpoint { path: meta_path.clone(), reason: e.to_string() })?;
        if meta.config.method != self.config.method {
            return Err(TrainError::Checkpoint {
                path: meta_path,
                reason: format!(
                    "a checkpoint of method {:?}, but training {:?}",
                    meta.config.method, self.config.method
                ),
            });
        }
        let tensors = candle_core::safetensors::load(ckpt, &self.dev)
            .map_err(|e| TrainError::Checkpoint { path: ckpt.to_owned(), reason: e.to_string() })?;
        let bad =
            |e: candle_core::Error| TrainError::Checkpoint { path: ckpt.to_owned(), reason: e.to_string() };
        self.actor.load("actor", &tensors).map_err(bad)?;
        self.critic.load("critic", &tensors).map_err(bad)?;
        let ls = tensors
            .get("log_std")
            .ok_or_else(|| TrainError::Checkpoint { path: ckpt.to_owned(), reason: "no log_std".into() })?;
        self.log_std.set(&ls.to_dtype(DType::F32)?).map_err(bad)?;
        self.refresh()?;
        // An older checkpoint knows only the best return: any checkpoint that solves a
        // validation episode outranks it.
        let best = meta.best_score.or(meta.best_validation.map(|r| Score { successes: 0, return_mean: r }));
        Ok((meta.episodes_done, best))
    }
}

/// Every variable the optimiser updates.
fn trainable(actor: &Net, critic: &Net, log_std: &Var, learn_noise: bool) -> Vec<Var> {
    let mut v = actor.vars();
    v.extend(critic.vars());
    if learn_noise {
        v.push(log_std.clone());
    }
    v
}

/// Every transition's advantage, in buffer order, with `w` of it taken from the robots it
/// sensed when it acted: `(1 − w)·A_i(k) + w·mean(A_i(k), A_j(k)…)`. Buffers start at the
/// same step of the episode and a robot that left it never comes back, so entry k of every
/// buffer is the same step.
fn team_advantages(buffers: &[Vec<Transition>], per_robot: &[Vec<f32>], w: f32) -> Vec<f32> {
    let mut out = Vec::with_capacity(per_robot.iter().map(Vec::len).sum());
    for (buf, own) in buffers.iter().zip(per_robot) {
        for (k, (t, a)) in buf.iter().zip(own).enumerate() {
            if w == 0.0 {
                out.push(*a);
                continue;
            }
            let (mut sum, mut count) = (*a, 1usize);
            for &j in &t.near {
                if let Some(b) = per_robot.get(j).and_then(|v| v.get(k)) {
                    sum += b;
                    count += 1;
                }
            }
            out.push((1.0 - w) * a + w * sum / count as f32);
        }
    }
    out
}

/// The raw output whose squash is `fraction` of the action's scale.
fn inverse_squash(kind: PolicyKind, fraction: f32) -> f32 {
    let f = fraction.clamp(-0.999, 0.999);
    match kind {
        PolicyKind::Gains => (f.max(0.001) / (1.0 - f.max(0.001))).ln(),
        PolicyKind::Turn => f.atanh(),
    }
}

/// Scales the gradients so their global L2 norm is at most `max_norm`.
fn clip_gradients(
    grads: &mut candle_core::backprop::GradStore,
    vars: &[Var],
    max_norm: f32,
) -> Result<(), TrainError> {
    let mut total = 0.0f32;
    for v in vars {
        if let Some(g) = grads.get(v.as_tensor()) {
            total += g.sqr()?.sum_all()?.to_scalar::<f32>()?;
        }
    }
    let norm = total.sqrt();
    if norm.is_finite() && norm > max_norm {
        let scale = f64::from(max_norm / norm);
        for v in vars {
            if let Some(g) = grads.remove(v.as_tensor()) {
                grads.insert(v.as_tensor(), (g * scale)?);
            }
        }
    }
    Ok(())
}

/// Per-episode random stream, so a resumed run draws what an uninterrupted one would.
fn episode_rng(seed: u64, episode: usize) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(
        seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (episode as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F),
    )
}

/// Trains per `config`, writing checkpoints and `policy.onnx` into `out`; `resume` starts
/// from a checkpoint (`checkpoint.safetensors` with its `checkpoint.json`).
pub fn train(
    config: &TrainConfig,
    out: &Path,
    resume: Option<&Path>,
    on_event: &mut dyn FnMut(Event<'_>),
) -> Result<TrainOutcome, TrainError> {
    std::fs::create_dir_all(out).map_err(|source| TrainError::Io { path: out.to_owned(), source })?;
    let mut learner = Learner::new(config)?;
    let (first, mut best_score) = match resume {
        Some(ckpt) => learner.load(ckpt)?,
        None => (0, None),
    };
    let mut validations = Vec::new();
    let mut best = out.join("best.onnx");
    let mut have_best = best_score.is_some() && best.exists();
    let arenas = arenas(config)?;
    let kind = config.method.kind();
    let started = Instant::now();
    let mut log = Vec::new();
    let mut paths = None;
    for episode in first..config.episodes {
        let lr = config.lr * config.lr_decay.powi(episode as i32);
        learner.opt.set_learning_rate(lr);
        let scenario = &arenas[episode % arenas.len()];
        learner.schedule_noise(episode)?;
        let mut rng = episode_rng(config.seed, episode);
        let layout = scenario.layout(rand::Rng::random(&mut rng))?;
        let mut env = TrainEnv::new(&layout, scenario.dt, kind, config.reward(), config.steps);
        let n = env.len();
        let mut buffers: Vec<Vec<Transition>> =
            (0..n).map(|_| Vec::with_capacity(config.update_every)).collect();
        let mut returns = vec![0.0f32; n];
        let mut terms = Terms::default();
        let (mut arrived, mut hit_r, mut hit_o) = (0usize, 0usize, 0usize);
        let (mut rollout_s, mut robot_steps) = (0.0f64, 0usize);
        let (mut update_s, mut updates, mut pl, mut vl) = (0.0f64, 0usize, 0.0f32, 0.0f32);
        let mut log_std = learner.log_std()?;
        let mut steps = 0;
        for t in 1..=config.steps {
            let t0 = Instant::now();
            let mut commands: Vec<Option<Command>> = vec![None; n];
            // This step's transitions, whose reward the step has yet to pay.
            let mut pending: Vec<Option<Transition>> = (0..n).map(|_| None).collect();
            for i in 0..n {
                if !env.is_active(i) {
                    continue;
                }
                let (obs, nearest) = env.observe(i);
                let mu = learner.fast.forward_raw(&obs);
                let mut raw = [0.0f32; 2];
                for d in 0..learner.dim {
                    let e: f32 = StandardNormal.sample(&mut rng);
                    raw[d] = mu[d] + log_std[d].exp() * e;
                }
                let lp = gaussian_log_prob(&raw[..learner.dim], &mu[..learner.dim], &log_std) as f32;
                commands[i] = Some(env.command(i, nearest.as_ref(), &kind.squash(&raw)));
                let value_obs = env.critic_observation(i, config.critic, obs.clone());
                let near = if config.team_credit > 0.0 { env.sensed(i) } else { Vec::new() };
                pending[i] =
                    Some(Transition { obs, value_obs, near, raw, log_prob: lp, reward: 0.0, done: false });
                robot_steps += 1;
            }
            let outcomes = env.step(&commands);
            rollout_s += t0.elapsed().as_secs_f64();
            for (i, (p, o)) in pending.into_iter().zip(outcomes).enumerate() {
                if let (Some(mut transition), Some(o)) = (p, o) {
                    returns[i] += o.reward;
                    terms.add(&o.terms);
                    arrived += usize::from(o.arrived);
                    hit_r += usize::from(o.hit_robot);
                    hit_o += usize::from(o.hit_obstacle);
                    transition.reward = o.reward;
                    transition.done = o.done;
                    buffers[i].push(transition);
                }
            }
            steps = t;
            let last = env.finished() || t == config.steps;
            if t % config.update_every == 0 || last {
                let u0 = Instant::now();
                let bootstrap: Vec<Option<Observation>> = (0..n)
                    .map(|i| {
                        env.is_active(i).then(|| {
                            let (obs, _) = env.observe(i);
                            env.critic_observation(i, config.critic, obs)
                        })
                    })
                    .collect();
                if let Some((p, v)) = learner.update(&mut buffers, &bootstrap)? {
                    pl += p;
                    vl += v;
                    updates += 1;
                    log_std = learner.log_std()?;
                }
                update_s += u0.elapsed().as_secs_f64();
            }
            if last {
                break;
            }
        }
        let entry = EpisodeLog {
            episode,
            scenario: scenario.name.clone(),
            return_mean: returns.iter().sum::<f32>() / n.max(1) as f32,
            terms: terms.scaled(1.0 / n.max(1) as f32),
            success: arrived == n && hit_r == 0 && hit_o == 0,
            arrived,
            robots: n,
            collisions_robot: hit_r,
            collisions_obstacle: hit_o,
            steps,
            lr,
            policy_loss: pl / updates.max(1) as f32,
            value_loss: vl / updates.max(1) as f32,
            entropy: crate::ppo::gaussian_entropy(&log_std) as f32,
            updates,
            env_steps_per_s: robot_steps as f64 / rollout_s.max(1e-9),
            update_ms: update_s * 1e3 / updates.max(1) as f64,
            wall_s: started.elapsed().as_secs_f64(),
        };
        on_event(Event::Episode(&entry));
        log.push(entry);
        let done = episode + 1;
        if done % config.checkpoint_every.max(1) == 0 || done == config.episodes {
            let mut validation = None;
            if config.validation_episodes > 0 {
                let mut v = validate(&learner, config, &arenas, done)?;
                v.best = best_score.is_none_or(|b| v.score().beats(&b));
                if v.best {
                    best_score = Some(v.score());
                }
                validation = Some(v);
            }
            let (ckpt, policy) = learner.save(out, done, best_score)?;
            on_event(Event::Checkpoint { episodes: done, policy: &policy });
            if let Some(v) = validation {
                if v.best {
                    best = out.join("best.onnx");
                    std::fs::copy(&policy, &best)
                        .map_err(|source| TrainError::Io { path: best.clone(), source })?;
                    have_best = true;
                }
                on_event(Event::Validation(&v));
                validations.push(v);
            }
            paths = Some((ckpt, policy));
        }
    }
    let (checkpoint, policy) = match paths {
        Some(p) => p,
        None => learner.save(out, first, best_score)?,
    };
    Ok(TrainOutcome { policy, checkpoint, log, best: have_best.then_some(best), validations })
}

/// Salt of the validation layouts' stream, apart from every training episode's.
const VALIDATION_STREAM: u64 = 0x5641_4C49_4441_5445;

/// Flies `config.validation_episodes` episodes per arena with the noise-free policy, the
/// one `policy.onnx` exports; it does not touch the learner or the training streams, so
/// validating changes nothing about the policy trained.
fn validate(
    learner: &Learner,
    config: &TrainConfig,
    arenas: &[Scenario],
    episodes: usize,
) -> Result<Validation, TrainError> {
    let kind = config.method.kind();
    let (mut total, mut robots_runs, mut successes, mut runs, mut collisions) = (0.0f64, 0usize, 0, 0, 0);
    for (a, scenario) in arenas.iter().enumerate() {
        for k in 0..config.validation_episodes {
            let mut rng = episode_rng(config.seed ^ VALIDATION_STREAM, a * 1000 + k);
            let layout = scenario.layout(rand::Rng::random(&mut rng))?;
            let mut env = TrainEnv::new(&layout, scenario.dt, kind, config.reward(), config.steps);
            let n = env.len();
            let (mut arrived, mut hits) = (0usize, 0usize);
            for _ in 0..config.steps {
                let mut commands: Vec<Option<Command>> = vec![None; n];
                for (i, c) in commands.iter_mut().enumerate() {
                    if env.is_active(i) {
                        let (obs, nearest) = env.observe(i);
                        let mu = learner.fast.forward_raw(&obs);
                        *c = Some(env.command(i, nearest.as_ref(), &kind.squash(&mu)));
                    }
                }
                for o in env.step(&commands).into_iter().flatten() {
                    total += f64::from(o.reward);
                    arrived += usize::from(o.arrived);
                    hits += usize::from(o.hit_robot) + usize::from(o.hit_obstacle);
                }
                if env.finished() {
                    break;
                }
            }
            robots_runs += n;
            runs += 1;
            successes += usize::from(arrived == n && hits == 0);
            collisions += hits;
        }
    }
    Ok(Validation {
        episodes,
        return_mean: (total / robots_runs.max(1) as f64) as f32,
        successes,
        runs,
        collisions,
        best: false,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn team_credit_mixes_in_the_advantages_of_the_robots_sensed_at_the_same_step() {
        let t = |near: &[usize]| Transition {
            obs: Observation::default(),
            value_obs: Observation::default(),
            near: near.to_vec(),
            raw: [0.0; 2],
            log_prob: 0.0,
            reward: 0.0,
            done: false,
        };
        // Robot 0 senses robot 1 at both steps, robot 1 (which left after one step) senses
        // robot 0, robot 2 senses robot 0 at step 1, when robot 1 has no transition.
        let buffers = vec![vec![t(&[1]), t(&[1])], vec![t(&[0])], vec![t(&[]), t(&[0, 1])]];
        let per_robot = vec![vec![1.0, 2.0], vec![-3.0], vec![5.0, 8.0]];
        assert_eq!(team_advantages(&buffers, &per_robot, 0.0), vec![1.0, 2.0, -3.0, 5.0, 8.0]);
        let full = team_advantages(&buffers, &per_robot, 1.0);
        assert_eq!(full, vec![-1.0, 2.0, -1.0, 5.0, 5.0]);
        let half = team_advantages(&buffers, &per_robot, 0.5);
        assert_eq!(half, vec![0.0, 2.0, -2.0, 5.0, 6.5]);
    }

    #[test]
    fn checkpoints_rank_by_episodes_solved_then_return() {
        let score = |successes, return_mean| Score { successes, return_mean };
        // The shipped PPO run's validation at episodes 950 and 900 (finding 13): the higher
        // return solves far fewer episodes.
        assert!(score(33, 743.4).beats(&score(12, 762.5)));
        assert!(!score(12, 762.5).beats(&score(33, 743.4)));
        assert!(score(50, 746.7).beats(&score(50, 720.2)));
        assert!(!score(50, 720.2).beats(&score(50, 720.2)), "a tie keeps the earlier checkpoint");
    }

    /// A one-step bandit: reward grows with the first raw output, so PPO must raise its
    /// mean; the same with the sign flipped must lower it.
    #[test]
    fn updates_move_the_mean_towards_higher_reward() {
        use rand::SeedableRng;
        for sign in [1.0f32, -1.0] {
            let config = TrainConfig { lr: 1e-3, ..TrainConfig::paper(TrainMethod::Rpf) };
            let mut learner = Learner::new(&config).unwrap();
            let mut rng = ChaCha8Rng::seed_from_u64(1);
            let obs = Observation::random(&mut rng, 3);
            let start = learner.fast.forward_raw(&obs)[0];
            for _ in 0..30 {
                let mu = learner.fast.forward_raw(&obs);
                let log_std = learner.log_std().unwrap();
                let mut buffers: Vec<Vec<Transition>> = vec![Vec::new()];
                for _ in 0..64 {
                    let mut raw = [0.0f32; 2];
                    for d in 0..2 {
                        let e: f32 = StandardNormal.sample(&mut rng);
                        raw[d] = mu[d] + log_std[d].exp() * e;
                    }
                    let log_prob = gaussian_log_prob(&raw, &mu[..2], &log_std) as f32;
                    buffers[0].push(Transition {
                        obs: obs.clone(),
                        value_obs: obs.clone(),
                        near: Vec::new(),
                        raw,
                        log_prob,
                        reward: sign * 100.0 * raw[0],
                        done: true,
                    });
                }
                learner.update(&mut buffers, &[None]).unwrap();
            }
            let end = learner.fast.forward_raw(&obs)[0];
            assert!(sign * (end - start) > 0.1, "sign {sign}: mean moved from {start} to {end}");
        }
    }

    #[test]
    fn the_paper_settings_give_the_paper_reward() {
        assert_eq!(TrainConfig::paper(TrainMethod::Rpf).reward(), Reward::default());
    }

    #[test]
    fn every_reward_setting_reaches_the_reward() {
        let c = TrainConfig {
            progress: Progress::Potential,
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
            (Progress::Potential, Collision::Continue, AfterArrival::Leave, 0.9, 0.0)
        );
        assert_eq!((r.robot_collision, r.obstacle_collision), (-1000.0, -1000.0));
    }

    #[test]
    fn vanilla_ppo_trains_among_small_obstacles() {
        let a = arenas(&TrainConfig::paper(TrainMethod::Ppo)).unwrap();
        assert_eq!(a[0].name, "arena-dense-6");
        assert!(
            a[0].obstacles.iter().all(
                |o| matches!(o, rpf_sim::scenario::ObstacleSpec::Circle { radius, .. } if *radius == 0.1)
            )
        );
        let r = arenas(&TrainConfig::paper(TrainMethod::Rpf)).unwrap();
        assert!(
            r[0].obstacles.iter().all(
                |o| matches!(o, rpf_sim::scenario::ObstacleSpec::Circle { radius, .. } if *radius == 0.5)
            )
        );
    }
}
