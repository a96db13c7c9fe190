//! The arithmetic of PPO-clip, on plain numbers: GAE, the Gaussian over raw outputs and
//! the log-probability of the bounded action, and the clipped surrogate.
//!
//! The policy samples a raw output x ~ N(μ, σ²) per action dimension; the robot flies the
//! bounded action a = squash(x) (sigmoid × [0.1, 5] for RPF's gains, 2.5·tanh for vanilla
//! PPO's turn). The probability ratio of PPO is taken on x: the Jacobian of the squash is
//! the same under the old and the new policy for the same x, so it cancels from
//! π_new(a)/π_old(a), and on x the ratio is exact without clipping x into a box.

use rpf_planner::PolicyKind;

/// ln √(2π).
const LN_SQRT_2PI: f64 = 0.918_938_533_204_672_8;
/// ln √(2π) as f32, for the tensor version of the log-density.
#[cfg(feature = "learner")]
pub(crate) const LN_SQRT_2PI_F32: f32 = 0.918_938_5;

/// Generalised advantage estimates and returns of one robot's trajectory segment.
///
/// `values[t]` is V(s_t); `dones[t]` says s_{t+1} is terminal (arrived or collided);
/// `bootstrap` is V of the state after the last transition (ignored when that one is
/// terminal). Returns `(advantages, returns)` with `returns = advantages + values`.
pub fn gae(
    rewards: &[f32],
    values: &[f32],
    dones: &[bool],
    bootstrap: f32,
    gamma: f32,
    lambda: f32,
) -> (Vec<f32>, Vec<f32>) {
    let n = rewards.len();
    assert!(values.len() == n && dones.len() == n, "one value and one done flag per reward");
    let mut adv = vec![0.0f32; n];
    let mut next_value = bootstrap;
    let mut next_adv = 0.0f32;
    for t in (0..n).rev() {
        let live = if dones[t] { 0.0 } else { 1.0 };
        let delta = rewards[t] + gamma * live * next_value - values[t];
        next_adv = delta + gamma * lambda * live * next_adv;
        adv[t] = next_adv;
        next_value = values[t];
    }
    let ret = adv.iter().zip(values).map(|(a, v)| a + v).collect();
    (adv, ret)
}

/// log N(x; μ, σ²) summed over dimensions, with σ = exp(log_std).
pub fn gaussian_log_prob(x: &[f32], mu: &[f32], log_std: &[f32]) -> f64 {
    x.iter()
        .zip(mu)
        .zip(log_std)
        .map(|((x, m), l)| {
            let z = f64::from(x - m) / f64::from(*l).exp();
            -0.5 * z * z - f64::from(*l) - LN_SQRT_2PI
        })
        .sum()
}

/// Entropy of the Gaussian, summed over dimensions.
pub fn gaussian_entropy(log_std: &[f32]) -> f64 {
    log_std.iter().map(|l| 0.5 + LN_SQRT_2PI + f64::from(*l)).sum()
}

/// ln |da/dx| of the squash of `kind`, summed over its dimensions.
pub fn squash_log_det(kind: PolicyKind, x: &[f32]) -> f64 {
    let scale = kind.scale();
    (0..kind.action_dim())
        .map(|d| {
            let x = f64::from(x[d]);
            let s = f64::from(scale[d]);
            match kind {
                // a = s·σ(x): da/dx = s·σ(x)(1 − σ(x)); ln σ(x) = −ln(1 + e^{−x}), computed stably.
                PolicyKind::Gains => s.ln() - softplus(-x) - softplus(x),
                // a = s·tanh(x): da/dx = s(1 − tanh²x) = 4s/(e^x + e^{−x})².
                PolicyKind::Turn => s.ln() + (4.0f64).ln() - 2.0 * (x.abs() + (-2.0 * x.abs()).exp().ln_1p()),
            }
        })
        .sum()
}

/// ln(1 + eˣ), without overflow.
fn softplus(x: f64) -> f64 {
    if x > 30.0 { x } else { x.exp().ln_1p() }
}

/// log-density of the bounded action a = squash(x) when x ~ N(μ, σ²): the change of
/// variables `log p(x) − ln |da/dx|`.
pub fn bounded_log_prob(kind: PolicyKind, x: &[f32], mu: &[f32], log_std: &[f32]) -> f64 {
    let d = kind.action_dim();
    gaussian_log_prob(&x[..d], &mu[..d], &log_std[..d]) - squash_log_det(kind, x)
}

/// The clipped surrogate of one sample, min(ρA, clip(ρ, 1 − ε, 1 + ε)A), to be maximised.
pub fn clipped_surrogate(ratio: f32, advantage: f32, clip: f32) -> f32 {
    (ratio * advantage).min(ratio.clamp(1.0 - clip, 1.0 + clip) * advantage)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f32, b: f32) -> bool {
        (a - b).abs() < 1e-5
    }

    #[test]
    fn gae_matches_hand_computation() {
        // γ = 0.5, λ = 0.5, three steps, not terminal, bootstrap V = 4.
        let (adv, ret) = gae(&[1.0, 0.0, 2.0], &[1.0, 2.0, 3.0], &[false; 3], 4.0, 0.5, 0.5);
        // δ₂ = 2 + 0.5·4 − 3 = 1;      A₂ = 1
        // δ₁ = 0 + 0.5·3 − 2 = −0.5;   A₁ = −0.5 + 0.25·1 = −0.25
        // δ₀ = 1 + 0.5·2 − 1 = 1;      A₀ = 1 + 0.25·(−0.25) = 0.9375
        assert!(close(adv[2], 1.0) && close(adv[1], -0.25) && close(adv[0], 0.9375), "{adv:?}");
        assert!(close(ret[0], 1.9375) && close(ret[1], 1.75) && close(ret[2], 4.0), "{ret:?}");
    }

    #[test]
    fn gae_stops_at_terminal_states() {
        // Terminal after step 1: nothing flows back from step 2 or the bootstrap.
        let (adv, _) = gae(&[1.0, 5.0, 7.0], &[0.5, 1.0, 2.0], &[false, true, false], 100.0, 0.9, 0.8);
        // A₁ = 5 − 1 = 4 (no γV after a terminal); A₀ = (1 + 0.9·1 − 0.5) + 0.72·4 = 4.28.
        assert!(close(adv[1], 4.0) && close(adv[0], 4.28), "{adv:?}");
        // A₂ = 7 + 0.9·100 − 2 = 95.
        assert!(close(adv[2], 95.0), "{adv:?}");
    }

    #[test]
    fn with_lambda_one_returns_are_discounted_sums() {
        let r = [1.0, 2.0, 3.0];
        let (_, ret) = gae(&r, &[0.3, -0.2, 0.9], &[false, false, true], 0.0, 0.9, 1.0);
        assert!(close(ret[0], 1.0 + 0.9 * 2.0 + 0.81 * 3.0) && close(ret[2], 3.0), "{ret:?}");
    }

    #[test]
    fn gaussian_log_prob_by_hand() {
        // N(1; 0, 1) = e^{−1/2}/√(2π): ln = −0.5 − 0.9189385.
        assert!((gaussian_log_prob(&[1.0], &[0.0], &[0.0]) - (-1.418_938_533)).abs() < 1e-6);
        // σ = e: z = (3 − 1)/e; ln p = −z²/2 − 1 − ln√(2π); two independent dims add.
        let z = 2.0 / std::f64::consts::E;
        let one = -0.5 * z * z - 1.0 - LN_SQRT_2PI;
        assert!((gaussian_log_prob(&[3.0, 3.0], &[1.0, 1.0], &[1.0, 1.0]) - 2.0 * one).abs() < 1e-6);
        assert!((gaussian_entropy(&[0.0]) - 1.418_938_533).abs() < 1e-6);
    }

    #[test]
    fn bounded_log_prob_is_the_change_of_variables() {
        // Gains at x = (0, 0): a = (0.05, 2.5), da/dx = (0.1/4, 5/4).
        let lp = bounded_log_prob(PolicyKind::Gains, &[0.0, 0.0], &[0.0, 0.0], &[0.0, 0.0]);
        let expected = 2.0 * (-LN_SQRT_2PI) - (0.025f64).ln() - (1.25f64).ln();
        // (The scales are f32, so agreement is to f32 precision.)
        assert!((lp - expected).abs() < 1e-6, "{lp} vs {expected}");
        // Turn at x = 0.5: da/dx = 2.5 (1 − tanh² 0.5).
        let t = 0.5f64.tanh();
        let lp = bounded_log_prob(PolicyKind::Turn, &[0.5, 0.0], &[0.2, 0.0], &[-0.5, 0.0]);
        let z = 0.3 / (-0.5f64).exp();
        let expected = -0.5 * z * z + 0.5 - LN_SQRT_2PI - (2.5 * (1.0 - t * t)).ln();
        assert!((lp - expected).abs() < 1e-6, "{lp} vs {expected}");
        // Far in the tails the Jacobian stays finite.
        assert!(squash_log_det(PolicyKind::Gains, &[80.0, -80.0]).is_finite());
        assert!(squash_log_det(PolicyKind::Turn, &[40.0, 0.0]).is_finite());
    }

    #[test]
    fn bounded_log_prob_integrates_to_one() {
        // Numerically: ∫ p(a) da over a ∈ (0, 0.1) for the η dimension alone.
        let (mu, ls) = (0.7f32, -0.3f32);
        let n = 20_000;
        let mut total = 0.0;
        for k in 1..n {
            let a = 0.1 * k as f64 / n as f64;
            let x = (a / (0.1 - a)).ln() as f32; // σ⁻¹(a / 0.1)
            let lp = gaussian_log_prob(&[x], &[mu], &[ls]) - {
                let s = 1.0 / (1.0 + (-f64::from(x)).exp());
                (0.1 * s * (1.0 - s)).ln()
            };
            total += lp.exp() * 0.1 / n as f64;
        }
        assert!((total - 1.0).abs() < 1e-3, "{total}");
    }

    #[test]
    fn surrogate_clips_in_the_direction_of_the_advantage() {
        assert_eq!(clipped_surrogate(1.5, 2.0, 0.2), 2.4); // capped at (1 + ε)A
        assert_eq!(clipped_surrogate(0.5, 2.0, 0.2), 1.0); // unclipped: min picks ρA
        assert_eq!(clipped_surrogate(0.5, -2.0, 0.2), -1.6); // capped at (1 − ε)A
        assert_eq!(clipped_surrogate(1.5, -2.0, 0.2), -3.0); // unclipped: min picks ρA
        assert_eq!(clipped_surrogate(1.1, 1.0, 0.2), 1.1);
    }
}
