//! The learner: the actor and critic candle trains, the exploration noise, the optimiser,
//! and one PPO-clip update over every robot's transitions (the paper's "Optimization by
//! PPO", with parameter sharing: one actor and one critic for all robots).

use candle_core::{Device, Tensor, Var};
use candle_nn::{AdamW, Optimizer, ParamsAdamW};
use rpf_planner::{FastPolicy, Observation, PolicyKind, PolicyWeights};

use crate::config::TrainConfig;
use crate::error::TrainError;
use crate::net::{Batch, Net};
use crate::ppo::gae;

/// One robot's step, as the update needs it.
pub(crate) struct Transition {
    /// What the actor saw.
    pub(crate) obs: Observation,
    /// What the critic sees in the same state.
    pub(crate) value_obs: Observation,
    /// The robots within d_r of this one when it acted (indices into the episode's robots).
    pub(crate) near: Vec<usize>,
    /// The raw (unsquashed) sample it acted with.
    pub(crate) raw: [f32; 2],
    /// The sample's log-density under the policy that drew it (PPO's old policy).
    pub(crate) log_prob: f32,
    /// What the step paid.
    pub(crate) reward: f32,
    /// The robot left the episode with this step.
    pub(crate) done: bool,
}

/// The learner: actor, critic, noise, optimiser.
pub(crate) struct Learner {
    pub(crate) config: TrainConfig,
    pub(crate) dev: Device,
    pub(crate) actor: Net,
    pub(crate) critic: Net,
    pub(crate) log_std: Var,
    opt: AdamW,
    pub(crate) fast: FastPolicy,
    pub(crate) dim: usize,
}

impl Learner {
    /// A learner whose untrained actor takes `config.init_action` everywhere.
    pub(crate) fn new(config: &TrainConfig) -> Result<Self, TrainError> {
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

    /// Sets the optimiser's learning rate (the run decays it per episode).
    pub(crate) fn set_learning_rate(&mut self, lr: f64) {
        self.opt.set_learning_rate(lr);
    }

    /// The exploration noise's log standard deviation, per action dimension.
    pub(crate) fn log_std(&self) -> Result<Vec<f32>, TrainError> {
        Ok(self.log_std.as_tensor().to_vec1::<f32>()?)
    }

    /// Copies the actor into the allocation-free forward the rollouts use.
    pub(crate) fn refresh(&mut self) -> Result<(), TrainError> {
        self.fast = FastPolicy::new(&self.actor.weights()?);
        Ok(())
    }

    /// The critic's values of `obs`.
    pub(crate) fn values(&self, obs: &[&Observation]) -> Result<Vec<f32>, TrainError> {
        if obs.is_empty() {
            return Ok(Vec::new());
        }
        let v = self.critic.forward(&Batch::new(obs, &self.dev)?)?;
        Ok(v.flatten_all()?.to_vec1::<f32>()?)
    }

    /// One PPO update on the transitions of every robot; `bootstrap[i]` is what the critic
    /// sees of robot i now if it is still acting.
    pub(crate) fn update(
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

    /// Every variable the optimiser updates now.
    fn all_vars(&self) -> Vec<Var> {
        trainable(&self.actor, &self.critic, &self.log_std, self.config.final_log_std.is_none())
    }

    /// Sets the scheduled noise of `episode`, if the noise is scheduled.
    pub(crate) fn schedule_noise(&mut self, episode: usize) -> Result<(), TrainError> {
        if let Some(last) = self.config.final_log_std {
            let span = self.config.episodes.saturating_sub(1).max(1) as f32;
            let f = (episode as f32 / span).min(1.0);
            let v = self.config.init_log_std + f * (last - self.config.init_log_std);
            self.log_std.set(&Tensor::from_vec(vec![v; self.dim], self.dim, &self.dev)?)?;
        }
        Ok(())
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

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};

    use super::*;
    use crate::config::TrainMethod;
    use crate::ppo::gaussian_log_prob;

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

    /// A one-step bandit: reward grows with the first raw output, so PPO must raise its
    /// mean; the same with the sign flipped must lower it.
    #[test]
    fn updates_move_the_mean_towards_higher_reward() {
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
}
