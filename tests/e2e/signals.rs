//! Every signal that ends a session lands the fleet first (issue 31): SIGHUP (the terminal
//! closed, the SSH session lost), SIGTERM and SIGQUIT (Ctrl-\) act as the first Ctrl-C, and
//! the exit code says which signal it was (128 + its number).

use std::time::Duration;

use crate::station::summary;

fn fleet() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fleet.toml")
}

/// Flies the default fleet, sends `signal` mid-flight and requires every drone landed, the
/// summary written and the exit code `code`.
fn lands_on(signal: &str, code: i32) {
    let dir = tempfile::tempdir().unwrap();
    let extra = ["--no-record", "--no-live", "--speed", "2"];
    let mut run = crate::station::sim_of(dir.path(), &fleet(), &extra);
    run.wait_for("cf1: flying", Duration::from_secs(60));
    run.signal(signal);
    run.wait_for("stop: landing every drone", Duration::from_secs(10));
    let (status, log) = run.wait(Duration::from_secs(60));
    assert_eq!(status.code(), Some(code), "{log}");
    let s = summary(&dir.path().join("summary.json"));
    assert_eq!(s["landed"], 6, "{s:#}");
    assert_eq!(s["arrived"], 0, "stopped in flight: {s:#}");
}

#[test]
fn sighup_mid_flight_lands_every_drone_and_exits_129() {
    lands_on("-HUP", 129);
}

#[test]
fn sigterm_mid_flight_lands_every_drone_and_exits_143() {
    lands_on("-TERM", 143);
}

#[test]
fn sigquit_mid_flight_lands_every_drone_and_exits_131() {
    lands_on("-QUIT", 131);
}

/// A second signal of another kind is the emergency stop, as a second Ctrl-C is.
#[test]
fn a_sigterm_after_a_sighup_is_an_emergency_stop() {
    let dir = tempfile::tempdir().unwrap();
    let extra = ["--no-record", "--no-live", "--speed", "2"];
    let mut run = crate::station::sim_of(dir.path(), &fleet(), &extra);
    run.wait_for("cf1: flying", Duration::from_secs(60));
    run.signal("-HUP");
    run.wait_for("stop: landing every drone", Duration::from_secs(10));
    run.signal("-TERM");
    let (status, log) = run.wait(Duration::from_secs(30));
    assert_eq!(status.code(), Some(1), "{log}");
    assert!(log.contains("emergency stop (SIGTERM)"), "{log}");
}
