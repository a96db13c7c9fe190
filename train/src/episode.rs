//! One training episode: the noisy policy acts for every robot, the world steps, and every
//! `update_every` steps (and at the episode's end) the learner updates on what was flown.

use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rpf_kinematic::Scenario;
use rpf_kinematic::reward::{StepOutcome, Terms};
use rpf_planner::{Command, Observation};
use serde::{Deserialize, Serialize};

use crate::config::TrainConfig;
use crate::env::TrainEnv;
use crate::error::TrainError;
use crate::learner::{Learner, Transition};
use crate::ppo::gaussian_log_prob;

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

/// Per-episode random stream, so a resumed run draws what an uninterrupted one would.
pub(crate) fn episode_rng(seed: u64, episode: usize) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(
        seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (episode as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F),
    )
}

/// Runs episode `episode` in `scenario` with learning rate `lr` (already set), updating
/// `learner` as it goes; `started` is when the run started, for the log's wall time.
pub(crate) fn run_episode(
    learner: &mut Learner,
    config: &TrainConfig,
    scenario: &Scenario,
    episode: usize,
    lr: f64,
    started: Instant,
) -> Result<EpisodeLog, TrainError> {
    let kind = config.method.kind();
    let mut rng = episode_rng(config.seed, episode);
    let layout = scenario.layout(rand::Rng::random(&mut rng))?;
    let mut env = TrainEnv::new(&layout, scenario.dt, kind, config.reward(), config.steps);
    let n = env.len();
    // A buffer holds at most `update_every` transitions, and never more than an episode's.
    let window = config.update_every.min(config.steps);
    let mut buffers: Vec<Vec<Transition>> = (0..n).map(|_| Vec::with_capacity(window)).collect();
    let mut tally = Tally::new(n);
    let mut log_std = learner.log_std()?;
    for t in 1..=config.steps {
        let t0 = Instant::now();
        let (commands, pending) = act(learner, config, &mut env, &mut rng, &log_std, &mut tally);
        let outcomes = env.step(&commands);
        tally.rollout_s += t0.elapsed().as_secs_f64();
        tally.pay(pending, outcomes, &mut buffers);
        tally.steps = t;
        let last = env.finished() || t == config.steps;
        if t % config.update_every == 0 || last {
            let u0 = Instant::now();
            if let Some((p, v)) = update(learner, config, &mut env, &mut buffers)? {
                tally.policy_loss += p;
                tally.value_loss += v;
                tally.updates += 1;
                log_std = learner.log_std()?;
            }
            tally.update_s += u0.elapsed().as_secs_f64();
        }
        if last {
            break;
        }
    }
    Ok(tally.log(episode, &scenario.name, lr, &log_std, started))
}

/// Every active robot acts with the noisy policy: this step's commands, and its
/// transitions, whose reward the step has yet to pay.
fn act(
    learner: &Learner,
    config: &TrainConfig,
    env: &mut TrainEnv,
    rng: &mut ChaCha8Rng,
    log_std: &[f32],
    tally: &mut Tally,
) -> (Vec<Option<Command>>, Vec<Option<Transition>>) {
    let kind = config.method.kind();
    let n = env.len();
    let mut commands: Vec<Option<Command>> = vec![None; n];
    let mut pending: Vec<Option<Transition>> = (0..n).map(|_| None).collect();
    for i in 0..n {
        if !env.is_active(i) {
            continue;
        }
        let (obs, nearest) = env.observe(i);
        let mu = learner.fast.forward_raw(&obs);
        let mut raw = [0.0f32; 2];
        for d in 0..learner.dim {
            let e: f32 = StandardNormal.sample(rng);
            raw[d] = mu[d] + log_std[d].exp() * e;
        }
        let lp = gaussian_log_prob(&raw[..learner.dim], &mu[..learner.dim], log_std) as f32;
        commands[i] = Some(env.command(i, nearest.as_ref(), &kind.squash(&raw)));
        let value_obs = env.critic_observation(i, config.critic, obs.clone());
        let near = if config.team_credit > 0.0 { env.sensed(i) } else { Vec::new() };
        pending[i] = Some(Transition { obs, value_obs, near, raw, log_prob: lp, reward: 0.0, done: false });
        tally.robot_steps += 1;
    }
    (commands, pending)
}

/// One update on the buffers, bootstrapped from what the critic sees of every robot still
/// acting; the losses, if there was anything to learn from.
fn update(
    learner: &mut Learner,
    config: &TrainConfig,
    env: &mut TrainEnv,
    buffers: &mut [Vec<Transition>],
) -> Result<Option<(f32, f32)>, TrainError> {
    let bootstrap: Vec<Option<Observation>> = (0..env.len())
        .map(|i| {
            env.is_active(i).then(|| {
                let (obs, _) = env.observe(i);
                env.critic_observation(i, config.critic, obs)
            })
        })
        .collect();
    learner.update(buffers, &bootstrap)
}

/// What an episode has counted so far.
struct Tally {
    /// Undiscounted return per robot.
    returns: Vec<f32>,
    terms: Terms,
    arrived: usize,
    hit_robot: usize,
    hit_obstacle: usize,
    /// Wall time of the rollout (acting and stepping), s.
    rollout_s: f64,
    robot_steps: usize,
    /// Wall time of the updates, s.
    update_s: f64,
    updates: usize,
    /// Sums over the updates.
    policy_loss: f32,
    value_loss: f32,
    steps: usize,
}

impl Tally {
    fn new(robots: usize) -> Self {
        Tally {
            returns: vec![0.0; robots],
            terms: Terms::default(),
            arrived: 0,
            hit_robot: 0,
            hit_obstacle: 0,
            rollout_s: 0.0,
            robot_steps: 0,
            update_s: 0.0,
            updates: 0,
            policy_loss: 0.0,
            value_loss: 0.0,
            steps: 0,
        }
    }

    /// Pays every robot that acted its step's reward and files the transition.
    fn pay(
        &mut self,
        pending: Vec<Option<Transition>>,
        outcomes: Vec<Option<StepOutcome>>,
        buffers: &mut [Vec<Transition>],
    ) {
        for (i, (p, o)) in pending.into_iter().zip(outcomes).enumerate() {
            if let (Some(mut transition), Some(o)) = (p, o) {
                self.returns[i] += o.reward;
                self.terms.add(&o.terms);
                self.arrived += usize::from(o.arrived);
                self.hit_robot += usize::from(o.hit_robot);
                self.hit_obstacle += usize::from(o.hit_obstacle);
                transition.reward = o.reward;
                transition.done = o.done;
                buffers[i].push(transition);
            }
        }
    }

    /// The episode's log entry.
    fn log(&self, episode: usize, scenario: &str, lr: f64, log_std: &[f32], started: Instant) -> EpisodeLog {
        let n = self.returns.len();
        let updates = self.updates.max(1);
        EpisodeLog {
            episode,
            scenario: scenario.to_owned(),
            return_mean: self.returns.iter().sum::<f32>() / n.max(1) as f32,
            terms: self.terms.scaled(1.0 / n.max(1) as f32),
            success: self.arrived == n && self.hit_robot == 0 && self.hit_obstacle == 0,
            arrived: self.arrived,
            robots: n,
            collisions_robot: self.hit_robot,
            collisions_obstacle: self.hit_obstacle,
            steps: self.steps,
            lr,
            policy_loss: self.policy_loss / updates as f32,
            value_loss: self.value_loss / updates as f32,
            entropy: crate::ppo::gaussian_entropy(log_std) as f32,
            updates: self.updates,
            env_steps_per_s: self.robot_steps as f64 / self.rollout_s.max(1e-9),
            update_ms: self.update_s * 1e3 / updates as f64,
            wall_s: started.elapsed().as_secs_f64(),
        }
    }
}
