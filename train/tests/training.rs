//! Training end to end: a short run exports a policy the planner accepts, the same seed
//! gives the same policy, and learning measurably improves the return.

use rpf_planner::PolicyKind;
use rpf_policy::load_policy;
use rpf_train::{TrainConfig, TrainEvent, TrainMethod, train};

fn short(method: TrainMethod) -> TrainConfig {
    TrainConfig {
        episodes: 3,
        steps: 60,
        update_every: 20,
        checkpoint_every: 2,
        validation_episodes: 2,
        ..TrainConfig::paper(method)
    }
}

#[test]
fn a_short_run_exports_a_policy_that_passes_the_cross_check() {
    for method in [TrainMethod::Rpf, TrainMethod::Ppo] {
        let dir = tempfile::tempdir().unwrap();
        let mut episodes = 0;
        let mut checkpoints = Vec::new();
        let mut validated = Vec::new();
        let out = train(&short(method), dir.path(), None, &mut |e| match e {
            TrainEvent::Episode(log) => {
                episodes += 1;
                assert!(log.return_mean.is_finite() && log.updates >= 1, "{log:?}");
            }
            TrainEvent::Checkpoint { episodes, .. } => checkpoints.push(episodes),
            TrainEvent::Validation(v) => validated.push(v.clone()),
        })
        .unwrap();
        assert_eq!(episodes, 3);
        assert_eq!(checkpoints, [2, 3]);
        // Every checkpoint is validated on two episodes of each of the six arenas; the
        // first is the best so far by definition, and best.onnx is one of the checkpoints.
        assert_eq!(validated.iter().map(|v| v.episodes).collect::<Vec<_>>(), [2, 3]);
        assert!(validated.iter().all(|v| v.runs == 12 && v.return_mean.is_finite()), "{validated:?}");
        assert!(validated[0].best);
        assert_eq!(validated[1].best, validated[1].score().beats(&validated[0].score()));
        assert_eq!(out.validations, validated);
        let best = out.best.as_ref().expect("best.onnx");
        assert!(load_policy(best).unwrap().max_diff <= 1e-4);
        let loaded = load_policy(&out.policy).unwrap();
        assert_eq!(loaded.weights.kind, method.kind());
        assert!(loaded.max_diff <= 1e-4);
        // The file records the noise it trained with, for sampled flight: log σ starts at
        // −1.5 and three short episodes move it little.
        let log_std = loaded.weights.log_std.expect("policy.log_std written");
        let dims = &log_std[..method.kind().action_dim()];
        assert!(dims.iter().all(|l| (l + 1.5).abs() < 0.05 && *l != -1.5), "{log_std:?}");
        assert_eq!(out.log.len(), 3);
        assert_eq!(out.log[0].scenario, "arena-dense-6");
        assert_eq!(out.log[1].scenario, "swap-6-r2");
    }
}

#[test]
fn same_seed_same_policy_and_resume_continues() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let c = short(TrainMethod::Rpf);
    let pa = train(&c, a.path(), None, &mut |_| {}).unwrap();
    let pb = train(&c, b.path(), None, &mut |_| {}).unwrap();
    assert_eq!(load_policy(&pa.policy).unwrap().weights, load_policy(&pb.policy).unwrap().weights);

    // Validation flies episodes of its own and leaves training alone.
    let d = tempfile::tempdir().unwrap();
    let quiet =
        train(&TrainConfig { validation_episodes: 0, ..c.clone() }, d.path(), None, &mut |_| {}).unwrap();
    assert_eq!(load_policy(&quiet.policy).unwrap().weights, load_policy(&pb.policy).unwrap().weights);
    assert!(quiet.best.is_none() && quiet.validations.is_empty());

    // The checkpoint keeps the best validation score, so a resumed run ranks against it.
    let before = pa.validations.iter().rfind(|v| v.best).expect("a best checkpoint").score();
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.path().join("checkpoint.json")).unwrap()).unwrap();
    assert_eq!(meta["best_score"]["successes"], before.successes);
    assert_eq!(meta["best_score"]["return_mean"].as_f64().map(|r| r as f32), Some(before.return_mean));

    // Resume from the checkpoint after 3 episodes for 2 more.
    let more = TrainConfig { episodes: 5, ..c.clone() };
    let resumed = train(&more, a.path(), Some(&pa.checkpoint), &mut |_| {}).unwrap();
    assert_eq!(resumed.log.first().map(|l| l.episode), Some(3));
    assert_eq!(resumed.log.len(), 2);
    let w = load_policy(&resumed.policy).unwrap().weights;
    assert_eq!(w.kind, PolicyKind::Gains);
    assert_ne!(w, load_policy(&pb.policy).unwrap().weights, "resumed training changed nothing");
    let after = &resumed.validations[0];
    assert_eq!(after.best, after.score().beats(&before), "{after:?} against {before:?}");

    // A checkpoint of the other method is refused.
    let ppo = TrainConfig { episodes: 4, ..short(TrainMethod::Ppo) };
    let e = train(&ppo, a.path(), Some(&pa.checkpoint), &mut |_| {}).unwrap_err();
    assert!(e.to_string().contains("checkpoint.json"), "{e}");
}

/// Learning works: on training arena (b) alone, the mean return of the last ten episodes
/// beats that of the first ten by a wide margin. About 20 s in release mode; CI runs it
/// with `cargo test --profile checked -p rpf-train -- --ignored` (or `--release`).
#[test]
#[ignore = "optimised-build learning test; CI runs it with --profile checked -- --ignored"]
fn learning_improves_the_return() {
    let dir = tempfile::tempdir().unwrap();
    let config = TrainConfig {
        episodes: 80,
        arenas: vec!["swap-6-r2".into()],
        checkpoint_every: 1000,
        ..TrainConfig::paper(TrainMethod::Rpf)
    };
    let out = train(&config, dir.path(), None, &mut |_| {}).unwrap();
    let mean = |w: &[rpf_train::EpisodeLog]| w.iter().map(|l| l.return_mean).sum::<f32>() / w.len() as f32;
    let (first, last) = (mean(&out.log[..10]), mean(&out.log[70..]));
    println!("return: first ten {first:.1}, last ten {last:.1}");
    assert!(last > first + 100.0, "no learning: first ten {first:.1}, last ten {last:.1}");
}

#[test]
fn the_learner_options_of_finding_17_train_and_scheduled_noise_is_not_learned() {
    let config = TrainConfig {
        team_credit: 1.0,
        critic: rpf_train::CriticView::Global,
        final_log_std: Some(-3.0),
        ..short(TrainMethod::Rpf)
    };
    let dir = tempfile::tempdir().unwrap();
    let out = train(&config, dir.path(), None, &mut |_| {}).unwrap();
    assert!(out.log.iter().all(|l| l.return_mean.is_finite() && l.updates >= 1), "{:?}", out.log);
    // Three episodes: log σ is −1.5, −2.25 and −3 in them, whatever the updates did.
    for (log, expected) in out.log.iter().zip([-1.5f32, -2.25, -3.0]) {
        let entropy = rpf_train::ppo::gaussian_entropy(&[expected, expected]) as f32;
        assert!(
            (log.entropy - entropy).abs() < 1e-5,
            "episode {}: {} vs {entropy}",
            log.episode,
            log.entropy
        );
    }
    let loaded = load_policy(&out.policy).unwrap();
    assert!(loaded.max_diff <= 1e-4);
    assert_eq!(loaded.weights.log_std, Some([-3.0, -3.0]), "the scheduled noise of the last episode");
}
