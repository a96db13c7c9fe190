//! Every number on the command line is bounded (issue 16): a value out of range exits 2
//! with a message naming the flag and its range, before anything runs.

use std::path::PathBuf;

use crate::{rpf, stderr};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn numbers_out_of_range_exit_2_naming_the_flag() {
    let fleet = root().join("fleet.toml");
    let fleet = fleet.to_str().unwrap();
    let sim = |extra: &[&'static str]| {
        let mut v = vec!["sim", fleet, "--no-record", "--quiet"];
        v.extend_from_slice(extra);
        v
    };
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["replay", "none.mcap", "--speed", "1e-300"],
            "--speed <X|max>': must lie in [0.01, 1000], or max",
        ),
        (vec!["replay", "none.mcap", "--speed", "inf"], "must lie in [0.01, 1000], or max"),
        (sim(&["--speed", "1001"]), "--speed <X|max>': must lie in [0.01, 1000], or max"),
        (sim(&["--speed", "fast"]), "not a number; expected one in [0.01, 1000], or max"),
        (vec!["replay", "none.mcap", "--max-difference", "nan"], "must lie in [0, 1000]"),
        (
            sim(&["--kill-link", "cf1:1e300"]),
            "--kill-link cf1:1e300: \"1e300\" is not a number of seconds: must lie in [0, 86400]",
        ),
        (sim(&["--occlude", "cf2:0-1e300"]), "--occlude cf2:0-1e300: \"1e300\" is not a number of seconds"),
        (sim(&["--gust", "cf1:1e300:0.5,0"]), "--gust cf1:1e300:0.5,0: \"1e300\" is not a number of seconds"),
        (
            sim(&["--battery-life", "cf4:1e300"]),
            "--battery-life cf4:1e300: \"1e300\" is not a number of seconds",
        ),
        (sim(&["--battery-life", "cf4:0"]), "a battery lasts more than 0 s"),
        (
            sim(&["--panic-task", "cf2:1e300"]),
            "--panic-task cf2:1e300: \"1e300\" is not a number of seconds: must lie in [0, 86400]",
        ),
        (sim(&["--time-limit", "1e300"]), "--time-limit <S>': must lie in (0, 86400]"),
        (sim(&["--mocap-loss", "2"]), "must lie in [0, 1]"),
        (vec!["sim", fleet, "--serve", "--duration", "1e300"], "must lie in [0, 86400]"),
        (vec!["sim", fleet, "--bench", "--bench-drones", "100000000000"], "--bench-drones"),
        (vec!["sim", fleet, "--bench", "--bench-seconds", "1e300"], "must lie in (0, 3600]"),
        (vec!["mocap", "serve", "--duration", "1e300"], "must lie in [0, 86400]"),
        (vec!["mocap", "serve", "--latency-ms", "1e300"], "must lie in [0, 1000]"),
        (vec!["mocap", "listen", "--server", "127.0.0.1", "--timeout", "1e300"], "must lie in (0, 3600]"),
        (vec!["eval", "--seeds", "18446744073709551615"], "--seeds must be at most 100000"),
        (
            vec!["eval", "--correlation", "1e300"],
            "--correlation must be a positive time in seconds, at most 3600",
        ),
        (vec!["train", "--steps", "100000000000"], "--steps"),
        (vec!["train", "--turn-penalty=-1e9"], "must lie in [-1000000, 1000000]"),
    ];
    let dir = tempfile::tempdir().unwrap();
    for (args, says) in cases {
        let o = rpf(dir.path(), &args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: expected `{says}` in:\n{err}");
    }
}
