//! What the fuzzing generators check of every frame a reader gives, shared by rpf-mocap's
//! generators (`fuzz_session.rs`) and rpf-record's (`record/tests/fuzz_mcap.rs`, which
//! includes this file: a test of rpf-mocap's cannot depend on rpf-record, which depends on
//! rpf-mocap).

use std::path::Path;

use proptest::prelude::*;
use rpf_mocap::{PoseFrame, Recording, UpAxis};

/// What every frame out of a session must satisfy.
pub fn check_frame(f: &PoseFrame) -> Result<(), TestCaseError> {
    for b in &f.bodies {
        if b.valid {
            prop_assert!(b.position.iter().all(|c| c.is_finite()), "valid body {} at {:?}", b.id, b.position);
            let norm = b.orientation.iter().map(|c| f64::from(*c).powi(2)).sum::<f64>().sqrt();
            prop_assert!((norm - 1.0).abs() < 1e-3, "valid body {} with |q| = {norm}", b.id);
        }
    }
    for t in [f.mid_exposure, f.server_latency].into_iter().flatten() {
        prop_assert!(t.is_finite() && t >= 0.0, "frame time {t}");
    }
    let _ = f.to_json().to_string();
    Ok(())
}

/// Reads `bytes` as `open` would from a file and consumes every frame.
pub fn replay<E>(
    bytes: &[u8],
    name: &str,
    open: fn(&Path, UpAxis) -> Result<Recording, E>,
) -> Result<(), TestCaseError> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, bytes).unwrap();
    for up in [UpAxis::Y, UpAxis::Z] {
        if let Ok(rec) = open(&path, up) {
            let _ = (rec.duration(), rec.truncated().map(str::len), rec.counters().frames);
            for f in rec {
                check_frame(&f)?;
            }
        }
    }
    Ok(())
}
