//! The policy network of the paper's Fig. 2 and its allocation-free forward pass.
//!
//! ```text
//! e_j = ReLU(W_e [o_loc; w_j] + b_e)            per neighbour, EMBED_DIM wide
//! c   = mean_j e_j                               (zeros when no neighbour is detected)
//! h₁  = ReLU(W₁ [o_loc; c] + b₁)                 HIDDEN wide
//! h₂  = ReLU(W₂ h₁ + b₂)                         HIDDEN wide
//! y   = W₃ h₂ + b₃                                one output per action dimension
//! ```
//!
//! A [`PolicyKind::Gains`] policy squashes y into (η, λ) ∈ [0, 0.1] × [0, 5] with a
//! sigmoid; a [`PolicyKind::Turn`] policy (the paper's vanilla PPO baseline) squashes its
//! single output into a ∈ [−2.5, 2.5] with tanh.
//!
//! [`PolicyWeights`] is the plain, heap-backed form that files and trainers exchange;
//! [`FastPolicy`] holds the same numbers in fixed-size, transposed arrays so that one
//! forward pass allocates nothing and vectorises (axpy form, see `docs/rpf.md`).
//!
//! Reading and writing ONNX files, and the shipped policies' bytes, are rpf-policy's: this
//! crate names a policy ([`PolicySource`]) and flies one, and links no ONNX runtime.

mod fast;
mod sampling;
mod shipped;
mod weights;

pub use fast::FastPolicy;
pub use sampling::{Correlated, RawNoise, Sampling, SamplingError};
pub use shipped::{PolicySource, Shipped};
pub use weights::{Linear, PolicyWeights};

use crate::observation::{LOCAL_DIM, NEIGHBOUR_DIM};

/// Width of the per-neighbour embedding e_j.
///
/// The paper gives no width; 64 is ample for a 7-value input and keeps the embedding
/// cheap next to the hidden layers.
pub const EMBED_DIM: usize = 64;
/// Width of each of the two hidden layers (the paper's training table: 2 × 256).
pub const HIDDEN: usize = 256;
/// Input width of the embedding, `[o_loc; w_j]`.
pub const EMBED_IN: usize = LOCAL_DIM + NEIGHBOUR_DIM;
/// Input width of the actor MLP, `[o_loc; c]`.
pub const ACTOR_IN: usize = LOCAL_DIM + EMBED_DIM;
/// The largest action dimension of any policy kind.
pub const MAX_ACTION_DIM: usize = 2;

/// Upper bound of η, the obstacle gain (the paper's action range).
pub const ETA_MAX: f64 = 0.1;
/// Upper bound of λ, the inter-robot gain (the paper's action range).
pub const LAMBDA_MAX: f64 = 5.0;
/// Bound of the vanilla PPO heading-change action a.
pub const TURN_MAX: f64 = 2.5;

/// What a policy's outputs mean.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PolicyKind {
    /// RPF: two outputs, the APF gains η and λ.
    Gains,
    /// Vanilla PPO: one output, the heading change a.
    Turn,
}

impl PolicyKind {
    /// Number of network outputs.
    pub const fn action_dim(self) -> usize {
        match self {
            PolicyKind::Gains => 2,
            PolicyKind::Turn => 1,
        }
    }

    /// The name stored in the ONNX metadata (`rpf.policy.kind`, written by rpf-policy).
    pub const fn name(self) -> &'static str {
        match self {
            PolicyKind::Gains => "gains",
            PolicyKind::Turn => "turn",
        }
    }

    /// The kind of a stored name.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "gains" => Some(PolicyKind::Gains),
            "turn" => Some(PolicyKind::Turn),
            _ => None,
        }
    }

    /// Per-output scale applied after the squashing function (the ONNX `action_scale`).
    pub const fn scale(self) -> [f32; MAX_ACTION_DIM] {
        match self {
            PolicyKind::Gains => [ETA_MAX as f32, LAMBDA_MAX as f32],
            PolicyKind::Turn => [TURN_MAX as f32, 0.0],
        }
    }

    /// Maps raw network outputs to the bounded action, exactly as the ONNX graph does.
    pub fn squash(self, raw: &[f32; MAX_ACTION_DIM]) -> [f32; MAX_ACTION_DIM] {
        let s = self.scale();
        match self {
            PolicyKind::Gains => [sigmoid(raw[0]) * s[0], sigmoid(raw[1]) * s[1]],
            PolicyKind::Turn => [raw[0].tanh() * s[0], 0.0],
        }
    }
}

fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

/// A bounded action of a policy.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PolicyAction {
    /// RPF gains.
    Gains {
        /// Obstacle gain η ∈ [0, 0.1].
        eta: f64,
        /// Inter-robot gain λ ∈ [0, 5].
        lambda: f64,
    },
    /// Vanilla PPO heading change a ∈ [−2.5, 2.5].
    Turn(f64),
}

impl PolicyAction {
    /// The action of squashed outputs `y` of a policy of `kind`.
    pub fn from_outputs(kind: PolicyKind, y: &[f32; MAX_ACTION_DIM]) -> Self {
        match kind {
            PolicyKind::Gains => PolicyAction::Gains { eta: f64::from(y[0]), lambda: f64::from(y[1]) },
            PolicyKind::Turn => PolicyAction::Turn(f64::from(y[0])),
        }
    }
}
