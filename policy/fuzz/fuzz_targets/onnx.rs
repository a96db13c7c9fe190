//! An ONNX file, any bytes, through `load_policy_bytes` (protobuf decoding, the interface
//! and weight checks, tract's graph building and optimisation, the cross-check). An answer,
//! never a panic or an abort; an error names the file. Seeds: `models/*.onnx`.
//!
//! tract panics on some malformed graphs, and the loader contains those panics by design
//! (`catch_unwind` in `load_policy_bytes`). libfuzzer-sys's panic hook would abort on them
//! all the same, so this target replaces it with a silent one: a panic that escapes the
//! loader still reaches libfuzzer-sys's own `catch_unwind` and aborts (a crash, without
//! the message: call `load_policy_bytes` on the artifact in a test to see it).
#![no_main]

use std::path::Path;
use std::sync::Once;

use libfuzzer_sys::fuzz_target;
use rpf_policy::load_policy_bytes;

static QUIET: Once = Once::new();

fuzz_target!(|bytes: &[u8]| {
    QUIET.call_once(|| std::panic::set_hook(Box::new(|_| {})));
    if let Err(e) = load_policy_bytes(Path::new("fuzz.onnx"), bytes) {
        assert!(e.to_string().contains("fuzz.onnx"), "{e}");
    }
});
