//! The NatNet client on real Motive traffic (decoding, replaying captures and CSV exports,
//! bad recorded inputs), as one test binary: each file was a binary of its own, and each
//! linked the crate and its dependencies again (docs/development.md, "CI").

mod decode;
mod replay;
mod replay_inputs;
#[path = "../replay_support/mod.rs"]
mod replay_support;
