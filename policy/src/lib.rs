//! Policy files: reading an ONNX policy (with tract), checking it against the interface of
//! `docs/policy-onnx.md` and cross-checking rpf-planner's hand-written forward against
//! tract on it ([`load_policy`]), writing one ([`save_policy`], the trainer's), and the
//! shipped policies compiled in ([`shipped_bytes`], loaded through the same checks).
//!
//! Its own crate because an ONNX runtime is heavy and only the places that load or write a
//! file need one: the binary where it reads the fleet file, the trainer and the evaluation.
//! The planner names a policy ([`rpf_planner::PolicySource`]) and flies a
//! [`rpf_planner::FastPolicy`]; the station's core receives that `FastPolicy` from its caller
//! ([`policy_for`]) and links neither tract nor prost.
//!
//! tract runs only here, at load, never on the 10 Hz path.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

mod error;
mod load;
mod shipped;
mod write;

pub use error::PolicyError;
pub use load::{
    CROSS_CHECK_SAMPLES, CROSS_CHECK_TOLERANCE, LOG_STD_RANGE, LoadedPolicy, POLICY_MAX_BYTES, TractPolicy,
    load_policy, load_policy_bytes,
};
pub use shipped::{Load, policy_for, shipped_bytes};
pub use write::{policy_to_onnx, save_policy};
