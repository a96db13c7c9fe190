//! Fuzzing as a standing practice (docs/fuzzing.md): property-based generators over
//! [`load_policy_bytes`], the entry point the cargo-fuzz target in `policy/fuzz/` drives.
//!
//! Seeds: the shipped `models/rpf.onnx` and `models/ppo.onnx`, and small policies of either
//! kind written by `policy_to_onnx`. Mutations: bytes (flips, words, truncation, splices of
//! the other seed), and, stronger, edits of the decoded protobuf re-encoded (an operator
//! swapped for another, an edge re-wired or cut, attribute integers at their limits, an
//! initializer's dims, type or data changed, graph input shapes changed, a node removed or
//! repeated, the metadata's policy kind changed, an opset version changed). Nothing may
//! panic or abort; every error names the file. Cases: a few by default (tract is slow
//! unoptimised); `PROPTEST_CASES=N` sets them (CI's release step, `.ci/run`).

use std::path::{Path, PathBuf};

use proptest::prelude::*;
use proptest::sample::Index;
use prost::Message;
use rpf_planner::{PolicyKind, PolicyWeights};
use rpf_policy::{load_policy_bytes, policy_to_onnx};
use rpf_testkit::proptest_config as config;
use tract_onnx::pb::tensor_shape_proto::dimension;
use tract_onnx::pb::{AttributeProto, ModelProto, NodeProto, type_proto};

fn models() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../models")
}

/// Seed `i`: 0 and 1 the shipped models, 2 and 3 small written policies of each kind.
fn seed(i: usize) -> Vec<u8> {
    match i % 4 {
        0 => std::fs::read(models().join("rpf.onnx")).unwrap(),
        1 => std::fs::read(models().join("ppo.onnx")).unwrap(),
        2 => policy_to_onnx(&PolicyWeights::random(PolicyKind::Gains, 7)),
        _ => policy_to_onnx(&PolicyWeights::random(PolicyKind::Turn, 8)),
    }
}

/// The entry point, with its invariant: an answer, and an error that names the file.
fn load(bytes: &[u8]) -> Result<(), TestCaseError> {
    let path = Path::new("fuzz.onnx");
    if let Err(e) = load_policy_bytes(path, bytes) {
        prop_assert!(e.to_string().contains("fuzz.onnx"), "{}", e);
    }
    Ok(())
}

const OPS: [&str; 18] = [
    "Gemm",
    "MatMul",
    "Add",
    "Mul",
    "Relu",
    "Tanh",
    "Concat",
    "Transpose",
    "Reshape",
    "Unsqueeze",
    "Squeeze",
    "ReduceMax",
    "ReduceMean",
    "Where",
    "Gather",
    "Slice",
    "Loop",
    "NoSuchOp",
];

const INTS: [i64; 10] = [-1, 0, 1, 2, 3, 7, i64::MAX, i64::MIN, 1 << 40, -(1 << 31)];

/// One edit of the decoded model.
#[derive(Debug, Clone)]
enum Edit {
    Op(Index, usize),
    /// Input `j` of node `i` becomes the name of another edge, or a name no node makes.
    Rewire(Index, Index, Index, bool),
    /// Output `j` of node `i` renamed.
    Rename(Index, Index),
    /// An integer of an attribute (its `i` or one of its `ints`) set.
    AttrInt(Index, Index, usize),
    /// An attribute's float set.
    AttrFloat(Index, f32),
    Dims(Index, Vec<usize>),
    DataType(Index, i32),
    /// An initializer's data cut to this fraction (in 256ths).
    CutData(Index, u8),
    /// One float of an initializer set.
    Value(Index, Index, f32),
    InputDim(Index, Index, usize),
    RemoveNode(Index),
    RepeatNode(Index),
    Kind(usize),
    Opset(usize),
}

fn float() -> impl Strategy<Value = f32> {
    prop_oneof![Just(f32::NAN), Just(f32::INFINITY), Just(f32::MAX), Just(1e25), Just(0.0), any::<f32>()]
}

fn edit() -> impl Strategy<Value = Edit> {
    let i = || any::<Index>();
    prop_oneof![
        2 => (i(), 0..OPS.len()).prop_map(|(a, b)| Edit::Op(a, b)),
        2 => (i(), i(), i(), any::<bool>()).prop_map(|(a, b, c, d)| Edit::Rewire(a, b, c, d)),
        1 => (i(), i()).prop_map(|(a, b)| Edit::Rename(a, b)),
        3 => (i(), i(), 0..INTS.len()).prop_map(|(a, b, c)| Edit::AttrInt(a, b, c)),
        1 => (i(), float()).prop_map(|(a, b)| Edit::AttrFloat(a, b)),
        2 => (i(), proptest::collection::vec(0..INTS.len(), 0..4)).prop_map(|(a, b)| Edit::Dims(a, b)),
        1 => (i(), prop_oneof![0i32..17, any::<i32>()]).prop_map(|(a, b)| Edit::DataType(a, b)),
        1 => (i(), any::<u8>()).prop_map(|(a, b)| Edit::CutData(a, b)),
        2 => (i(), i(), float()).prop_map(|(a, b, c)| Edit::Value(a, b, c)),
        2 => (i(), i(), 0..INTS.len()).prop_map(|(a, b, c)| Edit::InputDim(a, b, c)),
        1 => i().prop_map(Edit::RemoveNode),
        1 => i().prop_map(Edit::RepeatNode),
        1 => (0usize..4).prop_map(Edit::Kind),
        1 => (0..INTS.len()).prop_map(Edit::Opset),
    ]
}

fn attribute<'a>(node: &'a mut NodeProto, i: &Index) -> Option<&'a mut AttributeProto> {
    let n = node.attribute.len();
    (n > 0).then(|| &mut node.attribute[i.index(n)])
}

fn apply(model: &mut ModelProto, edits: &[Edit]) {
    for e in edits {
        if let Edit::Kind(k) = e {
            let value = ["gains", "turn", "", "GAINS"][*k];
            for p in &mut model.metadata_props {
                p.value = value.into();
            }
            continue;
        }
        if let Edit::Opset(v) = e {
            for o in &mut model.opset_import {
                o.version = INTS[*v];
            }
            continue;
        }
        let Some(g) = model.graph.as_mut() else { return };
        let edges: Vec<String> = g.node.iter().flat_map(|n| n.output.iter().cloned()).collect();
        let nodes = g.node.len();
        let inits = g.initializer.len();
        match e {
            Edit::Op(n, op) if nodes > 0 => g.node[n.index(nodes)].op_type = OPS[*op].into(),
            Edit::Rewire(n, j, k, missing) if nodes > 0 => {
                let node = &mut g.node[n.index(nodes)];
                if !node.input.is_empty() {
                    let at = j.index(node.input.len());
                    node.input[at] = if *missing || edges.is_empty() {
                        "nowhere".into()
                    } else {
                        edges[k.index(edges.len())].clone()
                    };
                }
            }
            Edit::Rename(n, j) if nodes > 0 => {
                let node = &mut g.node[n.index(nodes)];
                if !node.output.is_empty() {
                    let at = j.index(node.output.len());
                    node.output[at] = "renamed".into();
                }
            }
            Edit::AttrInt(n, j, v) if nodes > 0 => {
                if let Some(a) = attribute(&mut g.node[n.index(nodes)], j) {
                    if a.ints.is_empty() {
                        a.i = INTS[*v];
                    } else {
                        let k = j.index(a.ints.len());
                        a.ints[k] = INTS[*v];
                    }
                }
            }
            Edit::AttrFloat(n, f) if nodes > 0 => {
                if let Some(a) = attribute(&mut g.node[n.index(nodes)], n) {
                    a.f = *f;
                }
            }
            Edit::Dims(t, dims) if inits > 0 => {
                g.initializer[t.index(inits)].dims = dims.iter().map(|d| INTS[*d]).collect()
            }
            Edit::DataType(t, d) if inits > 0 => g.initializer[t.index(inits)].data_type = *d,
            Edit::CutData(t, f) if inits > 0 => {
                let t = &mut g.initializer[t.index(inits)];
                let keep = |len: usize| len * usize::from(*f) / 256;
                t.raw_data.truncate(keep(t.raw_data.len()));
                t.float_data.truncate(keep(t.float_data.len()));
                t.int64_data.truncate(keep(t.int64_data.len()));
            }
            Edit::Value(t, k, v) if inits > 0 => {
                let t = &mut g.initializer[t.index(inits)];
                if !t.float_data.is_empty() {
                    let at = k.index(t.float_data.len());
                    t.float_data[at] = *v;
                } else if t.raw_data.len() >= 4 {
                    let at = k.index(t.raw_data.len() / 4) * 4;
                    t.raw_data[at..at + 4].copy_from_slice(&v.to_le_bytes());
                }
            }
            Edit::InputDim(n, k, v) if !g.input.is_empty() => {
                let at = n.index(g.input.len());
                let shape = g.input[at].r#type.as_mut().and_then(|t| match t.value.as_mut() {
                    Some(type_proto::Value::TensorType(tensor)) => tensor.shape.as_mut(),
                    _ => None,
                });
                if let Some(shape) = shape
                    && !shape.dim.is_empty()
                {
                    let d = k.index(shape.dim.len());
                    shape.dim[d].value = Some(dimension::Value::DimValue(INTS[*v]));
                }
            }
            Edit::RemoveNode(n) if nodes > 0 => {
                g.node.remove(n.index(nodes));
            }
            Edit::RepeatNode(n) if nodes > 0 => {
                let node = g.node[n.index(nodes)].clone();
                g.node.push(node);
            }
            _ => {}
        }
    }
}

/// Byte edits: a byte set, a word of limits written, a cut, a run of the other seed.
#[derive(Debug, Clone)]
enum ByteEdit {
    Set(Index, u8),
    Word(Index, u32),
    Truncate(Index),
    Splice(Index, Index, u8),
}

fn byte_edit() -> impl Strategy<Value = ByteEdit> {
    prop_oneof![
        3 => (any::<Index>(), any::<u8>()).prop_map(|(i, b)| ByteEdit::Set(i, b)),
        2 => (any::<Index>(), prop_oneof![Just(u32::MAX), Just(0x7fff_ffff), Just(0x7fc0_0000), any::<u32>()])
            .prop_map(|(i, w)| ByteEdit::Word(i, w)),
        1 => any::<Index>().prop_map(ByteEdit::Truncate),
        1 => (any::<Index>(), any::<Index>(), any::<u8>()).prop_map(|(a, b, n)| ByteEdit::Splice(a, b, n)),
    ]
}

fn apply_bytes(bytes: &mut Vec<u8>, other: &[u8], edits: &[ByteEdit]) {
    for e in edits {
        let len = bytes.len();
        if len < 4 {
            return;
        }
        match e {
            ByteEdit::Set(i, b) => bytes[i.index(len)] = *b,
            ByteEdit::Word(i, w) => {
                let at = i.index(len - 3);
                bytes[at..at + 4].copy_from_slice(&w.to_le_bytes());
            }
            ByteEdit::Truncate(i) => bytes.truncate(i.index(len)),
            ByteEdit::Splice(i, j, n) => {
                let at = i.index(len);
                let from = j.index(other.len().max(1));
                let n = usize::from(*n).min(len - at).min(other.len().saturating_sub(from));
                bytes[at..at + n].copy_from_slice(&other[from..from + n]);
            }
        }
    }
}

proptest! {
    #![proptest_config(config(12))]

    /// The seeds' protobuf edited and re-encoded: past the decoder, into the loader's checks
    /// and tract's graph building, optimisation and the cross-check.
    #[test]
    fn edited_models_never_panic(s in 0usize..4, edits in proptest::collection::vec(edit(), 1..4)) {
        let mut model = ModelProto::decode(seed(s).as_slice()).unwrap();
        apply(&mut model, &edits);
        if std::env::var_os("FUZZ_TRACE").is_some() {
            // Before the load: a case that aborts the process leaves this as its last line.
            eprintln!("seed {s}: {edits:?}");
        }
        load(&model.encode_to_vec())?;
    }

    /// The seeds' bytes edited.
    #[test]
    fn mutated_model_bytes_never_panic(s in 0usize..4, other in 0usize..4, edits in proptest::collection::vec(byte_edit(), 1..6)) {
        let mut bytes = seed(s);
        apply_bytes(&mut bytes, &seed(other), &edits);
        load(&bytes)?;
    }
}

/// The seeds load, so that the edits start from a model that passes every check.
#[test]
fn the_seeds_load() {
    for s in 0..4 {
        load_policy_bytes(Path::new("seed.onnx"), &seed(s)).unwrap();
    }
}

/// Fuzz regression (`edited_models_never_panic`, 3000 cases): a Transpose whose `perm`
/// repeats an axis made tract 0.23.10 allocate 8 GiB in `into_typed` and abort the process
/// (or, without a memory limit, take all of it: the test binary was OOM-killed at 23 GB).
/// The loader now refuses it before tract sees the graph.
#[test]
fn fuzz_a_transpose_repeating_an_axis_is_refused_before_tract() {
    for perm in [vec![0, 0], vec![1, 1], vec![0, 2], vec![-1, 0], vec![i64::MAX, 0]] {
        let mut model = ModelProto::decode(seed(2).as_slice()).unwrap();
        let g = model.graph.as_mut().unwrap();
        let node = g.node.iter_mut().find(|n| n.op_type == "Transpose").unwrap();
        node.attribute.iter_mut().find(|a| a.name == "perm").unwrap().ints = perm.clone();
        let e = load_policy_bytes(Path::new("perm.onnx"), &model.encode_to_vec()).unwrap_err();
        let msg = e.to_string();
        assert!(msg.starts_with("perm.onnx: ") && msg.contains("not a permutation"), "{perm:?}: {msg}");
    }
}
