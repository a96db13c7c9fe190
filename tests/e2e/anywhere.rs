//! Issue 18, "works from anywhere": an installed `rpf` in a folder with no `models/` beside
//! it starts a fleet with `rpf init`, checks and flies it, replays its recording, and
//! evaluates every planner, the policies being built into the binary.

use std::path::Path;

use serde_json::Value;

use crate::{rpf, stderr};

fn stdout(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn init_then_check_sim_and_replay_in_an_empty_folder() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let o = rpf(dir, &["init"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("wrote fleet.toml"), "{}", stdout(&o));
    let written = std::fs::read_to_string(dir.join("fleet.toml")).unwrap();
    let repo = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("fleet.toml")).unwrap();
    assert_eq!(written, repo);
    // A second init refuses to overwrite it, and says how.
    let o = rpf(dir, &["init"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("fleet.toml already exists; `rpf init --force`"), "{}", stderr(&o));
    assert!(rpf(dir, &["init", "--force"]).status.success());
    // A folder that does not exist yet is created.
    let o = rpf(dir, &["init", "lab/north"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.join("lab/north/fleet.toml").is_file());

    let o = rpf(dir, &["check"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // No warning about the policy: it is the shipped one. (The default fleet swaps places,
    // so each goal is another drone's pad: those warnings are expected.)
    assert!(!stderr(&o).contains("policy"), "{}", stderr(&o));
    assert!(stdout(&o).contains("policy: the shipped policy rpf.onnx, built into rpf"), "{}", stdout(&o));

    assert!(!dir.join("models").exists());
    let o = rpf(dir, &["sim", "--quiet", "--speed", "4", "--time-limit", "60", "--summary", "summary.json"]);
    assert_eq!(o.status.code(), Some(0), "{}\n{}", stdout(&o), stderr(&o));
    let s: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(
        (s["arrived"].as_u64(), s["landed"].as_u64(), s["collisions"].as_u64()),
        (Some(6), Some(6), Some(0))
    );
    let flown: Vec<&Value> =
        s["drones"].as_array().unwrap().iter().filter(|d| d["enabled"] == true).collect();
    assert_eq!(flown.len(), 6, "{s:#}");
    assert!(flown.iter().all(|d| d["landed"] == true), "every drone landed: {s:#}");

    // Its recording, whose fleet names no policy, replays from yet another folder with the
    // shipped policy.
    let recordings: Vec<_> =
        std::fs::read_dir(dir.join("recordings")).unwrap().map(|e| e.unwrap().path()).collect();
    let recording =
        recordings.iter().find(|p| p.extension().is_some_and(|e| e == "mcap")).expect("a recording");
    let elsewhere = tempfile::tempdir().unwrap();
    let o = rpf(
        elsewhere.path(),
        &["replay", recording.to_str().unwrap(), "--quiet", "--speed", "4", "--no-record"],
    );
    assert_eq!(o.status.code(), Some(0), "{}\n{}", stdout(&o), stderr(&o));
    assert!(stdout(&o).contains("setpoints: "), "{}", stdout(&o));
}

#[test]
fn eval_runs_rpf_and_ppo_from_an_empty_folder() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let o = rpf(
        tmp.path(),
        &["eval", "--scenario", "circle-4-r1", "--seeds", "1", "--out", out.to_str().unwrap()],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("skipping"), "{}", stderr(&o));
    let text = std::fs::read_to_string(out.join("results.json")).unwrap();
    let records: Vec<Value> = serde_json::from_str(&text).unwrap();
    let mut methods: Vec<&str> = records.iter().map(|r| r["method"].as_str().unwrap()).collect();
    methods.sort_unstable();
    assert_eq!(methods, ["apf", "orca", "ppo", "rpf", "rpf-paper"]);
    let md = std::fs::read_to_string(out.join("results.md")).unwrap();
    assert!(md.contains("rpf: the shipped policy rpf.onnx, gains sampled"), "{md}");
    assert!(md.contains("ppo: the shipped policy ppo.onnx"), "{md}");
    // An explicit policy file still wins, and a missing one is an error naming it.
    let o = rpf(tmp.path(), &["eval", "--method", "ppo", "--ppo-policy", "models/ppo.onnx", "--seeds", "1"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("models/ppo.onnx"), "{}", stderr(&o));
}
