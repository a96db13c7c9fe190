//! `rpf eval`.

use rpf_planner::{PolicyKind, PolicyWeights};
use rpf_policy::save_policy;
use serde_json::Value;

use crate::{rpf, stderr};

const FIELDS: [&str; 14] = [
    "family",
    "scenario",
    "method",
    "seed",
    "success",
    "collisions_robot",
    "collisions_obstacle",
    "min_separation",
    "travel_distance",
    "smoothness",
    "makespan_s",
    "step_us",
    "reward",
    "reward_terms",
];

fn records(dir: &std::path::Path) -> Vec<Value> {
    let text = std::fs::read_to_string(dir.join("results.json")).expect("results.json written");
    match serde_json::from_str(&text).expect("results.json is JSON") {
        Value::Array(a) => a,
        other => panic!("results.json is not an array: {other}"),
    }
}

/// The command of the "done when", on a clean checkout: APF and ORCA on
/// circle-8-r3; ORCA brings all eight robots home without a collision.
#[test]
fn circle_8_r3_with_apf_and_orca() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = rpf(
        dir.path(),
        &[
            "eval",
            "--scenario",
            "circle-8-r3",
            "--method",
            "apf",
            "--method",
            "orca",
            "--seeds",
            "3",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let recs = records(&out);
    assert_eq!(recs.len(), 6);
    for r in &recs {
        for f in FIELDS {
            assert!(r.get(f).is_some(), "field {f} missing in {r}");
        }
        assert_eq!(r["scenario"], "circle-8-r3");
        assert!(r["travel_distance"].as_f64().unwrap() >= 5.8, "no robot can beat the straight line: {r}");
        assert!(r["step_us"].as_f64().unwrap() > 0.0);
    }
    let orca: Vec<&Value> = recs.iter().filter(|r| r["method"] == "orca").collect();
    assert_eq!(orca.len(), 3);
    for r in orca {
        assert_eq!(r["success"], true, "{r}");
        assert_eq!(r["arrived"], 8, "{r}");
        assert_eq!(r["collisions_robot"], 0, "{r}");
        assert!(r["min_separation"].as_f64().unwrap() >= 0.2, "{r}");
    }
    let table = std::fs::read_to_string(out.join("results.md")).unwrap();
    assert!(
        table.contains("| circle-8-r3 | apf | 3 |") && table.contains("| circle-8-r3 | orca | 3 | 3/3 |"),
        "{table}"
    );
    for m in ["apf", "orca"] {
        let svg = std::fs::read_to_string(out.join(format!("circle-8-r3-{m}.svg"))).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("circle-8-r3"), "{m} plot");
    }
}

#[test]
fn a_missing_policy_file_is_an_error_naming_it() {
    // Without --policy the shipped one flies (tests/e2e/anywhere.rs); a file named is used
    // or refused, never replaced by the shipped one.
    let dir = tempfile::tempdir().unwrap();
    let args = ["eval", "--scenario", "circle-8-r3", "--method", "rpf", "--policy", "models/rpf.onnx"];
    let o = rpf(dir.path(), &[&args[..], &["--seeds", "1"]].concat());
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("models/rpf.onnx: No such file"), "{e}");
}

#[test]
fn any_policy_file_of_the_interface_runs() {
    let dir = tempfile::tempdir().unwrap();
    let gains = dir.path().join("gains.onnx");
    let turn = dir.path().join("turn.onnx");
    let mut w = PolicyWeights::random(PolicyKind::Gains, 1);
    w.log_std = Some([-1.5, -1.5]);
    save_policy(&gains, &w).unwrap();
    save_policy(&turn, &PolicyWeights::random(PolicyKind::Turn, 2)).unwrap();
    let out = dir.path().join("out");
    let o = rpf(
        dir.path(),
        &[
            "eval",
            "--scenario",
            "swap-6-r2",
            "--method",
            "rpf",
            "--method",
            "ppo",
            "--seeds",
            "1",
            "--policy",
            gains.to_str().unwrap(),
            "--ppo-policy",
            turn.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let recs = records(&out);
    assert_eq!(recs.len(), 2);
    assert!(out.join("swap-6-r2-rpf.svg").exists() && out.join("swap-6-r2-ppo.svg").exists());

    let md = std::fs::read_to_string(out.join("results.md")).unwrap();
    assert!(md.contains("gains sampled from its Gaussian (σ = 0.223, 0.223"), "{md}");

    // A policy of the wrong kind is refused, naming the file.
    let o = rpf(dir.path(), &["eval", "--method", "rpf", "--policy", turn.to_str().unwrap(), "--seeds", "1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("turn.onnx") && stderr(&o).contains("`gains`"), "{}", stderr(&o));

    // A file without its training noise (a PyTorch export, say) flies its mean when asked,
    // and is refused, naming it and the way out, when asked to draw gains.
    let bare = dir.path().join("bare.onnx");
    save_policy(&bare, &PolicyWeights::random(PolicyKind::Gains, 1)).unwrap();
    let args = |gains: &'static str| {
        let mut a = vec!["eval", "--scenario", "swap-6-r2", "--method", "rpf", "--seeds", "1"];
        a.extend(["--policy", bare.to_str().unwrap(), "--out", out.to_str().unwrap(), "--gains", gains]);
        a
    };
    let o = rpf(dir.path(), &args("sampled"));
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("bare.onnx") && e.contains("policy.log_std") && e.contains("--gains mean"), "{e}");
    let o = rpf(dir.path(), &args("mean"));
    assert!(o.status.success(), "{}", stderr(&o));
    let md = std::fs::read_to_string(out.join("results.md")).unwrap();
    assert!(md.contains("bare.onnx, gains its mean"), "{md}");
    let o = rpf(dir.path(), &["eval", "--method", "apf", "--seeds", "1", "--correlation", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--correlation must be a positive time"), "{}", stderr(&o));
}

#[test]
fn bad_input_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let junk = dir.path().join("junk.onnx");
    std::fs::write(&junk, b"definitely not protobuf \xff\xff\xff").unwrap();
    let o = rpf(dir.path(), &["eval", "--method", "rpf", "--policy", junk.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("junk.onnx"), "{}", stderr(&o));

    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "name = \"bad\"\n[robots]\nlayout = \"circle\"\ncount = 4\nradius = -1.0\n")
        .unwrap();
    let o = rpf(dir.path(), &["eval", "--scenario", bad.to_str().unwrap(), "--method", "apf"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("bad.toml: robots.radius must be a positive number"), "{}", stderr(&o));

    let o = rpf(dir.path(), &["eval", "--scenario", "nowhere", "--method", "apf"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no scenario `nowhere`"), "{}", stderr(&o));

    let o = rpf(dir.path(), &["eval", "--method", "magic"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("unknown method `magic`"), "{}", stderr(&o));
}

/// The shipped policy, run from the repository root as on a clean checkout: `rpf eval
/// --scenario circle-8-r3 --scenario circle-8-r8 --method apf --method rpf`, the issue's
/// "done when" (docs/results.md): in both circles every RPF run brings all eight robots
/// home without a collision; in circle-8-r3 RPF's paths are shorter and smoother than
/// APF's (on the mean of the five seeds here, as of the 20 in docs/results.md); the
/// training reward pays more for RPF's flights than for APF's in both circles. RPF draws
/// its gains, the default (docs/rpf.md, "Sampled gains").
#[test]
fn the_shipped_policy_against_apf_on_the_circles() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = rpf(
        root,
        &[
            "eval",
            "--scenario",
            "circle-8-r3",
            "--scenario",
            "circle-8-r8",
            "--method",
            "apf",
            "--method",
            "rpf",
            "--seeds",
            "5",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let runs = records(&out);
    let of = |scenario: &str, method: &str| -> Vec<&Value> {
        runs.iter().filter(|r| r["scenario"] == scenario && r["method"] == method).collect()
    };
    let mean =
        |rs: &[&Value], key: &str| rs.iter().map(|r| r[key].as_f64().unwrap()).sum::<f64>() / rs.len() as f64;
    for scenario in ["circle-8-r3", "circle-8-r8"] {
        for r in of(scenario, "rpf") {
            assert_eq!(
                (r["collisions_robot"].as_u64(), r["collisions_obstacle"].as_u64()),
                (Some(0), Some(0)),
                "{r}"
            );
        }
    }
    for scenario in ["circle-8-r3", "circle-8-r8"] {
        let rpf = of(scenario, "rpf");
        assert_eq!(rpf.len(), 5);
        assert!(rpf.iter().all(|r| r["success"] == true && r["arrived"] == 8), "{scenario}: {rpf:?}");
    }
    let (rpf3, apf3) = (of("circle-8-r3", "rpf"), of("circle-8-r3", "apf"));
    assert!(mean(&rpf3, "smoothness") < mean(&apf3, "smoothness"));
    let (rpf_l, apf_l) = (mean(&rpf3, "travel_distance"), mean(&apf3, "travel_distance"));
    assert!(rpf_l < apf_l, "circle-8-r3: RPF flies {rpf_l} m per robot, APF {apf_l} m");
    let md = std::fs::read_to_string(out.join("results.md")).unwrap();
    assert!(md.contains("rpf: the shipped policy rpf.onnx, gains sampled"), "{md}");
    for scenario in ["circle-8-r3", "circle-8-r8"] {
        let (rpf, apf) = (mean(&of(scenario, "rpf"), "reward"), mean(&of(scenario, "apf"), "reward"));
        assert!(rpf > apf, "{scenario}: the reward pays {rpf} for RPF, {apf} for APF");
    }
}

/// `lab-6` is the default fleet's dry run as a scenario, so `rpf eval --scenario lab-6`
/// says whether a policy flies `rpf sim`; this keeps the two from drifting apart.
#[test]
fn the_lab_6_scenario_is_the_default_fleet() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let fleet = rpf_fleet::Fleet::load(&root.join("fleet.toml")).unwrap();
    let scenario = rpf_kinematic::scenario::Scenario::load("lab-6").unwrap();
    assert_eq!(scenario.obstacles(), fleet.arena.planner_obstacles());
    let rpf_kinematic::scenario::RobotsSpec::List { robots } = &scenario.robots else {
        panic!("lab-6 lists its robots: {:?}", scenario.robots)
    };
    let fleet_legs: Vec<_> = fleet.enabled().map(|d| (d.start, d.goal())).collect();
    let scenario_legs: Vec<_> = robots
        .iter()
        .map(|r| {
            (rpf_planner::Vec2::new(r.start[0], r.start[1]), rpf_planner::Vec2::new(r.goal[0], r.goal[1]))
        })
        .collect();
    assert_eq!(scenario_legs, fleet_legs);
    let arena = scenario.arena.as_ref().expect("lab-6 has an arena");
    assert_eq!(
        (arena.min, arena.max),
        ([fleet.arena.min.x, fleet.arena.min.y], [fleet.arena.max.x, fleet.arena.max.y])
    );
}

/// `rpf eval --suite` runs every member of the suite for every method and writes one table
/// per family; every record names its family. Family names also work with `--scenario`,
/// and a bad suite, a bad family name or a layout that cannot be made passable is refused
/// as bad input before any run.
#[test]
fn a_suite_runs_every_family_and_writes_a_table_for_each() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let args = ["eval", "--suite", "smoke", "--method", "apf", "--method", "orca", "--seeds", "1", "--out"];
    let o = rpf(dir.path(), &[&args[..], &[out.to_str().unwrap()]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let families = ["circle-4-r1", "door-4-w0.8", "clutter-4-w5-o4"];
    let recs = records(&out);
    assert_eq!(recs.len(), families.len() * 2);
    for r in &recs {
        assert!(families.contains(&r["family"].as_str().unwrap()), "{r}");
        assert_eq!(r["family"], r["scenario"]);
        assert_eq!(r["seed"], 0);
    }
    let md = std::fs::read_to_string(out.join("results.md")).unwrap();
    assert!(md.contains("Suite `smoke`: 3 families"), "{md}");
    for f in families {
        let table =
            md.split(&format!("\n### {f}\n")).nth(1).unwrap_or_else(|| panic!("no table for {f}: {md}"));
        let table = table.split("\n### ").next().unwrap();
        assert!(
            table.contains("| method | runs | success | arrived | robot contacts | obstacle contacts |"),
            "{table}"
        );
        for m in ["apf", "orca"] {
            assert!(table.contains(&format!("\n| {m} | 1 | ")), "{f} {m}: {table}");
            assert!(out.join(format!("{f}-{m}.svg")).exists(), "{f}-{m}.svg");
        }
    }
    // ORCA brings both groups through the door without a contact.
    assert!(md.contains("| door-4-w0.8 | orca | 1 | 1/1 | 4/4 |"), "{md}");

    let o = rpf(
        dir.path(),
        &[
            "eval",
            "--scenario",
            "line-4-s1",
            "--method",
            "orca",
            "--seeds",
            "1",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(records(&out).len(), 1);
    for (args, says) in [
        (
            &["eval", "--suite", "nope", "--method", "apf"][..],
            "no suite `nope`; the suites are paper, generalisation",
        ),
        (&["eval", "--scenario", "door-5-w1", "--method", "apf"][..], "N must be a multiple of 2"),
        (
            &["eval", "--scenario", "clutter-8-w3-o40", "--method", "apf", "--seeds", "1"][..],
            "no passable layout",
        ),
        (&["eval", "--suite", "smoke", "--method", "apf", "--seeds", "0"][..], "--seeds must be at least 1"),
    ] {
        let o = rpf(dir.path(), args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
    }
}

/// The suites keep out the arenas `rpf train` flies by default, so they must be the ones
/// the suites know as training arenas.
#[test]
fn the_suites_know_the_training_arenas() {
    for method in [rpf_train::TrainMethod::Rpf, rpf_train::TrainMethod::Ppo] {
        assert_eq!(rpf_train::TrainConfig::paper(method).arenas, rpf_kinematic::scenario::suite::TRAINING);
    }
}
