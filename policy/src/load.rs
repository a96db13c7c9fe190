//! Loads an ONNX policy with tract, copies its weights into a [`FastPolicy`] and refuses
//! the file unless both agree.
//!
//! tract allocates on every run (it has no buffer reuse), so it is kept off the 10 Hz path:
//! it parses and validates the file and serves as the reference the fast forward must
//! match on [`CROSS_CHECK_SAMPLES`] random observations.

use std::path::{Path, PathBuf};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use tract_onnx::pb::{ModelProto, TensorProto};
use tract_onnx::prelude::*;

use rpf_planner::observation::{LOCAL_DIM, MAX_NEIGHBOURS, NEIGHBOUR_DIM, Observation};
use rpf_planner::policy::{ACTOR_IN, EMBED_DIM, HIDDEN, Linear, MAX_ACTION_DIM};
use rpf_planner::{FastPolicy, PolicyKind, PolicyWeights};

use crate::error::PolicyError;
use crate::write::names;

/// Random observations both forwards run on at load.
pub const CROSS_CHECK_SAMPLES: usize = 64;
/// The largest accepted difference between tract and the fast forward, in action units.
pub const CROSS_CHECK_TOLERANCE: f32 = 1e-4;

/// The log standard deviations a policy file may record: σ from about 2 × 10⁻⁹ to 2.7 on
/// the raw outputs. Beyond e¹ the squashed action is noise; below the range it is the mean.
pub const LOG_STD_RANGE: std::ops::RangeInclusive<f32> = -20.0..=1.0;

/// A policy file, loaded and cross-checked.
pub struct LoadedPolicy {
    /// The file it came from.
    pub path: PathBuf,
    /// Its weights.
    pub weights: PolicyWeights,
    /// The allocation-free forward for the tick path.
    pub fast: FastPolicy,
    /// tract's plan of the same file.
    pub tract: TractPolicy,
    /// The largest difference seen in the cross-check.
    pub max_diff: f32,
}

impl std::fmt::Debug for LoadedPolicy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LoadedPolicy")
            .field("path", &self.path)
            .field("kind", &self.weights.kind)
            .field("max_diff", &self.max_diff)
            .finish_non_exhaustive()
    }
}

/// The largest policy file read: the shipped policies are some kilobytes, and a network
/// a hundred times wider still fits.
pub const POLICY_MAX_BYTES: u64 = 256 * rpf_files::MIB;

/// Loads `path`, checks its interface and weights, and cross-checks tract against the
/// fast forward on [`CROSS_CHECK_SAMPLES`] observations.
pub fn load_policy(path: &Path) -> Result<LoadedPolicy, PolicyError> {
    let bytes = rpf_files::read(path, POLICY_MAX_BYTES, "a policy file")
        .map_err(|source| PolicyError::Io { path: path.to_owned(), source })?;
    load_policy_bytes(path, &bytes)
}

/// As [`load_policy`], from bytes already read; `path` names them in errors.
pub fn load_policy_bytes(path: &Path, bytes: &[u8]) -> Result<LoadedPolicy, PolicyError> {
    // tract 0.23 panics on some malformed graphs (a graph output no node produces, an
    // out-of-range axis, a string initializer, …): a bad file must be an error, not a crash.
    // Nothing outlives a panic here: every partly built value is dropped with the closure.
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| load_unguarded(path, bytes))).unwrap_or_else(
        |payload| {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| (*s).to_owned())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            Err(PolicyError::Tract { path: path.to_owned(), reason: format!("tract panicked: {what}") })
        },
    )
}

fn load_unguarded(path: &Path, bytes: &[u8]) -> Result<LoadedPolicy, PolicyError> {
    let onnx = tract_onnx::onnx();
    let proto = onnx
        .proto_model_for_read(&mut &bytes[..])
        .map_err(|e| PolicyError::NotOnnx { path: path.to_owned(), reason: format!("{e:#}") })?;
    let weights = read_weights(path, &proto)?;
    if let Some(graph) = &proto.graph {
        refuse_what_tract_aborts_on(path, graph)?;
    }
    let fast = FastPolicy::new(&weights);
    let mut tract = TractPolicy::from_proto(path, &proto, weights.kind)?;
    let max_diff = cross_check(path, &fast, &mut tract)?;
    Ok(LoadedPolicy { path: path.to_owned(), weights, fast, tract, max_diff })
}

/// Graphs on which tract 0.23 does not fail but aborts the process, which `catch_unwind`
/// cannot contain: refused here first (docs/fuzzing.md, "What they found").
///
/// - A `Transpose` whose `perm` is not a permutation of `0..n`: with an axis repeated
///   (`perm = [0, 0]` on a constant) tract's type inference allocates 8 GiB and aborts, or
///   takes all memory (found by `policy/tests/fuzz_onnx.rs`); with one out of range it
///   panics, which the `catch_unwind` above would catch, but the same check refuses it.
///
/// Subgraphs (`If`, `Loop`, `Scan` bodies) are checked too.
fn refuse_what_tract_aborts_on(path: &Path, graph: &tract_onnx::pb::GraphProto) -> Result<(), PolicyError> {
    for node in &graph.node {
        for attribute in &node.attribute {
            for sub in attribute.g.iter().chain(&attribute.graphs) {
                refuse_what_tract_aborts_on(path, sub)?;
            }
        }
        if node.op_type != "Transpose" {
            continue;
        }
        let Some(perm) = node.attribute.iter().find(|a| a.name == "perm") else { continue };
        let n = perm.ints.len();
        let mut seen = vec![false; n];
        let permutation = perm.ints.iter().all(|&axis| {
            usize::try_from(axis)
                .ok()
                .filter(|&a| a < n)
                .is_some_and(|a| !std::mem::replace(&mut seen[a], true))
        });
        if !permutation {
            return Err(PolicyError::Tract {
                path: path.to_owned(),
                reason: format!(
                    "node `{}`: Transpose perm {:?} is not a permutation of 0..{n} (refused before tract, \
                     which panics or exhausts memory on it)",
                    node.name, perm.ints
                ),
            });
        }
    }
    Ok(())
}

/// An ONNX policy run by tract, at batch 1 with [`MAX_NEIGHBOURS`] neighbour slots.
pub struct TractPolicy {
    state: TypedSimpleState,
    kind: PolicyKind,
    /// Position of (local, neighbours, mask) among the model's inputs.
    order: [usize; 3],
}

impl TractPolicy {
    fn from_proto(path: &Path, proto: &ModelProto, kind: PolicyKind) -> Result<Self, PolicyError> {
        let tract_err =
            |e: TractError| PolicyError::Tract { path: path.to_owned(), reason: format!("{e:#}") };
        let mut model = tract_onnx::onnx().model_for_proto_model(proto).map_err(tract_err)?;
        let inputs: Vec<String> = model
            .input_outlets()
            .map_err(tract_err)?
            .iter()
            .map(|o| model.node(o.node).name.clone())
            .collect();
        let find = |name: &str| {
            inputs.iter().position(|n| n == name).ok_or_else(|| PolicyError::Missing {
                path: path.to_owned(),
                what: "graph input",
                name: name.to_owned(),
            })
        };
        let order = [find(names::LOCAL)?, find(names::NEIGHBOURS)?, find(names::MASK)?];
        if inputs.len() != 3 {
            return Err(PolicyError::Shape {
                path: path.to_owned(),
                tensor: "graph inputs".into(),
                expected: "local, neighbours, neighbour_mask".into(),
                found: inputs.join(", "),
            });
        }
        let k = MAX_NEIGHBOURS;
        let facts: [&[usize]; 3] = [&[1, LOCAL_DIM], &[1, k, NEIGHBOUR_DIM], &[1, k]];
        for (slot, shape) in order.iter().zip(facts) {
            model.set_input_fact(*slot, f32::fact(shape).into()).map_err(tract_err)?;
        }
        let plan = model.into_optimized().and_then(|m| m.into_runnable()).map_err(tract_err)?;
        let state = plan.spawn().map_err(tract_err)?;
        Ok(TractPolicy { state, kind, order })
    }

    /// What the outputs mean.
    pub fn kind(&self) -> PolicyKind {
        self.kind
    }

    /// The squashed action of `obs`, padded to [`MAX_NEIGHBOURS`] slots with a zero mask.
    pub fn forward(&mut self, obs: &Observation) -> TractResult<[f32; MAX_ACTION_DIM]> {
        let k = MAX_NEIGHBOURS;
        let mut neighbours = [0.0f32; MAX_NEIGHBOURS * NEIGHBOUR_DIM];
        let mut mask = [0.0f32; MAX_NEIGHBOURS];
        for (j, w) in obs.neighbours.iter().enumerate() {
            neighbours[j * NEIGHBOUR_DIM..(j + 1) * NEIGHBOUR_DIM].copy_from_slice(w);
            mask[j] = 1.0;
        }
        let tensors = [
            Tensor::from_shape(&[1, LOCAL_DIM], &obs.local)?,
            Tensor::from_shape(&[1, k, NEIGHBOUR_DIM], &neighbours)?,
            Tensor::from_shape(&[1, k], &mask)?,
        ];
        let mut slots: [Option<Tensor>; 3] = [None, None, None];
        for (t, slot) in tensors.into_iter().zip(self.order) {
            slots[slot] = Some(t);
        }
        let inputs: TVec<TValue> = slots.into_iter().flatten().map(TValue::from).collect();
        let out = self.state.run(inputs)?;
        let first = out.first().ok_or_else(|| TractError::msg("the graph has no output"))?;
        let view = first.try_as_plain_ram()?;
        let y = view.as_slice::<f32>()?;
        let dim = self.kind.action_dim();
        if y.len() != dim {
            return Err(TractError::msg(format!("output has {} values, expected {dim}", y.len())));
        }
        let mut a = [0.0; MAX_ACTION_DIM];
        a[..dim].copy_from_slice(y);
        Ok(a)
    }
}

/// Seeded probe observations: every neighbour count from 0 to MAX_NEIGHBOURS occurs.
fn probe_observations() -> impl Iterator<Item = Observation> {
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed_0fb0b);
    (0..CROSS_CHECK_SAMPLES).map(move |i| Observation::random(&mut rng, i % (MAX_NEIGHBOURS + 1)))
}

fn cross_check(path: &Path, fast: &FastPolicy, tract: &mut TractPolicy) -> Result<f32, PolicyError> {
    let mut max_diff = 0.0f32;
    for (sample, obs) in probe_observations().enumerate() {
        let want = tract
            .forward(&obs)
            .map_err(|e| PolicyError::Tract { path: path.to_owned(), reason: format!("{e:#}") })?;
        let got = fast.forward(&obs);
        for output in 0..fast.kind().action_dim() {
            let diff = (want[output] - got[output]).abs();
            // A NaN difference is a mismatch too.
            if diff.is_nan() || diff > CROSS_CHECK_TOLERANCE {
                return Err(PolicyError::Mismatch {
                    path: path.to_owned(),
                    sample,
                    neighbours: obs.neighbours.len(),
                    output,
                    diff,
                    tolerance: CROSS_CHECK_TOLERANCE,
                });
            }
            max_diff = max_diff.max(diff);
        }
    }
    Ok(max_diff)
}

fn read_weights(path: &Path, proto: &ModelProto) -> Result<PolicyWeights, PolicyError> {
    let graph = proto.graph.as_ref().ok_or_else(|| PolicyError::Missing {
        path: path.to_owned(),
        what: "graph",
        name: "graph".into(),
    })?;
    let tensor =
        |name: &str, dims: &[usize]| -> Result<Vec<f32>, PolicyError> {
            let t = graph.initializer.iter().find(|t| t.name == name).ok_or_else(|| {
                PolicyError::Missing { path: path.to_owned(), what: "initializer", name: name.to_owned() }
            })?;
            float_tensor(path, t, dims)
        };

    let output_bias = graph.initializer.iter().find(|t| t.name == names::OUTPUT_B);
    let kind = match proto.metadata_props.iter().find(|p| p.key == names::KIND_KEY) {
        Some(p) => PolicyKind::from_name(&p.value)
            .ok_or_else(|| PolicyError::UnknownKind { path: path.to_owned(), found: p.value.clone() })?,
        // Files from other producers may lack the metadata: the output width tells.
        None => match output_bias.map(|t| t.dims.as_slice()) {
            Some([1]) => PolicyKind::Turn,
            _ => PolicyKind::Gains,
        },
    };
    let a = kind.action_dim();

    let w_local = tensor(names::EMBED_LOCAL_W, &[EMBED_DIM, LOCAL_DIM])?;
    let w_neigh = tensor(names::EMBED_NEIGHBOUR_W, &[EMBED_DIM, NEIGHBOUR_DIM])?;
    let mut embed_w = Vec::with_capacity(EMBED_DIM * (LOCAL_DIM + NEIGHBOUR_DIM));
    for o in 0..EMBED_DIM {
        embed_w.extend_from_slice(&w_local[o * LOCAL_DIM..(o + 1) * LOCAL_DIM]);
        embed_w.extend_from_slice(&w_neigh[o * NEIGHBOUR_DIM..(o + 1) * NEIGHBOUR_DIM]);
    }
    let layer = |w: &str, b: &str, inputs: usize, outputs: usize| -> Result<Linear, PolicyError> {
        Ok(Linear { inputs, outputs, weight: tensor(w, &[outputs, inputs])?, bias: tensor(b, &[outputs])? })
    };
    Ok(PolicyWeights {
        kind,
        embed: Linear {
            inputs: LOCAL_DIM + NEIGHBOUR_DIM,
            outputs: EMBED_DIM,
            weight: embed_w,
            bias: tensor(names::EMBED_B, &[EMBED_DIM])?,
        },
        hidden1: layer(names::HIDDEN1_W, names::HIDDEN1_B, ACTOR_IN, HIDDEN)?,
        hidden2: layer(names::HIDDEN2_W, names::HIDDEN2_B, HIDDEN, HIDDEN)?,
        output: layer(names::OUTPUT_W, names::OUTPUT_B, HIDDEN, a)?,
        log_std: read_log_std(path, graph, a)?,
    })
}

/// The optional `policy.log_std`: finite (checked by [`float_tensor`]) and within
/// [`LOG_STD_RANGE`], so that sampled flight cannot be handed a σ of 10⁹.
fn read_log_std(
    path: &Path,
    graph: &tract_onnx::pb::GraphProto,
    a: usize,
) -> Result<Option<[f32; MAX_ACTION_DIM]>, PolicyError> {
    let Some(t) = graph.initializer.iter().find(|t| t.name == names::LOG_STD) else { return Ok(None) };
    let values = float_tensor(path, t, &[a])?;
    let mut out = [0.0; MAX_ACTION_DIM];
    for (i, v) in values.into_iter().enumerate() {
        if !LOG_STD_RANGE.contains(&v) {
            return Err(PolicyError::BadTensor {
                path: path.to_owned(),
                tensor: t.name.clone(),
                reason: format!(
                    "value {i} is {v}, outside [{}, {}]",
                    LOG_STD_RANGE.start(),
                    LOG_STD_RANGE.end()
                ),
            });
        }
        out[i] = v;
    }
    Ok(Some(out))
}

fn float_tensor(path: &Path, t: &TensorProto, dims: &[usize]) -> Result<Vec<f32>, PolicyError> {
    let bad =
        |reason: String| PolicyError::BadTensor { path: path.to_owned(), tensor: t.name.clone(), reason };
    if t.data_type != tract_onnx::pb::tensor_proto::DataType::Float as i32 {
        return Err(bad(format!("ONNX data type {}, expected 1 (float)", t.data_type)));
    }
    let found: Vec<i64> = t.dims.clone();
    if found.len() != dims.len() || found.iter().zip(dims).any(|(f, d)| *f != *d as i64) {
        return Err(PolicyError::Shape {
            path: path.to_owned(),
            tensor: t.name.clone(),
            expected: format!("{dims:?}"),
            found: format!("{found:?}"),
        });
    }
    let tensor = tract_onnx::tensor::load_tensor(&*tract_onnx::onnx().provider, t, None)
        .map_err(|e| bad(format!("{e:#}")))?;
    if tensor.datum_type() != f32::datum_type() {
        return Err(bad(format!("type {:?}, expected f32", tensor.datum_type())));
    }
    let view = tensor.try_as_plain_ram().map_err(|e| bad(format!("{e:#}")))?;
    let values = view.as_slice::<f32>().map_err(|e| bad(format!("{e:#}")))?.to_vec();
    let expected: usize = dims.iter().product();
    if values.len() != expected {
        return Err(bad(format!("{} values, expected {expected}", values.len())));
    }
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(bad(format!("value {i} is {}", values[i])));
    }
    Ok(values)
}
