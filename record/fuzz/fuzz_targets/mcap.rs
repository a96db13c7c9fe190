//! An MCAP file, any bytes, through `rpf_record::read_mocap`, opened as `rpf replay` opens a
//! recording, every frame consumed and checked. Seeds: recordings of ours (`rpf sim` writes
//! them under `recordings/`; `record/tests/integration/motive_record.rs` makes one).
#![no_main]

use std::path::PathBuf;

use libfuzzer_sys::fuzz_target;
use rpf_mocap::UpAxis;

fuzz_target!(|bytes: &[u8]| {
    // One file per process, so parallel fuzzing jobs do not share it.
    let path: PathBuf = std::env::temp_dir().join(format!("rpf-fuzz-{}-input.mcap", std::process::id()));
    std::fs::write(&path, bytes).unwrap();
    for up in [UpAxis::Y, UpAxis::Z] {
        if let Ok(rec) = rpf_record::read_mocap(&path, up) {
            let _ = (rec.duration(), rec.truncated(), rec.counters().frames);
            for f in rec {
                for b in f.bodies.iter().filter(|b| b.valid) {
                    assert!(b.position.iter().all(|c| c.is_finite()), "{b:?}");
                }
                let _ = f.to_json();
            }
        }
    }
});
