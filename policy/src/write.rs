//! Writes a policy as ONNX in the interface of `docs/policy-onnx.md`.
//!
//! The graph is built from `tract_onnx::pb`, the prost types of the ONNX protobuf, at
//! opset 13 (the last opsets before `ReduceMean`/`Squeeze` changed shape again are all
//! ≥ 13; 13 is what tract and onnxruntime both read without surprises).

use std::path::Path;

use prost::Message;
use tract_onnx::pb::attribute_proto::AttributeType;
use tract_onnx::pb::tensor_proto::DataType;
use tract_onnx::pb::tensor_shape_proto::{Dimension, dimension};
use tract_onnx::pb::type_proto;
use tract_onnx::pb::{
    AttributeProto, GraphProto, ModelProto, NodeProto, OperatorSetIdProto, StringStringEntryProto,
    TensorProto, TensorShapeProto, TypeProto, ValueInfoProto,
};

use rpf_planner::PolicyWeights;
use rpf_planner::observation::{LOCAL_DIM, NEIGHBOUR_DIM};
use rpf_planner::policy::EMBED_DIM;

use crate::error::PolicyError;

/// Names of the graph's inputs, outputs and weight initializers: the file interface.
pub(crate) mod names {
    pub const LOCAL: &str = "local";
    pub const NEIGHBOURS: &str = "neighbours";
    pub const MASK: &str = "neighbour_mask";
    pub const ACTION: &str = "action";
    pub const EMBED_LOCAL_W: &str = "embed.local.weight";
    pub const EMBED_NEIGHBOUR_W: &str = "embed.neighbour.weight";
    pub const EMBED_B: &str = "embed.bias";
    pub const HIDDEN1_W: &str = "hidden1.weight";
    pub const HIDDEN1_B: &str = "hidden1.bias";
    pub const HIDDEN2_W: &str = "hidden2.weight";
    pub const HIDDEN2_B: &str = "hidden2.bias";
    pub const OUTPUT_W: &str = "output.weight";
    pub const OUTPUT_B: &str = "output.bias";
    pub const KIND_KEY: &str = "rpf.policy.kind";
    pub const LOG_STD: &str = "policy.log_std";
}

/// The ONNX opset the writer targets.
pub const OPSET: i64 = 13;

/// The ONNX bytes of `w`.
pub fn policy_to_onnx(w: &PolicyWeights) -> Vec<u8> {
    model(w).encode_to_vec()
}

/// Writes `w` to `path` as ONNX.
pub fn save_policy(path: &Path, w: &PolicyWeights) -> Result<(), PolicyError> {
    if let Err(layer) = w.check_shapes() {
        return Err(PolicyError::Shape {
            path: path.to_owned(),
            tensor: layer.to_owned(),
            expected: "the architecture's shape".into(),
            found: "another".into(),
        });
    }
    std::fs::write(path, policy_to_onnx(w))
        .map_err(|source| PolicyError::Io { path: path.to_owned(), source })
}

fn model(w: &PolicyWeights) -> ModelProto {
    use names::*;
    let a = w.kind.action_dim() as i64;
    let (e, l, n) = (EMBED_DIM as i64, LOCAL_DIM as i64, NEIGHBOUR_DIM as i64);

    // The embedding's W_e = [W_loc | W_nei] is stored as its two column blocks, so the
    // o_loc part is computed once per robot and broadcast over neighbours.
    let mut w_local = Vec::with_capacity(EMBED_DIM * LOCAL_DIM);
    let mut w_neigh = Vec::with_capacity(EMBED_DIM * NEIGHBOUR_DIM);
    for o in 0..EMBED_DIM {
        w_local.extend((0..LOCAL_DIM).map(|i| w.embed.w(o, i)));
        w_neigh.extend((0..NEIGHBOUR_DIM).map(|i| w.embed.w(o, LOCAL_DIM + i)));
    }
    let scale = w.kind.scale();
    let mut initializer = vec![
        floats(EMBED_LOCAL_W, &[e, l], &w_local),
        floats(EMBED_NEIGHBOUR_W, &[e, n], &w_neigh),
        floats(EMBED_B, &[e], &w.embed.bias),
        floats(HIDDEN1_W, &[w.hidden1.outputs as i64, w.hidden1.inputs as i64], &w.hidden1.weight),
        floats(HIDDEN1_B, &[w.hidden1.outputs as i64], &w.hidden1.bias),
        floats(HIDDEN2_W, &[w.hidden2.outputs as i64, w.hidden2.inputs as i64], &w.hidden2.weight),
        floats(HIDDEN2_B, &[w.hidden2.outputs as i64], &w.hidden2.bias),
        floats(OUTPUT_W, &[a, w.output.inputs as i64], &w.output.weight),
        floats(OUTPUT_B, &[a], &w.output.bias),
        floats("action_scale", &[a], &scale[..a as usize]),
        floats("one", &[1], &[1.0]),
        int64s("axis1", &[1], &[1]),
    ];
    // Not part of the graph: the trained exploration noise, for sampled flight.
    if let Some(log_std) = &w.log_std {
        initializer.push(floats(LOG_STD, &[a], &log_std[..a as usize]));
    }
    let squash = match w.kind {
        rpf_planner::PolicyKind::Gains => "Sigmoid",
        rpf_planner::PolicyKind::Turn => "Tanh",
    };
    let node = vec![
        // Embedding, o_loc part: [B,4] → [B,E] → [B,1,E].
        gemm("embed_local", LOCAL, EMBED_LOCAL_W, EMBED_B, "u"),
        op("Unsqueeze", &["u", "axis1"], "u3", vec![]),
        // Neighbour part: [B,K,3] · W_neiᵀ → [B,K,E], plus the shared part, ReLU.
        op("Transpose", &[EMBED_NEIGHBOUR_W], "w_nei_t", vec![ints_attr("perm", &[1, 0])]),
        op("MatMul", &[NEIGHBOURS, "w_nei_t"], "v", vec![]),
        op("Add", &["v", "u3"], "pre", vec![]),
        op("Relu", &["pre"], "e", vec![]),
        // Masked mean over K: mask [B,K] → [B,1,K] · e [B,K,E] → [B,1,E] → [B,E],
        // divided by max(Σ mask, 1) so no neighbour gives zeros.
        op("Unsqueeze", &[MASK, "axis1"], "m3", vec![]),
        op("MatMul", &["m3", "e"], "s3", vec![]),
        op("Squeeze", &["s3", "axis1"], "s", vec![]),
        op("ReduceSum", &[MASK, "axis1"], "count", vec![int_attr("keepdims", 1)]),
        op("Max", &["count", "one"], "count1", vec![]),
        op("Div", &["s", "count1"], "c", vec![]),
        // Actor MLP on [o_loc; c].
        op("Concat", &[LOCAL, "c"], "x", vec![int_attr("axis", 1)]),
        gemm("hidden1", "x", HIDDEN1_W, HIDDEN1_B, "z1"),
        op("Relu", &["z1"], "h1", vec![]),
        gemm("hidden2", "h1", HIDDEN2_W, HIDDEN2_B, "z2"),
        op("Relu", &["z2"], "h2", vec![]),
        gemm("output", "h2", OUTPUT_W, OUTPUT_B, "raw"),
        op(squash, &["raw"], "squashed", vec![]),
        op("Mul", &["squashed", "action_scale"], ACTION, vec![]),
    ];
    let batch = || sym("batch");
    let k = || sym("K");
    let graph = GraphProto {
        name: "rpf_policy".into(),
        node,
        initializer,
        input: vec![
            value_info(LOCAL, vec![batch(), fixed(l)]),
            value_info(NEIGHBOURS, vec![batch(), k(), fixed(n)]),
            value_info(MASK, vec![batch(), k()]),
        ],
        output: vec![value_info(ACTION, vec![batch(), fixed(a)])],
        ..Default::default()
    };
    ModelProto {
        ir_version: 8,
        opset_import: vec![OperatorSetIdProto { domain: String::new(), version: OPSET }],
        producer_name: "rpf".into(),
        producer_version: env!("CARGO_PKG_VERSION").into(),
        graph: Some(graph),
        metadata_props: vec![StringStringEntryProto { key: KIND_KEY.into(), value: w.kind.name().into() }],
        ..Default::default()
    }
}

fn floats(name: &str, dims: &[i64], data: &[f32]) -> TensorProto {
    TensorProto {
        name: name.into(),
        dims: dims.to_vec(),
        data_type: DataType::Float as i32,
        raw_data: data.iter().flat_map(|v| v.to_le_bytes()).collect(),
        ..Default::default()
    }
}

fn int64s(name: &str, dims: &[i64], data: &[i64]) -> TensorProto {
    TensorProto {
        name: name.into(),
        dims: dims.to_vec(),
        data_type: DataType::Int64 as i32,
        raw_data: data.iter().flat_map(|v| v.to_le_bytes()).collect(),
        ..Default::default()
    }
}

fn op(op_type: &str, inputs: &[&str], output: &str, attribute: Vec<AttributeProto>) -> NodeProto {
    NodeProto {
        op_type: op_type.into(),
        name: output.into(),
        input: inputs.iter().map(|s| (*s).to_owned()).collect(),
        output: vec![output.into()],
        attribute,
        ..Default::default()
    }
}

/// `y = x Wᵀ + b` with W stored `[out, in]`, as PyTorch exports `nn.Linear`.
fn gemm(name: &str, x: &str, w: &str, b: &str, y: &str) -> NodeProto {
    let mut n = op("Gemm", &[x, w, b], y, vec![int_attr("transB", 1)]);
    n.name = name.into();
    n
}

fn int_attr(name: &str, i: i64) -> AttributeProto {
    AttributeProto { name: name.into(), r#type: AttributeType::Int as i32, i, ..Default::default() }
}

fn ints_attr(name: &str, ints: &[i64]) -> AttributeProto {
    AttributeProto {
        name: name.into(),
        r#type: AttributeType::Ints as i32,
        ints: ints.to_vec(),
        ..Default::default()
    }
}

fn fixed(n: i64) -> Dimension {
    Dimension { value: Some(dimension::Value::DimValue(n)), ..Default::default() }
}

fn sym(s: &str) -> Dimension {
    Dimension { value: Some(dimension::Value::DimParam(s.into())), ..Default::default() }
}

fn value_info(name: &str, dims: Vec<Dimension>) -> ValueInfoProto {
    ValueInfoProto {
        name: name.into(),
        r#type: Some(TypeProto {
            value: Some(type_proto::Value::TensorType(type_proto::Tensor {
                elem_type: DataType::Float as i32,
                shape: Some(TensorShapeProto { dim: dims }),
            })),
            ..Default::default()
        }),
        ..Default::default()
    }
}
