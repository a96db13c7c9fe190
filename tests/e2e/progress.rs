//! The progress watch end to end (docs/failsafes.md, "No progress"): the default fleet with
//! cf1 refused on its pad, which is cf4's goal. Before the watch, cf4 hovered short of the
//! pad from 20 s until its battery was critical (110 s); now it lands where it is once it has
//! come no closer for `stall_after_s` (20 s), and the flight ends.

use std::path::Path;
use std::time::Duration;

use crate::station::{Running, drone, summary};

#[test]
fn a_goal_on_a_refused_drones_pad_lands_short_within_the_progress_bound_not_on_a_flat_battery() {
    let dir = tempfile::tempdir().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let fleet = root.join("fleet.toml");
    let out = dir.path().join("summary.json");
    let args = [
        "sim",
        fleet.to_str().unwrap(),
        "--no-record",
        "--no-live",
        "--no-telemetry",
        "cf1",
        "--speed",
        "4",
        // Longer than the 110 s the batteries lasted before: the flight must end by itself.
        "--time-limit",
        "150",
        "--summary",
        out.to_str().unwrap(),
    ];
    let run = Running::start(dir.path(), &args);
    let (status, log) = run.wait(Duration::from_secs(120));
    // A refusal: the flight did not do all it was asked, exit 1 (docs/station.md).
    assert_eq!(status.code(), Some(1), "{log}");
    assert!(log.contains("cf1: refused: telemetry did not start"), "{log}");
    assert!(log.contains("cf4 lands: no progress toward its goal"), "{log}");
    assert!(!log.contains("battery critical"), "{log}");
    assert!(!log.contains("time limit"), "{log}");
    let s = summary(&out);
    assert_eq!(s["landed"], 5, "{s:#}");
    assert_eq!(s["collisions"], 0, "{s:#}");
    for other in ["cf2", "cf3", "cf5", "cf6"] {
        assert_eq!(drone(&s, other)["arrived"], true, "{other}: {s:#}");
    }
    let cf4 = drone(&s, "cf4");
    assert_eq!((cf4["arrived"].as_bool(), cf4["landed"].as_bool()), (Some(false), Some(true)), "{s:#}");
    // cf4 stayed off cf1's pad ([1.4, 0]) by more than 2r.
    let p = &cf4["final_position"];
    let off = (p[0].as_f64().unwrap() - 1.4).hypot(p[1].as_f64().unwrap());
    assert!(off > 0.2, "cf4 landed {off:.3} m from cf1's pad: {s:#}");
    // Take-off near 12 s (after cf1's refusal), the others arrive by about 25 s; cf4's last
    // progress is no later, so it lands by 25 + 20 s and the flight ends a landing later,
    // far from the 110 s its battery would have lasted.
    let duration = s["duration_s"].as_f64().unwrap();
    assert!(duration < 60.0, "the flight took {duration} s: {s:#}");
}

#[test]
fn rpf_check_warns_that_a_goal_is_another_drones_pad_at_its_line() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let o = crate::rpf(root, &["check", "fleet.toml"]);
    let err = crate::stderr(&o);
    assert!(o.status.success(), "a warning, not an error: {err}");
    let text = std::fs::read_to_string(root.join("fleet.toml")).unwrap();
    // cf4's goal is cf1's start: the line of cf4's `goal`.
    let cf4 = text.find("name = \"cf4\"").unwrap();
    let line =
        text[..cf4].lines().count() + 1 + text[cf4..].lines().position(|l| l.starts_with("goal = ")).unwrap();
    let block =
        err.split("\n\n").find(|b| b.contains("drone \"cf4\"'s goal is 0.000 m from drone \"cf1\"'s start"));
    let block = block.unwrap_or_else(|| panic!("no warning for cf4's goal:\n{err}"));
    assert!(block.starts_with("warning: "), "{block}");
    assert!(block.contains(&format!("--> fleet.toml:{line}:8")), "line {line}: {block}");
    assert!(block.contains("stall_after_s = 20 s"), "{block}");
}
