//! The per-tick forward pass: fixed-size arrays, no allocation, vectorisable loops.

use super::{ACTOR_IN, EMBED_DIM, HIDDEN, MAX_ACTION_DIM, PolicyAction, PolicyKind, PolicyWeights};
use crate::observation::{LOCAL_DIM, NEIGHBOUR_DIM, Observation};

/// A policy ready for the 10 Hz loop.
///
/// Weights are stored transposed (`[input][output]`), so each layer is a sequence of
/// `y += x_i · W[i]` over contiguous rows of outputs: independent lanes that LLVM turns
/// into SIMD multiply-adds, where the textbook row-dot form is a serial reduction that it
/// may not reorder. The two big layers are boxed once at construction; a forward pass
/// touches only the stack.
#[derive(Clone)]
pub struct FastPolicy {
    kind: PolicyKind,
    embed_local: [[f32; EMBED_DIM]; LOCAL_DIM],
    embed_neighbour: [[f32; EMBED_DIM]; NEIGHBOUR_DIM],
    embed_bias: [f32; EMBED_DIM],
    hidden1: Box<[[f32; HIDDEN]; ACTOR_IN]>,
    hidden1_bias: [f32; HIDDEN],
    hidden2: Box<[[f32; HIDDEN]; HIDDEN]>,
    hidden2_bias: [f32; HIDDEN],
    /// Output rows stay `[output][input]`: two long dot products.
    output: [[f32; HIDDEN]; MAX_ACTION_DIM],
    output_bias: [f32; MAX_ACTION_DIM],
    log_std: Option<[f32; MAX_ACTION_DIM]>,
}

impl std::fmt::Debug for FastPolicy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FastPolicy").field("kind", &self.kind).finish_non_exhaustive()
    }
}

impl FastPolicy {
    /// Copies `w` into the fast layout.
    ///
    /// # Panics
    /// If `w` does not have the architecture's shapes; callers holding untrusted weights
    /// check them first with [`PolicyWeights::check_shapes`] (the ONNX loader does).
    pub fn new(w: &PolicyWeights) -> Self {
        if let Err(layer) = w.check_shapes() {
            panic!("FastPolicy::new: layer {layer} has the wrong shape");
        }
        let mut embed_local = [[0.0; EMBED_DIM]; LOCAL_DIM];
        let mut embed_neighbour = [[0.0; EMBED_DIM]; NEIGHBOUR_DIM];
        for o in 0..EMBED_DIM {
            for (i, row) in embed_local.iter_mut().enumerate() {
                row[o] = w.embed.w(o, i);
            }
            for (i, row) in embed_neighbour.iter_mut().enumerate() {
                row[o] = w.embed.w(o, LOCAL_DIM + i);
            }
        }
        let mut output = [[0.0; HIDDEN]; MAX_ACTION_DIM];
        let mut output_bias = [0.0; MAX_ACTION_DIM];
        for o in 0..w.kind.action_dim() {
            for (i, v) in output[o].iter_mut().enumerate() {
                *v = w.output.w(o, i);
            }
            output_bias[o] = w.output.bias[o];
        }
        FastPolicy {
            kind: w.kind,
            embed_local,
            embed_neighbour,
            embed_bias: to_array(&w.embed.bias),
            hidden1: transposed(&w.hidden1.weight),
            hidden1_bias: to_array(&w.hidden1.bias),
            hidden2: transposed(&w.hidden2.weight),
            hidden2_bias: to_array(&w.hidden2.bias),
            output,
            output_bias,
            log_std: w.log_std,
        }
    }

    /// The exploration noise the policy was trained with, if its file records it
    /// ([`PolicyWeights::log_std`]): what sampled flight draws with.
    pub fn log_std(&self) -> Option<[f32; MAX_ACTION_DIM]> {
        self.log_std
    }

    /// What the outputs mean.
    pub fn kind(&self) -> PolicyKind {
        self.kind
    }

    /// The raw outputs y before squashing (only the first `kind().action_dim()` are used):
    /// the mean of the Gaussian a trainer samples around.
    pub fn forward_raw(&self, obs: &Observation) -> [f32; MAX_ACTION_DIM] {
        let local = &obs.local;

        // Embedding: the o_loc part is shared by every neighbour.
        let mut shared = self.embed_bias;
        for (x, row) in local.iter().zip(&self.embed_local) {
            axpy(&mut shared, *x, row);
        }
        let mut input = [0.0f32; ACTOR_IN];
        input[..LOCAL_DIM].copy_from_slice(local);
        if !obs.neighbours.is_empty() {
            let c = &mut input[LOCAL_DIM..];
            for w in &obs.neighbours {
                let mut e = shared;
                for (x, row) in w.iter().zip(&self.embed_neighbour) {
                    axpy(&mut e, *x, row);
                }
                for (ci, ei) in c.iter_mut().zip(&e) {
                    *ci += ei.max(0.0);
                }
            }
            let inv = 1.0 / obs.neighbours.len() as f32;
            for ci in c.iter_mut() {
                *ci *= inv;
            }
        }

        let mut h1 = self.hidden1_bias;
        layer(&mut h1, &input, &self.hidden1[..]);
        relu(&mut h1);
        let mut h2 = self.hidden2_bias;
        layer(&mut h2, &h1, &self.hidden2[..]);
        relu(&mut h2);

        let mut y = self.output_bias;
        let dim = self.kind.action_dim();
        for (yo, row) in y.iter_mut().zip(&self.output).take(dim) {
            *yo += dot(row, &h2);
        }
        y
    }

    /// The squashed outputs, in the units of the action (η, λ) or a.
    pub fn forward(&self, obs: &Observation) -> [f32; MAX_ACTION_DIM] {
        self.kind.squash(&self.forward_raw(obs))
    }

    /// The bounded action for one observation.
    pub fn action(&self, obs: &Observation) -> PolicyAction {
        PolicyAction::from_outputs(self.kind, &self.forward(obs))
    }
}

/// `y += Σ_i x_i · rows[i]`, four rows per pass so `y` is loaded and stored a quarter as
/// often, skipping the inputs a ReLU zeroed (about half of them): they add exactly nothing.
///
/// Each pass adds `((x_a·r_a + x_b·r_b) + x_c·r_c) + x_d·r_d` for four consecutive inputs;
/// a zero input's product is an exact zero, and `p + 0 = p`, so leaving it out (and not
/// loading its row) changes no bit of the sum: the passes specialise on how many of the
/// four are non-zero.
#[inline(always)]
fn layer<const N: usize>(y: &mut [f32; N], x: &[f32], rows: &[[f32; N]]) {
    let mut i = 0;
    while i + 4 <= x.len() {
        let mut live = [(0.0f32, &rows[i]); 4];
        let mut k = 0;
        for (xj, row) in x[i..i + 4].iter().zip(&rows[i..i + 4]) {
            if *xj != 0.0 {
                live[k] = (*xj, row);
                k += 1;
            }
        }
        let [(a, ra), (b, rb), (c, rc), (d, rd)] = live;
        match k {
            0 => {}
            1 => axpy(y, a, ra),
            2 => {
                for ((yk, pa), pb) in y.iter_mut().zip(ra).zip(rb) {
                    *yk += a * pa + b * pb;
                }
            }
            3 => {
                for (((yk, pa), pb), pc) in y.iter_mut().zip(ra).zip(rb).zip(rc) {
                    *yk += a * pa + b * pb + c * pc;
                }
            }
            _ => {
                let lanes = y.iter_mut().zip(ra).zip(rb).zip(rc).zip(rd);
                for ((((yk, pa), pb), pc), pd) in lanes {
                    *yk += a * pa + b * pb + c * pc + d * pd;
                }
            }
        }
        i += 4;
    }
    for (xi, row) in x[i..].iter().zip(&rows[i..]) {
        if *xi != 0.0 {
            axpy(y, *xi, row);
        }
    }
}

#[inline(always)]
fn axpy<const N: usize>(y: &mut [f32; N], a: f32, x: &[f32; N]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

#[inline(always)]
fn relu<const N: usize>(v: &mut [f32; N]) {
    for x in v.iter_mut() {
        *x = x.max(0.0);
    }
}

/// A dot product over eight independent partial sums, which lets LLVM vectorise it.
fn dot(a: &[f32; HIDDEN], b: &[f32; HIDDEN]) -> f32 {
    let mut acc = [0.0f32; 8];
    for (ca, cb) in a.chunks_exact(8).zip(b.chunks_exact(8)) {
        for k in 0..8 {
            acc[k] += ca[k] * cb[k];
        }
    }
    acc.iter().sum()
}

fn to_array<const N: usize>(v: &[f32]) -> [f32; N] {
    let mut a = [0.0; N];
    a.copy_from_slice(v);
    a
}

/// `[outputs][inputs]` row-major → boxed `[inputs][outputs]`, built on the heap (a
/// 256 × 256 array would be 256 KiB of stack).
fn transposed<const IN: usize, const OUT: usize>(w: &[f32]) -> Box<[[f32; OUT]; IN]> {
    let mut rows = vec![[0.0f32; OUT]; IN];
    for (i, row) in rows.iter_mut().enumerate() {
        for (o, v) in row.iter_mut().enumerate() {
            *v = w[o * IN + i];
        }
    }
    match rows.into_boxed_slice().try_into() {
        Ok(b) => b,
        Err(_) => unreachable!("vec![_; IN] has IN rows"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::observation::MAX_NEIGHBOURS;

    fn obs(n: usize, salt: f32) -> Observation {
        let mut o =
            Observation { local: [0.3 + salt, -0.7, 0.9, 0.1 - salt], neighbours: heapless::Vec::new() };
        for k in 0..n {
            let k = k as f32;
            o.neighbours.push([0.05 * k + salt, (0.31 * k).sin(), (0.17 * k).cos()]).unwrap();
        }
        o
    }

    #[test]
    fn matches_the_reference_for_every_neighbour_count() {
        for kind in [PolicyKind::Gains, PolicyKind::Turn] {
            let w = PolicyWeights::random(kind, 7);
            let fast = FastPolicy::new(&w);
            for n in 0..=MAX_NEIGHBOURS {
                let o = obs(n, 0.01 * n as f32);
                let got = fast.forward(&o);
                let want = w.reference_forward(&o.local, &o.neighbours);
                for (g, r) in got.iter().zip(&want) {
                    assert!((g - r).abs() < 1e-5, "{kind:?} n={n}: {g} vs {r}");
                }
            }
        }
    }

    #[test]
    fn outputs_stay_in_the_paper_ranges() {
        let mut w = PolicyWeights::random(PolicyKind::Gains, 1);
        // Saturate the output layer both ways.
        for b in [-1e4f32, 1e4] {
            w.output.bias = vec![b, -b];
            let y = FastPolicy::new(&w).forward(&obs(3, 0.0));
            assert!((0.0..=0.1).contains(&y[0]) && (0.0..=5.0).contains(&y[1]), "{y:?}");
        }
        let mut t = PolicyWeights::random(PolicyKind::Turn, 1);
        t.output.bias = vec![1e4];
        let y = FastPolicy::new(&t).forward(&obs(3, 0.0));
        assert!((y[0] - 2.5).abs() < 1e-6);
    }

    /// Skipping the zero inputs changes no bit: the layer equals the four-at-a-time sum with
    /// every product in it, zeros included, on inputs half of which a ReLU zeroed.
    #[test]
    fn skipping_zero_inputs_changes_no_bit() {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
        };
        let rows: Vec<[f32; HIDDEN]> = (0..HIDDEN + 3).map(|_| std::array::from_fn(|_| next())).collect();
        for len in [ACTOR_IN, HIDDEN, HIDDEN + 3] {
            let x: Vec<f32> = (0..len).map(|_| next().max(0.0)).collect();
            let mut y: [f32; HIDDEN] = std::array::from_fn(|_| next());
            let mut want = y;
            let mut i = 0;
            while i + 4 <= len {
                for (k, w) in want.iter_mut().enumerate() {
                    *w += x[i] * rows[i][k]
                        + x[i + 1] * rows[i + 1][k]
                        + x[i + 2] * rows[i + 2][k]
                        + x[i + 3] * rows[i + 3][k];
                }
                i += 4;
            }
            for j in i..len {
                for (k, w) in want.iter_mut().enumerate() {
                    *w += x[j] * rows[j][k];
                }
            }
            layer(&mut y, &x, &rows[..len]);
            assert!(x.iter().filter(|v| **v == 0.0).count() > len / 4, "the inputs have zeros to skip");
            assert_eq!(y.map(f32::to_bits), want.map(f32::to_bits), "{len} inputs");
        }
    }
}
