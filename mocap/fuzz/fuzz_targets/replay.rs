//! Shared by the replay targets: the input written to a file of this process, opened as
//! `rpf replay` opens a recording, every frame consumed and checked.

use std::path::{Path, PathBuf};

use rpf_mocap::{Recording, UpAxis};

/// Writes `bytes` to a file named `name` in the temporary directory (one per process, so
/// parallel fuzzing jobs do not share it) and opens it with `open`, both up axes.
pub fn replay<E>(bytes: &[u8], name: &str, open: fn(&Path, UpAxis) -> Result<Recording, E>) {
    let path: PathBuf = std::env::temp_dir().join(format!("rpf-fuzz-{}-{name}", std::process::id()));
    std::fs::write(&path, bytes).unwrap();
    for up in [UpAxis::Y, UpAxis::Z] {
        if let Ok(rec) = open(&path, up) {
            let _ = (rec.duration(), rec.truncated(), rec.counters().frames);
            for f in rec {
                for b in f.bodies.iter().filter(|b| b.valid) {
                    assert!(b.position.iter().all(|c| c.is_finite()), "{b:?}");
                }
                let _ = f.to_json();
            }
        }
    }
}
