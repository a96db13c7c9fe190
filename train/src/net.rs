//! The policy architecture in candle, for the gradient step only; rollouts run the
//! planner's allocation-free forward on the same weights.

use std::collections::HashMap;

use candle_core::{D, DType, Device, Result, Tensor, Var};
use rpf_planner::observation::{LOCAL_DIM, MAX_NEIGHBOURS, NEIGHBOUR_DIM};
use rpf_planner::policy::{EMBED_DIM, Linear};
use rpf_planner::{Observation, PolicyKind, PolicyWeights};

/// One network (actor or critic) as candle variables.
pub struct Net {
    kind: PolicyKind,
    vars: Vec<(&'static str, Var)>,
}

/// Observations stacked for candle: `local [B, 4]`, `neighbours [B, 16, 3]`, `mask [B, 16]`.
pub struct Batch {
    /// o_loc rows.
    pub local: Tensor,
    /// w_j rows, zero padded.
    pub neighbours: Tensor,
    /// 1 for real neighbours.
    pub mask: Tensor,
}

impl Batch {
    /// Stacks `obs`.
    pub fn new(obs: &[&Observation], dev: &Device) -> Result<Self> {
        let b = obs.len();
        let mut local = Vec::with_capacity(b * LOCAL_DIM);
        let mut neighbours = vec![0.0f32; b * MAX_NEIGHBOURS * NEIGHBOUR_DIM];
        let mut mask = vec![0.0f32; b * MAX_NEIGHBOURS];
        for (i, o) in obs.iter().enumerate() {
            local.extend_from_slice(&o.local);
            for (j, w) in o.neighbours.iter().enumerate() {
                let at = (i * MAX_NEIGHBOURS + j) * NEIGHBOUR_DIM;
                neighbours[at..at + NEIGHBOUR_DIM].copy_from_slice(w);
                mask[i * MAX_NEIGHBOURS + j] = 1.0;
            }
        }
        Ok(Batch {
            local: Tensor::from_vec(local, (b, LOCAL_DIM), dev)?,
            neighbours: Tensor::from_vec(neighbours, (b, MAX_NEIGHBOURS, NEIGHBOUR_DIM), dev)?,
            mask: Tensor::from_vec(mask, (b, MAX_NEIGHBOURS), dev)?,
        })
    }
}

const NAMES: [&str; 9] = [
    "embed.local.weight",
    "embed.neighbour.weight",
    "embed.bias",
    "hidden1.weight",
    "hidden1.bias",
    "hidden2.weight",
    "hidden2.bias",
    "output.weight",
    "output.bias",
];

impl Net {
    /// A network holding `w`; `kind` says how many outputs it has (a critic is a
    /// one-output network, stored as a `Turn`-shaped policy without its squash).
    pub fn new(w: &PolicyWeights, dev: &Device) -> Result<Self> {
        let (mut el, mut en) = (Vec::new(), Vec::new());
        for o in 0..EMBED_DIM {
            el.extend((0..LOCAL_DIM).map(|i| w.embed.w(o, i)));
            en.extend((0..NEIGHBOUR_DIM).map(|i| w.embed.w(o, LOCAL_DIM + i)));
        }
        let t = |v: &[f32], r: usize, c: usize| -> Result<Var> { Var::from_vec(v.to_vec(), (r, c), dev) };
        let b = |v: &[f32]| -> Result<Var> { Var::from_vec(v.to_vec(), v.len(), dev) };
        let a = w.output.outputs;
        let vars = vec![
            (NAMES[0], t(&el, EMBED_DIM, LOCAL_DIM)?),
            (NAMES[1], t(&en, EMBED_DIM, NEIGHBOUR_DIM)?),
            (NAMES[2], b(&w.embed.bias)?),
            (NAMES[3], t(&w.hidden1.weight, w.hidden1.outputs, w.hidden1.inputs)?),
            (NAMES[4], b(&w.hidden1.bias)?),
            (NAMES[5], t(&w.hidden2.weight, w.hidden2.outputs, w.hidden2.inputs)?),
            (NAMES[6], b(&w.hidden2.bias)?),
            (NAMES[7], t(&w.output.weight, a, w.output.inputs)?),
            (NAMES[8], b(&w.output.bias)?),
        ];
        Ok(Net { kind: w.kind, vars })
    }

    fn var(&self, k: usize) -> &Tensor {
        self.vars[k].1.as_tensor()
    }

    /// The trainable variables.
    pub fn vars(&self) -> Vec<Var> {
        self.vars.iter().map(|(_, v)| v.clone()).collect()
    }

    /// Raw outputs y `[B, outputs]` (before any squash).
    pub fn forward(&self, x: &Batch) -> Result<Tensor> {
        let u = x.local.matmul(&self.var(0).t()?)?.broadcast_add(self.var(2))?; // [B, E]
        let v = x.neighbours.broadcast_matmul(&self.var(1).t()?)?; // [B, K, E]
        let e = v.broadcast_add(&u.unsqueeze(1)?)?.relu()?;
        let m = x.mask.unsqueeze(D::Minus1)?; // [B, K, 1]
        let sum = e.broadcast_mul(&m)?.sum(1)?; // [B, E]
        let count = x.mask.sum_keepdim(1)?.clamp(1.0f32, f32::MAX)?; // [B, 1]
        let c = sum.broadcast_div(&count)?;
        let h = Tensor::cat(&[&x.local, &c], 1)?;
        let h = h.matmul(&self.var(3).t()?)?.broadcast_add(self.var(4))?.relu()?;
        let h = h.matmul(&self.var(5).t()?)?.broadcast_add(self.var(6))?.relu()?;
        h.matmul(&self.var(7).t()?)?.broadcast_add(self.var(8))
    }

    /// The current weights, for the fast forward and the ONNX writer.
    pub fn weights(&self) -> Result<PolicyWeights> {
        let flat = |k: usize| -> Result<Vec<f32>> { self.var(k).flatten_all()?.to_vec1::<f32>() };
        let (el, en) = (flat(0)?, flat(1)?);
        let mut embed = Vec::with_capacity(EMBED_DIM * (LOCAL_DIM + NEIGHBOUR_DIM));
        for o in 0..EMBED_DIM {
            embed.extend_from_slice(&el[o * LOCAL_DIM..(o + 1) * LOCAL_DIM]);
            embed.extend_from_slice(&en[o * NEIGHBOUR_DIM..(o + 1) * NEIGHBOUR_DIM]);
        }
        let dims = |k: usize| self.var(k).dims().to_vec();
        let layer = |w: usize, b: usize| -> Result<Linear> {
            let d = dims(w);
            Ok(Linear { inputs: d[1], outputs: d[0], weight: flat(w)?, bias: flat(b)? })
        };
        Ok(PolicyWeights {
            kind: self.kind,
            embed: Linear {
                inputs: LOCAL_DIM + NEIGHBOUR_DIM,
                outputs: EMBED_DIM,
                weight: embed,
                bias: flat(2)?,
            },
            hidden1: layer(3, 4)?,
            hidden2: layer(5, 6)?,
            output: layer(7, 8)?,
            // The noise is the learner's, not the network's: it adds it when it saves.
            log_std: None,
        })
    }

    /// The variables by name with `prefix`, for checkpoints.
    pub fn named(&self, prefix: &str) -> HashMap<String, Tensor> {
        self.vars.iter().map(|(n, v)| (format!("{prefix}.{n}"), v.as_tensor().clone())).collect()
    }

    /// Sets every variable from `tensors` (as written by [`Net::named`]).
    pub fn load(&self, prefix: &str, tensors: &HashMap<String, Tensor>) -> Result<()> {
        for (n, v) in &self.vars {
            let key = format!("{prefix}.{n}");
            let t = tensors
                .get(&key)
                .ok_or_else(|| candle_core::Error::Msg(format!("checkpoint lacks {key}")))?;
            v.set(&t.to_dtype(DType::F32)?)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rpf_planner::FastPolicy;

    /// The gradient step must see the network the rollouts fly.
    #[test]
    fn candle_forward_equals_the_fast_forward() {
        let dev = Device::Cpu;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for kind in [PolicyKind::Gains, PolicyKind::Turn] {
            let w = PolicyWeights::random(kind, 9);
            let net = Net::new(&w, &dev).unwrap();
            assert_eq!(net.weights().unwrap(), w, "weights round trip");
            let fast = FastPolicy::new(&w);
            let obs: Vec<Observation> =
                (0..=MAX_NEIGHBOURS).map(|n| Observation::random(&mut rng, n)).collect();
            let refs: Vec<&Observation> = obs.iter().collect();
            let y = net.forward(&Batch::new(&refs, &dev).unwrap()).unwrap().to_vec2::<f32>().unwrap();
            for (o, row) in obs.iter().zip(&y) {
                let f = fast.forward_raw(o);
                for d in 0..kind.action_dim() {
                    assert!(
                        (f[d] - row[d]).abs() < 1e-4,
                        "{kind:?}, {} neighbours: {} vs {}",
                        o.neighbours.len(),
                        f[d],
                        row[d]
                    );
                }
            }
        }
    }
}
