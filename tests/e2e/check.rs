//! `rpf check`: the default fleet passes; every file of the broken corpus fails with exit
//! code 2 and a diagnostic at the line its header names.

use std::path::{Path, PathBuf};

use crate::{rpf, stderr};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The `# expect: LINE: FRAGMENT` headers of a corpus file.
fn expectations(path: &Path) -> Vec<(usize, String)> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut v = Vec::new();
    for l in text.lines().take_while(|l| l.starts_with('#')) {
        if let Some(rest) = l.strip_prefix("# expect: ") {
            let (line, fragment) = rest.split_once(": ").expect("`# expect: LINE: FRAGMENT`");
            v.push((line.parse().expect("a line number"), fragment.to_owned()));
        }
    }
    assert!(text.starts_with("# broken: "), "{}: no `# broken:` header", path.display());
    assert!(!v.is_empty(), "{}: no `# expect:` header", path.display());
    v
}

#[test]
fn the_default_fleet_passes() {
    let o = rpf(&root(), &["check"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.starts_with("fleet.toml: ok: 6 drones (+1 disabled) on 2 radios"), "{out}");
    assert!(out.contains("0/80/2M") && out.contains("1/76/2M"), "{out}");
    assert!(!stderr(&o).contains("error"), "{}", stderr(&o));
}

#[test]
fn every_broken_fleet_fails_at_its_line() {
    let dir = root().join("tests/fleet-broken");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 20, "the corpus has {} files", files.len());
    for path in files {
        let name = path.file_name().unwrap().to_str().unwrap().to_owned();
        let o = rpf(&dir, &["check", &name]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(o.stdout.is_empty(), "{name}: printed a summary");
        // Diagnostics are separated by blank lines; one of them must hold both the
        // position and the message.
        for (line, fragment) in expectations(&path) {
            let at = format!("--> {name}:{line}:");
            assert!(
                err.split("\n\n").any(|block| block.contains(&at) && block.contains(&fragment)),
                "{name}: no diagnostic `{fragment}` at line {line} in:\n{err}"
            );
        }
        assert!(err.contains("nothing takes off"), "{name}: {err}");
    }
}

#[test]
fn a_missing_file_is_a_usage_error() {
    let dir = tempfile::tempdir().unwrap();
    // Both the check and a first `rpf sim` in an empty folder point at `rpf init`.
    for args in [&["check"][..], &["sim"]] {
        let o = rpf(dir.path(), args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = stderr(&o);
        assert!(err.contains("fleet.toml: no such fleet file; `rpf init` writes"), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

/// Several mistakes in one file: each is reported at its line, with the count at the end.
#[test]
fn every_error_is_reported_at_once() {
    let text = std::fs::read_to_string(root().join("fleet.toml")).unwrap();
    let broken = text
        .replacen("speed = 0.5 ", "sped = 0.5 ", 1)
        .replacen("name = \"cf5\"", "name = \"cf4\"", 1)
        .replacen("goal = [0.7, 1.21]", "goal = [0.7, 2.21]", 1);
    let line_of = |needle: &str| broken.lines().position(|l| l.contains(needle)).unwrap() + 1;
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("fleet.toml"), &broken).unwrap();
    let o = rpf(dir.path(), &["check"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    let cf4_twice =
        broken.match_indices("name = \"cf4\"").nth(1).map(|(i, _)| broken[..i].lines().count() + 1);
    for (line, fragment) in [
        (line_of("sped = 0.5"), "unknown field `sped`"),
        (cf4_twice.unwrap(), "drone name \"cf4\" is used twice"),
        (line_of("goal = [0.7, 2.21]"), "is outside the geofence"),
    ] {
        let at = format!("--> fleet.toml:{line}:");
        assert!(
            err.split("\n\n").any(|b| b.contains(&at) && b.contains(fragment)),
            "`{fragment}` at {line}:\n{err}"
        );
    }
    assert!(err.contains("fleet.toml: 3 errors"), "{err}");
}

/// `rpf check` is linear in its input (issue 16: a 5 MB file of broken drones ran past two
/// minutes): a file of some 25 000 broken drones, several MB, is checked and every error
/// counted. The time is not asserted: the test binary is a debug build on a shared machine.
#[test]
fn a_file_of_many_broken_drones_is_checked_whole() {
    let mut text = String::from(
        "[mocap]\nserver = \"192.168.1.10\"\n\n[[radio]]\ndongle = 0\nchannel = 80\npose_broadcast = false\n\n\
         [arena]\nmin = [-100.0, -100.0]\nmax = [100.0, 100.0]\nceiling = 2.5\n\n[planner]\nmethod = \"apf\"\n\n",
    );
    let n: u32 = 25_000;
    for i in 0..n {
        let (x, y) = (-99.0 + f64::from(i % 390) * 0.5, -99.0 + f64::from(i / 390) * 0.5);
        let drone = format!(
            "[[drone]]\nname = \"cf{i}\"\nuri = \"radio://0/80/2M/E7{i:08X}\"\nstart = [{x:.2}, {y:.2}]\ngoal = [{x:.2}, {:.2}]\n",
            y + 0.25
        );
        text.push_str(&drone);
        // One mistake each: a log rate crazyflie-lib refuses, a spare's bad tolerance, a typo.
        text.push_str(match i % 3 {
            0 => "log_rate_hz = 150\n\n",
            1 => "enabled = false\nstart_tolerance = -1\n\n",
            _ => "colour = \"red\"\n\n",
        });
    }
    assert!(text.len() > 3_000_000, "{} bytes", text.len());
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("many.toml"), &text).unwrap();
    let o = rpf(dir.path(), &["check", "many.toml"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{}", &err[err.len().saturating_sub(2000)..]);
    // Every drone's mistake, and the one radio over its packet budget.
    let expected = n as usize + 1;
    let tail = &err[err.len().saturating_sub(500)..];
    assert!(err.contains(&format!("many.toml: {expected} errors; nothing takes off")), "{tail}");
    // Each rendered error, then the count's own line.
    assert_eq!(err.matches("error: ").count(), expected + 1, "{tail}");
    // The last drone's log rate (line, column): positions are right to the end of the file.
    let last =
        text.lines().enumerate().filter(|(_, l)| *l == "log_rate_hz = 150").last().map_or(0, |(i, _)| i + 1);
    assert!(err.contains(&format!("--> many.toml:{last}:15")), "{tail}");
    assert!(err.contains("unknown field `colour`") && err.contains("`log_rate_hz` must lie in"), "{tail}");
}
