//! `rpf train`. Training needs the binary's `train` feature (`--all-features`, as the
//! README's test command runs); without it `rpf train` says how to build the trainer.

use crate::{rpf, stderr};

/// A few short episodes through the binary: a log line per episode, a curve, and a policy
/// that `rpf eval --policy` flies.
#[cfg(feature = "train")]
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

/// Every flag is named after the setting it sets (`--gae-lambda` sets `gae_lambda`,
/// `--init-action-lambda` λ of `init_action`, `--collision` `collision`); the names before
/// the rename still work, hidden, and train exactly the same policy. A value out of range
/// is a usage error naming the flag, whichever name typed it.
#[cfg(feature = "train")]
#[test]
fn renamed_flags_and_their_old_names_train_the_same_policy() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, flags: [&str; 6]| {
        let out = dir.path().join(name);
        let mut args = vec!["train", "--episodes", "1", "--steps", "30", "--seed", "4"];
        args.extend(["--validation-episodes", "0", "--out", out.to_str().unwrap()]);
        args.extend(flags);
        let o = rpf(dir.path(), &args);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        std::fs::read(out.join("policy.onnx")).unwrap()
    };
    let new = run("new", ["--gae-lambda", "0.8", "--init-action-lambda", "3.5", "--collision", "continue"]);
    let old = run("old", ["--gae-tau", "0.8", "--init-lambda", "3.5", "--collisions", "continue"]);
    assert!(new == old, "the old flag names train another policy");
    let default =
        run("default", ["--gae-lambda", "0.9", "--init-action-lambda", "2.5", "--collision", "terminal"]);
    assert!(new != default, "the flags changed nothing");

    for (args, expect) in [
        (["--gae-tau", "2"], "--gae-lambda: `gae_lambda` must lie in [0, 1], is 2"),
        (["--gae-lambda", "-0.5"], "--gae-lambda: `gae_lambda` must lie in [0, 1], is -0.5"),
        (["--init-lambda", "6"], "--init-action-lambda: `init_action[1]` must lie in [0, 5]"),
        (["--gamma", "0"], "--gamma: `gamma` must lie in (0, 1], is 0"),
    ] {
        let o =
            rpf(dir.path(), &["train", args[0], args[1], "--out", dir.path().join("bad").to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(expect), "{args:?}: {}", stderr(&o));
    }
    let o = rpf(dir.path(), &["train", "--method", "ppo", "--init-action-lambda", "3"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("only with --method rpf"), "{}", stderr(&o));
    assert!(!dir.path().join("bad").exists(), "a refused run writes nothing");
}

/// Without the `train` feature `rpf train` still takes its flags, then refuses as a usage
/// error (exit 2) saying how to build the trainer, and writes nothing.
#[cfg(not(feature = "train"))]
#[test]
fn without_the_train_feature_rpf_train_says_how_to_get_the_trainer() {
    let dir = tempfile::tempdir().unwrap();
    let o = rpf(dir.path(), &["train", "--help"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("--episodes"));
    let out = dir.path().join("run");
    let o = rpf(dir.path(), &["train", "--episodes", "2", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("built without the trainer"), "{}", stderr(&o));
    assert!(stderr(&o).contains("--features train"), "{}", stderr(&o));
    assert!(!out.exists(), "a refused run writes nothing");
}
