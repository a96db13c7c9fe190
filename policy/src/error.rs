//! Errors of loading and writing policy files.

use std::path::PathBuf;

/// Why a policy file could not be used. Every variant names the file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PolicyError {
    /// The file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The policy file.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The bytes are not an ONNX model.
    #[error("{}: not an ONNX model: {reason}", path.display())]
    NotOnnx {
        /// The policy file.
        path: PathBuf,
        /// The protobuf decoder's reason.
        reason: String,
    },
    /// An input, output or weight of the interface is absent.
    #[error("{}: no {what} named `{name}` (the rpf policy interface is in docs/policy-onnx.md)", path.display())]
    Missing {
        /// The policy file.
        path: PathBuf,
        /// "graph input", "graph output" or "initializer".
        what: &'static str,
        /// The name looked for.
        name: String,
    },
    /// A tensor has the wrong shape.
    #[error("{}: `{tensor}` has shape {found}, expected {expected}", path.display())]
    Shape {
        /// The policy file.
        path: PathBuf,
        /// The tensor or layer.
        tensor: String,
        /// The shape the architecture needs.
        expected: String,
        /// The shape in the file.
        found: String,
    },
    /// A tensor has the wrong type or holds values that are not finite.
    #[error("{}: `{tensor}`: {reason}", path.display())]
    BadTensor {
        /// The policy file.
        path: PathBuf,
        /// The tensor.
        tensor: String,
        /// What is wrong.
        reason: String,
    },
    /// The `rpf.policy.kind` metadata names no known kind.
    #[error("{}: metadata rpf.policy.kind is `{found}`, expected `gains` or `turn`", path.display())]
    UnknownKind {
        /// The policy file.
        path: PathBuf,
        /// The value found.
        found: String,
    },
    /// The policy is of another kind than the caller needs.
    #[error("{}: a `{found}` policy, but `{expected}` is needed here", path.display())]
    WrongKind {
        /// The policy file.
        path: PathBuf,
        /// The kind the caller needs.
        expected: &'static str,
        /// The kind the file holds.
        found: &'static str,
    },
    /// tract could not build or run the graph.
    #[error("{}: tract cannot run the graph: {reason}", path.display())]
    Tract {
        /// The policy file.
        path: PathBuf,
        /// tract's error chain.
        reason: String,
    },
    /// The graph and its weights, run through the fast forward, disagree.
    #[error(
        "{}: the ONNX graph and the fast forward disagree by {diff:e} (> {tolerance:e}) on output {output} \
         of probe observation {sample} ({neighbours} neighbours): the graph is not the documented \
         architecture, or its initializers are not the ones it computes with",
        path.display()
    )]
    Mismatch {
        /// The policy file.
        path: PathBuf,
        /// Index of the probe observation.
        sample: usize,
        /// Its neighbour count.
        neighbours: usize,
        /// The output index.
        output: usize,
        /// The absolute difference.
        diff: f32,
        /// The largest accepted difference.
        tolerance: f32,
    },
}
