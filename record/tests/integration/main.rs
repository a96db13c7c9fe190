//! The recording against its readers (a recorded simulated Motive, bad recorded inputs), as
//! one test binary: each file was a binary of its own, and each linked the crate and its
//! dependencies again (docs/development.md, "CI").

mod mocap_reader_inputs;
#[path = "../mocap_support/mod.rs"]
mod mocap_support;
mod motive_record;
