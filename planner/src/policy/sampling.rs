//! How a flying policy's gains are read: its mean, or draws from the Gaussian it was
//! trained with, correlated in time (docs/rpf.md, "Sampled gains").
//!
//! Why draws at all: every robot of a fleet runs the same network, so robots in the same
//! situation get the same gains. In a symmetric swap (robots on a circle, each for the
//! opposite point) the mean keeps the fleet symmetric and the robots meet in the middle
//! together; the training, which always sampled, never had to solve that. Drawn gains
//! break the tie. Why correlated: draws that are independent from tick to tick change the
//! heading every tick (motion smoothness ξ 0.23 against 0.09 for the mean in
//! `circle-8-r3`); a draw that wanders with a correlation time of seconds does not.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::MAX_ACTION_DIM;

/// How [`crate::Rpf`] turns the network's output into gains.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sampling {
    /// The squashed mean output: the same gains for the same observation.
    Mean,
    /// Draws from the policy's Gaussian, correlated in time, one stream per robot.
    Correlated(Correlated),
}

/// The parameters of correlated draws.
///
/// Each raw output of each robot gets an offset that follows
/// `x ← ρ x + √(1 − ρ²) σ ε` (ε standard normal, ρ = e^(−tick/τ)), started from its
/// stationary law N(0, σ²). So at every tick the raw output is distributed as the
/// training's `N(μ, σ²)`, only not independently of the tick before.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Correlated {
    std: [f32; MAX_ACTION_DIM],
    rho: f32,
    seed: u64,
}

/// Why correlated draws could not be set up.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum SamplingError {
    /// The policy file records no exploration noise (`policy.log_std`).
    #[error("the policy records no exploration noise (`policy.log_std`) to draw gains with")]
    NoNoise,
    /// The correlation time or the tick is not a positive finite number of seconds.
    #[error("correlation time {correlation_s} s and tick {tick_s} s must be positive and finite")]
    Time {
        /// The correlation time τ.
        correlation_s: f64,
        /// The planner's tick.
        tick_s: f64,
    },
}

impl Correlated {
    /// τ of the shipped configuration: 5 s, chosen on the training arenas (docs/rpf.md).
    pub const DEFAULT_CORRELATION_S: f64 = 5.0;

    /// Draws with the policy's `log_std` (from [`crate::PolicyWeights::log_std`]),
    /// correlation time `correlation_s` for a planner that ticks every `tick_s`; `seed`
    /// picks the streams (robot i draws from stream i of it).
    pub fn new(
        log_std: Option<[f32; MAX_ACTION_DIM]>,
        correlation_s: f64,
        tick_s: f64,
        seed: u64,
    ) -> Result<Self, SamplingError> {
        let log_std = log_std.ok_or(SamplingError::NoNoise)?;
        let positive = |t: f64| t.is_finite() && t > 0.0;
        if !positive(correlation_s) || !positive(tick_s) {
            return Err(SamplingError::Time { correlation_s, tick_s });
        }
        Ok(Correlated { std: log_std.map(f32::exp), rho: (-tick_s / correlation_s).exp() as f32, seed })
    }

    /// σ on each raw output.
    pub fn std(&self) -> [f32; MAX_ACTION_DIM] {
        self.std
    }

    /// The correlation from one tick to the next, ρ.
    pub fn rho(&self) -> f32 {
        self.rho
    }
}

/// One robot's offsets: its own random stream and the offsets of the last tick.
#[derive(Clone, Debug)]
pub struct RawNoise {
    rng: ChaCha8Rng,
    offset: Option<[f32; MAX_ACTION_DIM]>,
}

impl RawNoise {
    /// The offsets of robot `robot` under `c`'s seed.
    pub fn new(c: &Correlated, robot: usize) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(c.seed);
        rng.set_stream(robot as u64);
        RawNoise { rng, offset: None }
    }

    /// This tick's offsets, to add to the raw outputs.
    pub fn next(&mut self, c: &Correlated) -> [f32; MAX_ACTION_DIM] {
        let mut draw = || -> f32 { StandardNormal.sample(&mut self.rng) };
        let offset = match self.offset {
            None => std::array::from_fn(|k| c.std[k] * draw()),
            Some(last) => {
                let fresh = (1.0 - c.rho * c.rho).max(0.0).sqrt();
                std::array::from_fn(|k| c.rho * last[k] + fresh * c.std[k] * draw())
            }
        };
        self.offset = Some(offset);
        offset
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn correlated(tau: f64) -> Correlated {
        Correlated::new(Some([-1.5, -1.0]), tau, 0.1, 7).unwrap()
    }

    /// Mean, variance and lag-1 correlation of 20 000 ticks of one output.
    fn moments(c: &Correlated, k: usize) -> (f64, f64, f64) {
        let mut noise = RawNoise::new(c, 0);
        let x: Vec<f64> = (0..20_000).map(|_| f64::from(noise.next(c)[k])).collect();
        let n = x.len() as f64;
        let mean = x.iter().sum::<f64>() / n;
        let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
        let lag = x.windows(2).map(|w| (w[0] - mean) * (w[1] - mean)).sum::<f64>() / (n - 1.0) / var;
        (mean, var, lag)
    }

    #[test]
    fn each_tick_is_distributed_as_the_policy_s_gaussian() {
        // τ = 0.5 s: ρ = e^(−0.2) ≈ 0.819, enough independent stretches in 20 000 ticks.
        let c = correlated(0.5);
        for (k, log_std) in [(0, -1.5f64), (1, -1.0)] {
            let (mean, var, lag) = moments(&c, k);
            let sigma2 = (2.0 * log_std).exp();
            assert!(mean.abs() < 0.03, "output {k}: mean {mean}");
            assert!((var / sigma2 - 1.0).abs() < 0.1, "output {k}: variance {var}, σ² {sigma2}");
            assert!((lag - f64::from(c.rho())).abs() < 0.03, "output {k}: lag-1 correlation {lag}");
        }
        assert!((f64::from(c.rho()) - (-0.2f64).exp()).abs() < 1e-6);
    }

    #[test]
    fn robots_draw_from_their_own_streams_and_a_seed_repeats_them() {
        let c = correlated(5.0);
        let run = |robot| {
            let mut n = RawNoise::new(&c, robot);
            (0..50).map(|_| n.next(&c)).collect::<Vec<_>>()
        };
        assert_eq!(run(3), run(3));
        assert_ne!(run(3), run(4));
        let other_seed = Correlated::new(Some([-1.5, -1.0]), 5.0, 0.1, 8).unwrap();
        let mut n = RawNoise::new(&other_seed, 3);
        assert_ne!(n.next(&other_seed), run(3)[0]);
    }

    #[test]
    fn a_long_correlation_time_changes_the_offset_little_per_tick() {
        let c = correlated(5.0);
        let mut n = RawNoise::new(&c, 0);
        let mut last = n.next(&c);
        let mut biggest = 0.0f32;
        for _ in 0..1000 {
            let now = n.next(&c);
            biggest = biggest.max((now[0] - last[0]).abs());
            last = now;
        }
        // √(1 − ρ²) σ ≈ 0.2 · 0.223 per tick, so no step beyond about 5 of those.
        assert!(biggest < 0.25, "largest step {biggest}");
    }

    #[test]
    fn bad_settings_are_refused() {
        assert_eq!(Correlated::new(None, 5.0, 0.1, 0), Err(SamplingError::NoNoise));
        for (tau, tick) in [(0.0, 0.1), (5.0, 0.0), (f64::NAN, 0.1), (5.0, f64::INFINITY), (-1.0, 0.1)] {
            assert!(matches!(Correlated::new(Some([0.0; 2]), tau, tick, 0), Err(SamplingError::Time { .. })));
        }
    }
}
