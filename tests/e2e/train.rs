//! `rpf train`.

use crate::{rpf, stderr};

/// A few short episodes through the binary: a log line per episode, a curve, and a policy
/// that `rpf eval --policy` flies.
#[test]
fn a_short_training_run_feeds_eval() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = rpf(
        dir.path(),
        &["train", "--episodes", "2", "--steps", "40", "--seed", "3", "--out", out.to_str().unwrap()],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let log = std::fs::read_to_string(out.join("train.jsonl")).unwrap();
    let lines: Vec<serde_json::Value> = log.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 2);
    for (k, l) in lines.iter().enumerate() {
        assert_eq!(l["episode"], k);
        for f in ["return_mean", "success", "collisions_robot", "env_steps_per_s", "update_ms", "lr"] {
            assert!(l.get(f).is_some(), "{f} missing in {l}");
        }
    }
    assert!(std::fs::read_to_string(out.join("training.svg")).unwrap().starts_with("<svg"));
    let policy = out.join("policy.onnx");
    let eval = dir.path().join("eval");
    let o = rpf(
        dir.path(),
        &[
            "eval",
            "--scenario",
            "swap-6-r2",
            "--method",
            "rpf",
            "--seeds",
            "1",
            "--policy",
            policy.to_str().unwrap(),
            "--out",
            eval.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));

    // Resuming appends to the log.
    let ckpt = out.join("checkpoint.safetensors");
    let o = rpf(
        dir.path(),
        &[
            "train",
            "--episodes",
            "3",
            "--steps",
            "40",
            "--seed",
            "3",
            "--out",
            out.to_str().unwrap(),
            "--resume",
            ckpt.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(out.join("train.jsonl")).unwrap().lines().count(), 3);

    let o = rpf(dir.path(), &["train", "--episodes", "0"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}
