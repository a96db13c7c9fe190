//! The heap-backed weights of a policy, as files and trainers exchange them.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{ACTOR_IN, EMBED_DIM, EMBED_IN, HIDDEN, MAX_ACTION_DIM, PolicyKind};

/// A fully connected layer, `y = W x + b`, with W stored row-major as `[outputs][inputs]`
/// (the PyTorch and candle convention).
#[derive(Clone, Debug, PartialEq)]
pub struct Linear {
    /// Number of inputs.
    pub inputs: usize,
    /// Number of outputs.
    pub outputs: usize,
    /// `outputs × inputs` weights, row-major.
    pub weight: Vec<f32>,
    /// `outputs` biases.
    pub bias: Vec<f32>,
}

impl Linear {
    /// A layer initialised as PyTorch's `nn.Linear` does: uniform in ±1/√inputs.
    pub fn random(inputs: usize, outputs: usize, rng: &mut impl Rng) -> Self {
        let bound = 1.0 / (inputs as f32).sqrt();
        Linear {
            inputs,
            outputs,
            weight: (0..inputs * outputs).map(|_| rng.random_range(-bound..bound)).collect(),
            bias: (0..outputs).map(|_| rng.random_range(-bound..bound)).collect(),
        }
    }

    /// The weight from input `i` to output `o`.
    pub fn w(&self, o: usize, i: usize) -> f32 {
        self.weight[o * self.inputs + i]
    }

    /// `W x + b`, the slow reference used by tests and trainers.
    pub fn apply(&self, x: &[f32]) -> Vec<f32> {
        (0..self.outputs)
            .map(|o| self.bias[o] + (0..self.inputs).map(|i| self.w(o, i) * x[i]).sum::<f32>())
            .collect()
    }

    fn has_shape(&self, inputs: usize, outputs: usize) -> bool {
        self.inputs == inputs
            && self.outputs == outputs
            && self.weight.len() == inputs * outputs
            && self.bias.len() == outputs
    }
}

/// All weights of a policy network (see the module docs of [`crate::policy`]).
#[derive(Clone, Debug, PartialEq)]
pub struct PolicyWeights {
    /// What the outputs mean.
    pub kind: PolicyKind,
    /// W_e, b_e: `[o_loc; w_j]` (7) → EMBED_DIM. Columns 0–3 act on o_loc, 4–6 on w_j.
    pub embed: Linear,
    /// First hidden layer: `[o_loc; c]` (68) → HIDDEN.
    pub hidden1: Linear,
    /// Second hidden layer: HIDDEN → HIDDEN.
    pub hidden2: Linear,
    /// Output layer: HIDDEN → action dimension.
    pub output: Linear,
    /// The log standard deviation of the Gaussian on the raw outputs that the policy was
    /// trained with (the first `kind.action_dim()` entries), when the file records it:
    /// sampled flight ([`crate::Sampling`]) draws with it.
    pub log_std: Option<[f32; MAX_ACTION_DIM]>,
}

impl PolicyWeights {
    /// Freshly initialised weights, the same for the same seed.
    pub fn random(kind: PolicyKind, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        PolicyWeights {
            kind,
            embed: Linear::random(EMBED_IN, EMBED_DIM, &mut rng),
            hidden1: Linear::random(ACTOR_IN, HIDDEN, &mut rng),
            hidden2: Linear::random(HIDDEN, HIDDEN, &mut rng),
            output: Linear::random(HIDDEN, kind.action_dim(), &mut rng),
            log_std: None,
        }
    }

    /// Whether every layer has the architecture's shape; names the first that does not.
    pub fn check_shapes(&self) -> Result<(), &'static str> {
        let layers = [
            (&self.embed, EMBED_IN, EMBED_DIM, "embed"),
            (&self.hidden1, ACTOR_IN, HIDDEN, "hidden1"),
            (&self.hidden2, HIDDEN, HIDDEN, "hidden2"),
            (&self.output, HIDDEN, self.kind.action_dim(), "output"),
        ];
        for (layer, i, o, name) in layers {
            if !layer.has_shape(i, o) {
                return Err(name);
            }
        }
        Ok(())
    }

    /// The squashed action for one observation, computed the slow, obvious way: the
    /// reference the fast forward and the ONNX graph are both tested against.
    pub fn reference_forward(&self, local: &[f32], neighbours: &[[f32; 3]]) -> Vec<f32> {
        let mut c = vec![0.0f32; EMBED_DIM];
        for w in neighbours {
            let x: Vec<f32> = local.iter().chain(w.iter()).copied().collect();
            for (ci, e) in c.iter_mut().zip(self.embed.apply(&x)) {
                *ci += e.max(0.0);
            }
        }
        if !neighbours.is_empty() {
            for ci in &mut c {
                *ci /= neighbours.len() as f32;
            }
        }
        let x: Vec<f32> = local.iter().chain(c.iter()).copied().collect();
        let h1: Vec<f32> = self.hidden1.apply(&x).into_iter().map(|v| v.max(0.0)).collect();
        let h2: Vec<f32> = self.hidden2.apply(&h1).into_iter().map(|v| v.max(0.0)).collect();
        let y = self.output.apply(&h2);
        let mut raw = [0.0f32; 2];
        raw[..y.len()].copy_from_slice(&y);
        let out = self.kind.squash(&raw);
        out[..self.kind.action_dim()].to_vec()
    }
}
