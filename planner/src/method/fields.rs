//! The potential-field methods: RPF, vanilla APF, and vanilla PPO (which shares RPF's
//! observation and network but steers directly).

use std::sync::Arc;

use super::{Command, Info, Method};
use crate::apf::Forces;
use crate::geometry::{Surface, Vec2};
use crate::observation::Observation;
use crate::params::Params;
use crate::policy::{FastPolicy, PolicyKind, RawNoise, Sampling};
use crate::situation::Situation;
use crate::wall::soft_wall_following;

/// A policy of the wrong kind was given to a method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("the {method} method needs a `{}` policy, got a `{}` one", expected.name(), found.name())]
pub struct KindMismatch {
    /// The method.
    pub method: &'static str,
    /// The kind it needs.
    pub expected: PolicyKind,
    /// The kind it got.
    pub found: PolicyKind,
}

fn check(method: &'static str, policy: &FastPolicy, expected: PolicyKind) -> Result<(), KindMismatch> {
    if policy.kind() == expected {
        Ok(())
    } else {
        Err(KindMismatch { method, expected, found: policy.kind() })
    }
}

/// The paper's reinforced potential field, exactly as the paper flies it (`rpf-paper`):
/// the product's [`super::Rpf`] builds on it.
#[derive(Clone, Debug)]
pub struct RpfPaper {
    policy: Arc<FastPolicy>,
    sampling: Sampling,
    /// Robot i's offsets, for [`Sampling::Correlated`].
    noise: Vec<RawNoise>,
}

impl RpfPaper {
    /// RPF steered by the mean of a [`PolicyKind::Gains`] policy (shared between drones:
    /// parameter sharing, as in the paper).
    pub fn new(policy: Arc<FastPolicy>) -> Result<Self, KindMismatch> {
        RpfPaper::with_sampling(policy, Sampling::Mean)
    }

    /// RPF reading its gains as `sampling` says. A robot's random stream is made at its
    /// first tick, or before with [`Method::reserve`].
    pub fn with_sampling(policy: Arc<FastPolicy>, sampling: Sampling) -> Result<Self, KindMismatch> {
        check("rpf", &policy, PolicyKind::Gains)?;
        Ok(RpfPaper { policy, sampling, noise: Vec::new() })
    }

    /// How it reads its gains.
    pub fn sampling(&self) -> Sampling {
        self.sampling
    }
}

impl RpfPaper {
    /// The gains (η, λ) of `s.me` this tick, its nearest obstacle surface `nearest` given.
    pub fn gains(&mut self, params: &Params, s: &Situation<'_>, nearest: Option<&Surface>) -> (f64, f64) {
        let obs = Observation::new(params, s, nearest);
        let mut raw = self.policy.forward_raw(&obs);
        if let Sampling::Correlated(c) = self.sampling {
            self.reserve(s.robot + 1);
            let offset = self.noise[s.robot].next(&c);
            for (y, o) in raw.iter_mut().zip(offset).take(PolicyKind::Gains.action_dim()) {
                *y += o;
            }
        }
        let y = PolicyKind::Gains.squash(&raw);
        (f64::from(y[0]), f64::from(y[1]))
    }
}

impl Method for RpfPaper {
    fn plan(&mut self, params: &Params, s: &Situation<'_>) -> Command {
        let nearest = s.obstacles.nearest(&s.me.position);
        let (eta, lambda) = self.gains(params, s, nearest.as_ref());
        rpf_command(params, s, nearest.as_ref(), eta, lambda)
    }

    fn reserve(&mut self, robots: usize) {
        if let Sampling::Correlated(c) = &self.sampling {
            while self.noise.len() < robots {
                self.noise.push(RawNoise::new(c, self.noise.len()));
            }
        }
    }
}

/// RPF's decision for given gains: APF with soft wall-following. `nearest` is the
/// nearest obstacle surface of `s.me` (the caller has it from building the observation).
/// Trainers call this with sampled gains; [`RpfPaper`] with its policy's.
pub fn rpf_command(
    params: &Params,
    s: &Situation<'_>,
    nearest: Option<&Surface>,
    eta: f64,
    lambda: f64,
) -> Command {
    let forces = Forces::compute(params, &s.me, &s.goal, nearest, s.others, eta, lambda);
    let steer = soft_wall_following(&forces, &s.me.direction(), params.wall_threshold);
    let info = Info { gains: Some((eta, lambda)), area: Some(steer.area), ..Info::default() };
    Command::along(params, &s.me, &steer.force, info)
}

/// Vanilla PPO's decision for a heading change `a`: `F = norm(v + a v⊥)`.
pub fn turn_command(params: &Params, s: &Situation<'_>, a: f64) -> Command {
    let v = s.me.direction();
    let force = v + Vec2::new(-v.y, v.x) * a;
    Command::along(params, &s.me, &force, Info { turn: Some(a), ..Info::default() })
}

/// The paper's vanilla APF: fixed gains, the plain sum F_a + F_r + F_in, no wall-following.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Apf {
    /// Obstacle gain η.
    pub eta: f64,
    /// Inter-robot gain λ.
    pub lambda: f64,
}

impl Default for Apf {
    /// The paper's comparison settings, η = 0.05 and λ = 2.
    fn default() -> Self {
        Apf { eta: 0.05, lambda: 2.0 }
    }
}

impl Method for Apf {
    fn plan(&mut self, params: &Params, s: &Situation<'_>) -> Command {
        let nearest = s.obstacles.nearest(&s.me.position);
        let forces =
            Forces::compute(params, &s.me, &s.goal, nearest.as_ref(), s.others, self.eta, self.lambda);
        let info = Info { gains: Some((self.eta, self.lambda)), ..Info::default() };
        Command::along(params, &s.me, &forces.sum(), info)
    }
}

/// The paper's vanilla PPO baseline: `F = norm(v + a v⊥)` with a ∈ [−2.5, 2.5] from a
/// [`PolicyKind::Turn`] policy on the same observation as RPF.
///
/// v is the current direction of motion (the heading, so that a robot at rest turns from
/// where it faces) and v⊥ is v turned counter-clockwise: a > 0 turns left.
#[derive(Clone, Debug)]
pub struct Ppo {
    policy: Arc<FastPolicy>,
}

impl Ppo {
    /// Vanilla PPO steered by a [`PolicyKind::Turn`] policy.
    pub fn new(policy: Arc<FastPolicy>) -> Result<Self, KindMismatch> {
        check("ppo", &policy, PolicyKind::Turn)?;
        Ok(Ppo { policy })
    }
}

impl Method for Ppo {
    fn plan(&mut self, params: &Params, s: &Situation<'_>) -> Command {
        let nearest = s.obstacles.nearest(&s.me.position);
        let obs = Observation::new(params, s, nearest.as_ref());
        turn_command(params, s, f64::from(self.policy.forward(&obs)[0]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Obstacle, Obstacles};
    use crate::policy::{Correlated, PolicyWeights};
    use crate::situation::RobotState;
    use crate::wall::Area;

    #[test]
    fn apf_heads_along_the_force_sum_at_constant_speed() {
        let params = Params::default();
        let obstacles = Obstacles::new(vec![Obstacle::Circle { center: Vec2::new(0.0, -1.5), radius: 0.5 }]);
        let me = RobotState::facing(Vec2::zeros(), Vec2::new(3.0, 0.0));
        let others = [RobotState::at_rest(Vec2::new(-1.0, 0.0), 0.0)];
        let s = Situation { robot: 0, me, goal: Vec2::new(3.0, 0.0), obstacles: &obstacles, others: &others };
        let c = Apf::default().plan(&params, &s);
        // F = (1, 0) + (0, 0.045) + (0.5 − 2)(−1, 0) = (2.5, 0.045).
        let f = Vec2::new(2.5, 0.045);
        assert!((c.velocity - f / f.norm() * 0.5).norm() < 1e-12);
        assert!((c.heading - 0.045f64.atan2(2.5)).abs() < 1e-12);
    }

    #[test]
    fn rpf_uses_the_policy_gains_and_wall_following() {
        let params = Params::default();
        let policy = Arc::new(FastPolicy::new(&PolicyWeights::random(PolicyKind::Gains, 3)));
        // Straight at an obstacle that sits on the line to the goal, very close: area A or B.
        let obstacles = Obstacles::new(vec![Obstacle::Circle { center: Vec2::new(0.4, 0.0), radius: 0.25 }]);
        let me = RobotState::facing(Vec2::zeros(), Vec2::new(5.0, 0.0));
        let s = Situation { robot: 0, me, goal: Vec2::new(5.0, 0.0), obstacles: &obstacles, others: &[] };
        let c = RpfPaper::new(policy.clone()).unwrap().plan(&params, &s);
        let (eta, lambda) = c.info.gains.unwrap();
        assert!((0.0..=0.1).contains(&eta) && (0.0..=5.0).contains(&lambda));
        assert!(matches!(c.info.area, Some(Area::A | Area::B)));
        assert!((c.velocity.norm() - 0.5).abs() < 1e-12);
        // The same situation through the parts by hand.
        let nearest = obstacles.nearest(&me.position);
        let y = policy.forward(&Observation::new(&params, &s, nearest.as_ref()));
        assert_eq!((f64::from(y[0]), f64::from(y[1])), (eta, lambda));
        let forces = Forces::compute(&params, &me, &s.goal, nearest.as_ref(), &[], eta, lambda);
        let steer = soft_wall_following(&forces, &me.direction(), 1.0);
        assert!((c.velocity - steer.force.normalize() * 0.5).norm() < 1e-12);
    }

    /// The gains of robot `robot` over `ticks` ticks of the same situation.
    fn gains_over(rpf: &mut RpfPaper, robot: usize, ticks: usize) -> Vec<(f64, f64)> {
        let params = Params::default();
        let me = RobotState::facing(Vec2::zeros(), Vec2::new(5.0, 0.0));
        let others = [RobotState::at_rest(Vec2::new(1.5, 0.3), 2.0)];
        let s = Situation {
            robot,
            me,
            goal: Vec2::new(5.0, 0.0),
            obstacles: &Obstacles::none(),
            others: &others,
        };
        (0..ticks).map(|_| rpf.plan(&params, &s).info.gains.unwrap()).collect()
    }

    #[test]
    fn sampled_rpf_draws_per_robot_around_the_mean_and_repeats_with_its_seed() {
        let policy = Arc::new(FastPolicy::new(&PolicyWeights::random(PolicyKind::Gains, 3)));
        let mean = gains_over(&mut RpfPaper::new(policy.clone()).unwrap(), 0, 1)[0];
        let sampled = |seed| {
            let c = Correlated::new(Some([-1.5, -1.5]), 5.0, 0.1, seed).unwrap();
            let mut rpf = RpfPaper::with_sampling(policy.clone(), Sampling::Correlated(c)).unwrap();
            rpf.reserve(2);
            rpf
        };
        let mut rpf = sampled(0);
        let (a, b) = (gains_over(&mut rpf, 0, 300), gains_over(&mut rpf, 1, 300));
        assert_ne!(a, b, "two robots draw the same gains");
        assert!(a.iter().all(|g| g.0 != mean.0 && g.1 != mean.1), "a draw equals the mean");
        // A robot beyond the capacity given gets its stream at its first tick.
        let far = gains_over(&mut rpf, 5, 3);
        assert_eq!(far, gains_over(&mut sampled(0), 5, 3));
        // Around the mean: the logit of λ/5 scatters by about σ = e^(−1.5) ≈ 0.22.
        let logit = |l: f64| (l / 5.0 / (1.0 - l / 5.0)).ln();
        let spread = (a.iter().map(|g| (logit(g.1) - logit(mean.1)).powi(2)).sum::<f64>() / 300.0).sqrt();
        assert!((0.05..0.6).contains(&spread), "λ's logit spreads by {spread}");
        // Correlated: neighbouring ticks stay close, unlike independent draws of that spread.
        let step = a.windows(2).map(|w| (logit(w[1].1) - logit(w[0].1)).abs()).fold(0.0, f64::max);
        assert!(step < 0.25, "λ's logit jumps by {step} in one tick");
        // The same seed, the same draws; another seed, others.
        assert_eq!(gains_over(&mut sampled(0), 0, 300), a);
        assert_ne!(gains_over(&mut sampled(1), 0, 300), a);
        assert_eq!(rpf.sampling(), sampled(0).sampling());
    }

    #[test]
    fn ppo_turns_the_heading_by_the_action() {
        let params = Params::default();
        let mut w = PolicyWeights::random(PolicyKind::Turn, 3);
        // Saturate: a = +2.5, a left turn by atan(2.5).
        w.output.weight.iter_mut().for_each(|v| *v = 0.0);
        w.output.bias = vec![50.0];
        let mut ppo = Ppo::new(Arc::new(FastPolicy::new(&w))).unwrap();
        let me = RobotState::at_rest(Vec2::zeros(), 0.0);
        let s =
            Situation { robot: 0, me, goal: Vec2::new(5.0, 0.0), obstacles: &Obstacles::none(), others: &[] };
        let c = ppo.plan(&params, &s);
        assert!((c.heading - 2.5f64.atan()).abs() < 1e-6);
        assert!((c.info.turn.unwrap() - 2.5).abs() < 1e-6);
    }

    #[test]
    fn methods_refuse_the_wrong_kind_of_policy() {
        let turn = Arc::new(FastPolicy::new(&PolicyWeights::random(PolicyKind::Turn, 0)));
        let err = RpfPaper::new(turn).unwrap_err();
        assert_eq!(err.to_string(), "the rpf method needs a `gains` policy, got a `turn` one");
        let gains = Arc::new(FastPolicy::new(&PolicyWeights::random(PolicyKind::Gains, 0)));
        assert!(Ppo::new(gains).is_err());
    }
}
