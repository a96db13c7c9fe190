//! The station flies a fleet three times the size the policy trained on: 24 drones on a
//! ring of 5 m, each to the opposite side, three radios, the default fleet's settings
//! otherwise (issue 15's station check).

use std::fmt::Write as _;
use std::path::Path;

use serde_json::Value;

use crate::{rpf, stderr};

/// The default fleet file with its arena widened to 12 m, a third radio, and 24 drones on
/// a ring of 5 m swapping to the antipode.
fn ring_fleet(dir: &Path) -> std::path::PathBuf {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(repo.join("fleet.toml")).unwrap();
    let head = &text[..text.find("\n[[drone]]\n").expect("fleet.toml has drones")];
    let policy = repo.join("models/rpf.onnx");
    let mut fleet = head
        .replace("min = [-2.0, -2.0]\nmax = [2.0, 2.0]", "min = [-6.0, -6.0]\nmax = [6.0, 6.0]")
        .replace("policy = \"models/rpf.onnx\"", &format!("policy = {:?}", policy.to_str().unwrap()))
        .replacen(
            "[arena]",
            "[[radio]]\ndongle = 2\nchannel = 72\ndatarate = \"2M\"\npose_broadcast = true\n\
             pose_orientation = false\npose_rate_hz = 60\n\n[arena]",
            1,
        );
    assert!(fleet.contains("max = [6.0, 6.0]"), "fleet.toml's arena changed; update this test");
    let channels = [80, 76, 72];
    for k in 0..24 {
        let a = std::f64::consts::TAU * f64::from(k) / 24.0;
        let (x, y) = (5.0 * a.cos(), 5.0 * a.sin());
        let radio = k as usize % 3;
        write!(
            fleet,
            "\n[[drone]]\nname = \"cf{}\"\nuri = \"radio://{radio}/{}/2M/E7E7E7E7{:02X}\"\n\
             start = [{x:.3}, {y:.3}]\ngoal = [{:.3}, {:.3}]\n",
            k + 1,
            channels[radio],
            k + 1,
            -x,
            -y
        )
        .unwrap();
    }
    let path = dir.join("ring.toml");
    std::fs::write(&path, fleet).unwrap();
    path
}

/// Release mode (CI's `--ignored` step), for its length in a debug build; in simulated
/// time it is the same flight in either (about a second of wall time in release).
#[test]
#[ignore = "compute-heavy: CI runs it with --profile checked -- --ignored"]
fn twenty_four_drones_swap_a_ring_without_contact_or_separation_hold() {
    let dir = tempfile::tempdir().unwrap();
    let fleet = ring_fleet(dir.path());
    let summary = dir.path().join("summary.json");
    let o = rpf(
        dir.path(),
        &[
            "sim",
            fleet.to_str().unwrap(),
            "--no-record",
            "--no-live",
            "--speed",
            "max",
            "--time-limit",
            "150",
        ]
        .into_iter()
        .chain(["--summary", summary.to_str().unwrap()])
        .collect::<Vec<_>>(),
    );
    let log = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{log}");
    assert!(!log.contains("min_separation"), "a separation hold: {log}");
    let s: Value = serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(s["arrived"], 24, "{s:#}");
    assert_eq!(s["landed"], 24, "{s:#}");
    assert_eq!(s["collisions"], 0, "{s:#}");
    assert!(s["min_separation_m"].as_f64().unwrap() >= 0.2, "{s:#}");
}
