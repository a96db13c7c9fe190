//! The ONNX policy format end to end: writer → loader round trips, the written graph run
//! by tract with any neighbour count and mask, and the loader's errors on broken files.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use proptest::prelude::*;
use prost::Message;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rpf_planner::observation::{LOCAL_DIM, MAX_NEIGHBOURS, NEIGHBOUR_DIM};
use rpf_planner::policy::Linear;
use rpf_planner::{Observation, PolicyKind, PolicyWeights};
use rpf_policy::{
    CROSS_CHECK_TOLERANCE, PolicyError, load_policy, load_policy_bytes, policy_to_onnx, save_policy,
};
use tract_onnx::pb::{GraphProto, ModelProto, TensorProto};
use tract_onnx::prelude::*;

const KINDS: [PolicyKind; 2] = [PolicyKind::Gains, PolicyKind::Turn];

// ---------------------------------------------------------------------------------------
// Helpers

fn random_observation(rng: &mut ChaCha8Rng, neighbours: usize) -> Observation {
    Observation::random(rng, neighbours)
}

fn random_neighbour(rng: &mut ChaCha8Rng) -> [f32; NEIGHBOUR_DIM] {
    [rng.random_range(0.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)]
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn assert_same_bits(want: &PolicyWeights, got: &PolicyWeights) {
    assert_eq!(want.kind, got.kind);
    let layers: [(&str, &Linear, &Linear); 4] = [
        ("embed", &want.embed, &got.embed),
        ("hidden1", &want.hidden1, &got.hidden1),
        ("hidden2", &want.hidden2, &got.hidden2),
        ("output", &want.output, &got.output),
    ];
    for (name, w, g) in layers {
        assert_eq!((w.inputs, w.outputs), (g.inputs, g.outputs), "{name} shape");
        assert!(bits(&w.weight) == bits(&g.weight), "{name}.weight differs");
        assert!(bits(&w.bias) == bits(&g.bias), "{name}.bias differs");
    }
}

fn decode(bytes: &[u8]) -> ModelProto {
    ModelProto::decode(bytes).unwrap()
}

fn graph(m: &mut ModelProto) -> &mut GraphProto {
    m.graph.as_mut().unwrap()
}

fn initializer<'a>(m: &'a mut ModelProto, name: &str) -> &'a mut TensorProto {
    graph(m).initializer.iter_mut().find(|t| t.name == name).unwrap()
}

fn f32s(t: &TensorProto) -> Vec<f32> {
    t.raw_data.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()
}

fn set_f32s(t: &mut TensorProto, v: &[f32]) {
    t.raw_data = v.iter().flat_map(|x| x.to_le_bytes()).collect();
}

/// The writer's bytes of a seeded policy, decoded, edited and encoded again.
fn edited(kind: PolicyKind, edit: impl FnOnce(&mut ModelProto)) -> Vec<u8> {
    let mut m = decode(&policy_to_onnx(&PolicyWeights::random(kind, 11)));
    edit(&mut m);
    m.encode_to_vec()
}

/// Writes `bytes` to `name` in `dir` and loads it, which must fail.
fn load_err(dir: &Path, name: &str, bytes: &[u8]) -> (PathBuf, PolicyError, String) {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    let err = load_policy(&path).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains(&path.display().to_string()), "the message does not name the file: {msg}");
    (path, err, msg)
}

// ---------------------------------------------------------------------------------------
// Round trip

#[test]
fn save_then_load_round_trips_both_kinds_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    for (seed, kind) in KINDS.into_iter().enumerate() {
        let weights = PolicyWeights::random(kind, 100 + seed as u64);
        let path = dir.path().join(format!("{}.onnx", kind.name()));
        save_policy(&path, &weights).unwrap();
        let loaded = load_policy(&path).unwrap();

        assert_eq!(loaded.path, path);
        assert_same_bits(&weights, &loaded.weights);
        assert!(
            loaded.max_diff <= CROSS_CHECK_TOLERANCE,
            "{kind:?}: max_diff {} > {CROSS_CHECK_TOLERANCE}",
            loaded.max_diff
        );
        assert_eq!(loaded.fast.kind(), kind);
        assert_eq!(loaded.tract.kind(), kind);

        for n in [0, 1, 2, 7, MAX_NEIGHBOURS] {
            let obs = random_observation(&mut rng, n);
            let got = loaded.fast.forward(&obs);
            let want = weights.reference_forward(&obs.local, &obs.neighbours);
            assert_eq!(want.len(), kind.action_dim());
            for (o, (g, w)) in got.iter().zip(&want).enumerate() {
                assert!((g - w).abs() <= 1e-5, "{kind:?}, {n} neighbours, output {o}: {g} vs {w}");
            }
        }
    }
}

#[test]
fn the_exploration_noise_round_trips_and_is_optional() {
    let dir = tempfile::tempdir().unwrap();
    for (kind, log_std) in [(PolicyKind::Gains, [-1.5, -1.25]), (PolicyKind::Turn, [-0.75, 0.0])] {
        let mut weights = PolicyWeights::random(kind, 3);
        let path = dir.path().join(format!("{}.onnx", kind.name()));
        save_policy(&path, &weights).unwrap();
        assert_eq!(load_policy(&path).unwrap().weights.log_std, None, "{kind:?} without noise");
        weights.log_std = Some(log_std);
        save_policy(&path, &weights).unwrap();
        let loaded = load_policy(&path).unwrap();
        assert_eq!(loaded.weights.log_std, Some(log_std), "{kind:?}");
        // The graph ignores it: the same actions as without.
        assert_same_bits(&weights, &loaded.weights);
    }
}

#[test]
fn a_bad_exploration_noise_is_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let with_noise = |edit: fn(&mut TensorProto)| {
        let mut w = PolicyWeights::random(PolicyKind::Gains, 3);
        w.log_std = Some([-1.5, -1.5]);
        let mut m = decode(&policy_to_onnx(&w));
        edit(initializer(&mut m, "policy.log_std"));
        m.encode_to_vec()
    };
    let (_, err, msg) = load_err(dir.path(), "huge.onnx", &with_noise(|t| set_f32s(t, &[-1.5, 30.0])));
    assert!(matches!(err, PolicyError::BadTensor { .. }), "{err:?}");
    assert!(msg.contains("policy.log_std") && msg.contains("30"), "{msg}");
    let (_, err, _) = load_err(dir.path(), "nan.onnx", &with_noise(|t| set_f32s(t, &[f32::NAN, -1.5])));
    assert!(matches!(err, PolicyError::BadTensor { .. }), "{err:?}");
    let (_, err, msg) = load_err(
        dir.path(),
        "wide.onnx",
        &with_noise(|t| {
            t.dims = vec![3];
            set_f32s(t, &[-1.5, -1.5, -1.5]);
        }),
    );
    assert!(matches!(err, PolicyError::Shape { .. }) && msg.contains("policy.log_std"), "{msg}");
}

#[test]
fn writer_bytes_are_deterministic_and_load_from_memory() {
    let w = PolicyWeights::random(PolicyKind::Gains, 5);
    let bytes = policy_to_onnx(&w);
    assert_eq!(bytes, policy_to_onnx(&w.clone()));
    let loaded = load_policy_bytes(Path::new("in-memory.onnx"), &bytes).unwrap();
    assert_same_bits(&w, &loaded.weights);
    assert_eq!(loaded.path, Path::new("in-memory.onnx"));
}

#[test]
fn tract_policy_matches_fast_forward_after_load() {
    let w = PolicyWeights::random(PolicyKind::Turn, 9);
    let mut loaded = load_policy_bytes(Path::new("turn.onnx"), &policy_to_onnx(&w)).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for n in [0, 4, MAX_NEIGHBOURS] {
        let obs = random_observation(&mut rng, n);
        let t = loaded.tract.forward(&obs).unwrap();
        let f = loaded.fast.forward(&obs);
        assert!((t[0] - f[0]).abs() <= 1e-5, "{n} neighbours: tract {} vs fast {}", t[0], f[0]);
    }
}

// ---------------------------------------------------------------------------------------
// The graph with a symbolic neighbour count

/// One batch row: the neighbour slots (some of them padding) and their mask.
struct Row {
    local: [f32; LOCAL_DIM],
    slots: Vec<[f32; NEIGHBOUR_DIM]>,
    mask: Vec<f32>,
}

impl Row {
    /// Real neighbours where `real(j)`, garbage (large but finite) in the other slots.
    fn new(rng: &mut ChaCha8Rng, k: usize, real: impl Fn(usize) -> bool) -> Self {
        // K may exceed MAX_NEIGHBOURS here: the graph has no such limit.
        let local = random_observation(rng, 0).local;
        let mut slots = Vec::with_capacity(k);
        let mut mask = Vec::with_capacity(k);
        for j in 0..k {
            let w = random_neighbour(rng);
            if real(j) {
                slots.push(w);
                mask.push(1.0);
            } else {
                let g = if j % 2 == 0 { 1e6 } else { -3e4 };
                slots.push([g, -g * rng.random_range(0.5..2.0), rng.random_range(-1e3..1e3)]);
                mask.push(0.0);
            }
        }
        Row { local, slots, mask }
    }

    fn real(&self) -> Vec<[f32; NEIGHBOUR_DIM]> {
        self.slots.iter().zip(&self.mask).filter(|(_, m)| **m == 1.0).map(|(w, _)| *w).collect()
    }
}

/// Every mask pattern the tests use at neighbour count `k`.
fn rows(rng: &mut ChaCha8Rng, k: usize) -> Vec<Row> {
    vec![
        Row::new(rng, k, |_| true),
        Row::new(rng, k, |j| j < k.div_ceil(2)),
        Row::new(rng, k, |j| j % 2 == 1),
        Row::new(rng, k, |j| j + 1 == k),
        Row::new(rng, k, |_| false),
    ]
}

fn run(plan: &Arc<TypedRunnableModel>, k: usize, rows: &[Row]) -> Vec<Vec<f32>> {
    let b = rows.len();
    let local: Vec<f32> = rows.iter().flat_map(|r| r.local).collect();
    let neighbours: Vec<f32> = rows.iter().flat_map(|r| r.slots.iter().flatten().copied()).collect();
    let mask: Vec<f32> = rows.iter().flat_map(|r| r.mask.iter().copied()).collect();
    let inputs: TVec<TValue> = tvec![
        Tensor::from_shape(&[b, LOCAL_DIM], &local).unwrap().into(),
        Tensor::from_shape(&[b, k, NEIGHBOUR_DIM], &neighbours).unwrap().into(),
        Tensor::from_shape(&[b, k], &mask).unwrap().into(),
    ];
    let out = plan.run(inputs).unwrap();
    assert_eq!(out.len(), 1);
    let view = out[0].try_as_plain_ram().unwrap();
    let y = view.as_slice::<f32>().unwrap();
    assert_eq!(y.len() % b, 0);
    y.chunks(y.len() / b).map(<[f32]>::to_vec).collect()
}

fn check_rows(w: &PolicyWeights, what: &str, rows: &[Row], got: &[Vec<f32>]) {
    assert_eq!(got.len(), rows.len());
    for (i, (row, y)) in rows.iter().zip(got).enumerate() {
        let want = w.reference_forward(&row.local, &row.real());
        assert_eq!(y.len(), want.len(), "{what}, row {i}");
        for (o, (g, r)) in y.iter().zip(&want).enumerate() {
            assert!((g - r).abs() <= 1e-5, "{what}, row {i} (mask {:?}), output {o}: {g} vs {r}", row.mask);
        }
    }
}

#[test]
fn written_graph_runs_with_symbolic_batch_and_neighbour_count() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for kind in KINDS {
        let w = PolicyWeights::random(kind, 21);
        let bytes = policy_to_onnx(&w);
        let plan = tract_onnx::onnx()
            .model_for_read(&mut &bytes[..])
            .unwrap()
            .into_optimized()
            .unwrap()
            .into_runnable()
            .unwrap();
        // One plan, many shapes: K and the batch are resolved per run.
        for k in [1, 3, 12, MAX_NEIGHBOURS, 20] {
            let rows = rows(&mut rng, k);
            check_rows(&w, &format!("{kind:?} symbolic, K = {k}"), &rows, &run(&plan, k, &rows));
            // Batch 1, row by row.
            for row in rows.chunks(1) {
                check_rows(&w, &format!("{kind:?} symbolic, K = {k}, batch 1"), row, &run(&plan, k, row));
            }
        }
    }
}

#[test]
fn written_graph_runs_with_each_concrete_neighbour_count() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let w = PolicyWeights::random(PolicyKind::Gains, 22);
    let bytes = policy_to_onnx(&w);
    for k in [1, 3, 12] {
        let rows = rows(&mut rng, k);
        let b = rows.len();
        let mut model = tract_onnx::onnx().model_for_read(&mut &bytes[..]).unwrap();
        model.set_input_fact(0, f32::fact([b, LOCAL_DIM]).into()).unwrap();
        model.set_input_fact(1, f32::fact([b, k, NEIGHBOUR_DIM]).into()).unwrap();
        model.set_input_fact(2, f32::fact([b, k]).into()).unwrap();
        let plan = model.into_optimized().unwrap().into_runnable().unwrap();
        check_rows(&w, &format!("K = {k} fixed"), &rows, &run(&plan, k, &rows));
    }
}

// ---------------------------------------------------------------------------------------
// Errors

#[test]
fn missing_file_is_an_io_error_naming_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("no-such-policy.onnx");
    let err = load_policy(&path).unwrap_err();
    assert!(
        matches!(&err, PolicyError::Io { path: p, source } if *p == path && source.kind() == std::io::ErrorKind::NotFound),
        "{err:?}"
    );
    assert!(err.to_string().contains(&path.display().to_string()), "{err}");
}

#[test]
fn garbage_bytes_are_not_onnx() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let garbage: Vec<u8> = (0..2048).map(|_| rng.random()).collect();
    let (path, err, msg) = load_err(dir.path(), "garbage.onnx", &garbage);
    assert!(matches!(&err, PolicyError::NotOnnx { path: p, .. } if *p == path), "{err:?}");
    assert!(msg.contains("not an ONNX model"), "{msg}");
    // Text is no better.
    let (_, err, _) = load_err(dir.path(), "text.onnx", b"this is not a policy\n");
    assert!(matches!(err, PolicyError::NotOnnx { .. }), "{err:?}");
}

#[test]
fn empty_file_has_no_graph() {
    // Zero bytes are a valid (empty) protobuf message: the error is the missing graph.
    let dir = tempfile::tempdir().unwrap();
    let (path, err, msg) = load_err(dir.path(), "empty.onnx", &[]);
    assert!(matches!(&err, PolicyError::Missing { path: p, what: "graph", .. } if *p == path), "{err:?}");
    assert!(msg.contains("graph"), "{msg}");
}

#[test]
fn wrong_shape_of_hidden1_weight_is_a_shape_error() {
    let dir = tempfile::tempdir().unwrap();
    // One input column short, consistently in dims and data.
    let bytes = edited(PolicyKind::Gains, |m| {
        let t = initializer(m, "hidden1.weight");
        let (outputs, inputs) = (t.dims[0] as usize, t.dims[1] as usize);
        let v = f32s(t);
        let short: Vec<f32> =
            (0..outputs).flat_map(|o| v[o * inputs..(o + 1) * inputs - 1].to_vec()).collect();
        t.dims = vec![outputs as i64, inputs as i64 - 1];
        set_f32s(t, &short);
    });
    let (_, err, msg) = load_err(dir.path(), "shape.onnx", &bytes);
    match &err {
        PolicyError::Shape { tensor, expected, found, .. } => {
            assert_eq!(tensor, "hidden1.weight");
            assert_eq!(expected, "[256, 68]");
            assert_eq!(found, "[256, 67]");
        }
        other => panic!("expected a shape error, got {other:?}"),
    }
    assert!(msg.contains("hidden1.weight") && msg.contains("[256, 67]"), "{msg}");
}

#[test]
fn dims_that_disagree_with_the_data_are_a_bad_tensor() {
    let dir = tempfile::tempdir().unwrap();
    // Right dims, but one value missing from the raw data.
    let bytes = edited(PolicyKind::Gains, |m| {
        let t = initializer(m, "hidden1.weight");
        let n = t.raw_data.len();
        t.raw_data.truncate(n - 4);
    });
    let (_, err, msg) = load_err(dir.path(), "short.onnx", &bytes);
    assert!(matches!(&err, PolicyError::BadTensor { tensor, .. } if tensor == "hidden1.weight"), "{err:?}");
    assert!(msg.contains("hidden1.weight"), "{msg}");
}

#[test]
fn missing_initializer_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = edited(PolicyKind::Gains, |m| graph(m).initializer.retain(|t| t.name != "hidden2.bias"));
    let (_, err, msg) = load_err(dir.path(), "missing.onnx", &bytes);
    assert!(
        matches!(&err, PolicyError::Missing { what: "initializer", name, .. } if name == "hidden2.bias"),
        "{err:?}"
    );
    assert!(msg.contains("initializer") && msg.contains("`hidden2.bias`"), "{msg}");
}

#[test]
fn renamed_graph_input_is_named() {
    let dir = tempfile::tempdir().unwrap();
    // Renamed consistently, so the graph itself is still valid ONNX.
    let bytes = edited(PolicyKind::Gains, |m| {
        let g = graph(m);
        for i in &mut g.input {
            if i.name == "neighbour_mask" {
                i.name = "mask".into();
            }
        }
        for n in &mut g.node {
            for i in &mut n.input {
                if i == "neighbour_mask" {
                    *i = "mask".into();
                }
            }
        }
    });
    let (_, err, msg) = load_err(dir.path(), "renamed.onnx", &bytes);
    assert!(
        matches!(&err, PolicyError::Missing { what: "graph input", name, .. } if name == "neighbour_mask"),
        "{err:?}"
    );
    assert!(msg.contains("graph input") && msg.contains("`neighbour_mask`"), "{msg}");
}

#[test]
fn unknown_policy_kind_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = edited(PolicyKind::Gains, |m| {
        let p = m.metadata_props.iter_mut().find(|p| p.key == "rpf.policy.kind").unwrap();
        p.value = "steering".into();
    });
    let (_, err, msg) = load_err(dir.path(), "kind.onnx", &bytes);
    assert!(matches!(&err, PolicyError::UnknownKind { found, .. } if found == "steering"), "{err:?}");
    assert!(msg.contains("rpf.policy.kind") && msg.contains("`steering`"), "{msg}");
}

#[test]
fn missing_kind_metadata_falls_back_to_the_output_width() {
    for kind in KINDS {
        let bytes = edited(kind, |m| m.metadata_props.clear());
        let loaded = load_policy_bytes(Path::new("no-metadata.onnx"), &bytes).unwrap();
        assert_eq!(loaded.weights.kind, kind);
    }
}

#[test]
fn nan_weight_is_a_bad_tensor() {
    let dir = tempfile::tempdir().unwrap();
    for (value, shown) in [(f32::NAN, "NaN"), (f32::INFINITY, "inf")] {
        let bytes = edited(PolicyKind::Turn, |m| {
            let t = initializer(m, "hidden2.weight");
            let mut v = f32s(t);
            v[5] = value;
            set_f32s(t, &v);
        });
        let (_, err, msg) = load_err(dir.path(), "nan.onnx", &bytes);
        assert!(
            matches!(&err, PolicyError::BadTensor { tensor, .. } if tensor == "hidden2.weight"),
            "{err:?}"
        );
        assert!(msg.contains("`hidden2.weight`") && msg.contains(&format!("value 5 is {shown}")), "{msg}");
    }
}

#[test]
fn graph_that_does_not_compute_with_its_weights_is_a_mismatch() {
    let dir = tempfile::tempdir().unwrap();
    type Edit = Box<dyn FnOnce(&mut ModelProto)>;
    let cases: Vec<(&str, PolicyKind, Edit, Option<usize>)> = vec![
        (
            "relu.onnx",
            PolicyKind::Gains,
            Box::new(|m| {
                let n = graph(m).node.iter_mut().find(|n| n.op_type == "Sigmoid").unwrap();
                n.op_type = "Relu".into();
            }),
            None,
        ),
        (
            "sigmoid.onnx",
            PolicyKind::Turn,
            Box::new(|m| {
                let n = graph(m).node.iter_mut().find(|n| n.op_type == "Tanh").unwrap();
                n.op_type = "Sigmoid".into();
            }),
            Some(0),
        ),
        // λ scaled to 4 instead of 5: only output 1 disagrees.
        (
            "scale.onnx",
            PolicyKind::Gains,
            Box::new(|m| set_f32s(initializer(m, "action_scale"), &[0.1, 4.0])),
            Some(1),
        ),
        // The second hidden layer computes with a shadow copy of its weights, one of them
        // changed; the initializer the loader reads is untouched.
        (
            "shadow.onnx",
            PolicyKind::Gains,
            Box::new(|m| {
                let mut shadow = initializer(m, "hidden2.weight").clone();
                shadow.name = "hidden2.weight.shadow".into();
                let mut v = f32s(&shadow);
                v.iter_mut().for_each(|x| *x *= 3.0);
                set_f32s(&mut shadow, &v);
                let g = graph(m);
                g.initializer.push(shadow);
                let n = g.node.iter_mut().find(|n| n.name == "hidden2").unwrap();
                n.input[1] = "hidden2.weight.shadow".into();
            }),
            None,
        ),
    ];
    for (name, kind, edit, output) in cases {
        let (path, err, msg) = load_err(dir.path(), name, &edited(kind, edit));
        match &err {
            PolicyError::Mismatch { path: p, output: o, diff, tolerance, neighbours, .. } => {
                assert_eq!(*p, path);
                if let Some(want) = output {
                    assert_eq!(*o, want, "{name}");
                }
                assert!(diff.is_nan() || diff > tolerance, "{name}: {diff} vs {tolerance}");
                assert!(*neighbours <= MAX_NEIGHBOURS);
                assert!(msg.contains(&format!("on output {o}")) && msg.contains("disagree"), "{msg}");
            }
            other => panic!("{name}: expected a mismatch, got {other:?}"),
        }
    }
}

#[test]
fn graph_tract_cannot_run_is_a_tract_error() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = edited(PolicyKind::Gains, |m| {
        let n = graph(m).node.iter_mut().find(|n| n.op_type == "Sigmoid").unwrap();
        n.op_type = "NoSuchOp".into();
    });
    let (_, err, msg) = load_err(dir.path(), "op.onnx", &bytes);
    assert!(matches!(err, PolicyError::Tract { .. }), "{err:?}");
    assert!(msg.contains("tract cannot run the graph"), "{msg}");
}

#[test]
fn non_float_weight_is_a_bad_tensor() {
    let dir = tempfile::tempdir().unwrap();
    // 8 is STRING, which tract cannot load from raw data at all (it panics).
    let bytes = edited(PolicyKind::Gains, |m| initializer(m, "hidden1.weight").data_type = 8);
    let (_, err, msg) = load_err(dir.path(), "string.onnx", &bytes);
    assert!(matches!(&err, PolicyError::BadTensor { tensor, .. } if tensor == "hidden1.weight"), "{err:?}");
    assert!(msg.contains("`hidden1.weight`") && msg.contains("expected 1 (float)"), "{msg}");
}

/// Graphs on which tract 0.23.10 itself panics while parsing or analysing: the loader
/// must turn each into an error.
#[test]
fn graphs_that_make_tract_panic_are_tract_errors() {
    let dir = tempfile::tempdir().unwrap();
    type Edit = Box<dyn FnOnce(&mut ModelProto)>;
    let cases: Vec<(&str, Edit)> = vec![
        // A graph output that no node produces (tract-onnx model.rs indexes a map with it).
        ("output.onnx", Box::new(|m| graph(m).output[0].name = "nothing_makes_this".into())),
        // A string initializer the loader does not read (tract-onnx tensor.rs `unimplemented!`).
        ("scale-type.onnx", Box::new(|m| initializer(m, "action_scale").data_type = 8)),
        // A Transpose permutation out of range (tract-hir permute_axes.rs indexes with it).
        (
            "perm.onnx",
            Box::new(|m| {
                let n = graph(m).node.iter_mut().find(|n| n.op_type == "Transpose").unwrap();
                n.attribute[0].ints = vec![3, 0];
            }),
        ),
    ];
    for (name, edit) in cases {
        let (path, err, msg) = load_err(dir.path(), name, &edited(PolicyKind::Gains, edit));
        assert!(matches!(&err, PolicyError::Tract { path: p, .. } if *p == path), "{name}: {err:?}");
        assert!(msg.contains("tract"), "{name}: {msg}");
    }
}

// ---------------------------------------------------------------------------------------
// Never a panic

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..2048)) {
        let path = Path::new("arbitrary.onnx");
        if let Err(e) = load_policy_bytes(path, &bytes) {
            prop_assert!(e.to_string().contains("arbitrary.onnx"), "{}", e);
        }
    }

    #[test]
    fn corrupted_policy_bytes_never_panic(
        edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8),
        cut in any::<prop::sample::Index>(),
        truncate in any::<bool>(),
    ) {
        // Byte flips in a valid file reach past the protobuf decoder, into the loader and tract.
        let mut bytes = policy_to_onnx(&PolicyWeights::random(PolicyKind::Gains, 3));
        for (at, value) in edits {
            let i = at.index(bytes.len());
            bytes[i] = value;
        }
        if truncate {
            bytes.truncate(cut.index(bytes.len()));
        }
        let path = Path::new("corrupted.onnx");
        if let Err(e) = load_policy_bytes(path, &bytes) {
            prop_assert!(e.to_string().contains("corrupted.onnx"), "{}", e);
        }
    }
}
