//! The station's own faults are failsafes too (issue 31, docs/failsafes.md): a station loop
//! that stalls past the firmware's watchdog lands the fleet, a shorter stall is counted and
//! flown through, and a recording onto a full disk is a warning, not a lost summary.

use std::time::Duration;

use crate::station::{Running, every_drone_home, summary};

fn fleet() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fleet.toml")
}

fn sim(dir: &std::path::Path, extra: &[&str]) -> Running {
    let plot = dir.join("plot.svg");
    let mut args = vec!["--no-live", "--plot", plot.to_str().unwrap()];
    // A stalled loop is a stall of the wall clock: these flights keep to it.
    if !extra.contains(&"--speed") {
        args.extend_from_slice(&["--speed", "1"]);
    }
    args.extend_from_slice(extra);
    crate::station::sim_of(dir, &fleet(), &args)
}

/// A 1 s stall at 8 s (the drones fly from about 2.3 s): past the firmware's 0.5 s
/// setpoint watchdog, so the station lands every drone once it runs again; none falls
/// (the firmware cuts its motors only at 2 s).
#[test]
fn a_loop_stalled_past_the_firmware_watchdog_lands_every_drone() {
    let dir = tempfile::tempdir().unwrap();
    let mut run = sim(dir.path(), &["--no-record", "--stall-loop", "8:1"]);
    run.wait_for("landing every drone", Duration::from_secs(60));
    let (status, log) = run.wait(Duration::from_secs(60));
    assert_eq!(status.code(), Some(1), "{log}");
    assert!(log.contains("station loop: tick 1.") && log.contains("watchdog"), "{log}");
    let s = summary(&dir.path().join("summary.json"));
    assert_eq!(s["landed"], 6, "{s:#}");
    assert_eq!(s["collisions"], 0, "{s:#}");
    assert!(s["station"]["longest_tick_gap_s"].as_f64().unwrap() >= 1.0, "{s:#}");
}

/// A 0.3 s stall is within the watchdog: counted and told, and the flight goes on.
#[test]
fn a_short_loop_stall_is_counted_and_the_flight_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let run = sim(dir.path(), &["--no-record", "--stall-loop", "8:0.3"]);
    let (status, log) = run.wait(Duration::from_secs(120));
    assert_eq!(status.code(), Some(0), "{log}");
    assert!(log.contains("station loop: tick 0.") && !log.contains("landing every drone"), "{log}");
    let s = summary(&dir.path().join("summary.json"));
    every_drone_home(&s);
    assert!(s["station"]["late_ticks"].as_u64().unwrap() >= 1, "{s:#}");
}

/// Recording onto a device that is always full (`/dev/full`: every write fails with
/// ENOSPC): a warning at the first failed write, the flight flies on, and the summary is
/// printed and written with the recording's error; exit 1, since the asked-for recording
/// is missing.
#[test]
fn a_recording_onto_a_full_disk_is_a_warning_and_the_summary_is_still_written() {
    let dir = tempfile::tempdir().unwrap();
    let mut run = sim(dir.path(), &["--record", "/dev/full", "--speed", "2"]);
    run.wait_for("recording failed", Duration::from_secs(60));
    run.wait_for("cf1: flying", Duration::from_secs(60));
    let (status, log) = run.wait(Duration::from_secs(120));
    assert_eq!(status.code(), Some(1), "{log}");
    let s = summary(&dir.path().join("summary.json"));
    every_drone_home(&s);
    let e = s["station"]["recording_error"].as_str().unwrap();
    assert!(e.contains("No space left on device"), "{e}");
    assert!(dir.path().join("plot.svg").is_file());
}
