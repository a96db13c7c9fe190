//! The dry run of a fleet positioned on board (`[mocap] source = "onboard"`): its simulated
//! drones carry a positioning deck, the station runs no NatNet client and plans on each
//! drone's own pose log, and the estimator gate still catches a deck that never settles.

use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::station::{Running, drone, every_drone_home, sim_of, summary};

/// The default fleet with `[mocap]` holding only `source = "onboard"`, written to `dir`.
fn onboard_fleet(dir: &Path) -> PathBuf {
    let path = dir.join("onboard.toml");
    std::fs::write(&path, crate::fly_udp::onboard_fleet()).unwrap();
    path
}

fn sim(dir: &Path, extra: &[&str]) -> Running {
    let mut args = vec!["--speed", "4"];
    args.extend_from_slice(extra);
    sim_of(dir, &onboard_fleet(dir), &args)
}

#[test]
fn a_fleet_positioned_on_board_flies_its_dry_run_on_its_own_estimates() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("flight.mcap");
    let run = sim(dir.path(), &["--record", rec.to_str().unwrap()]);
    let (status, log) = run.wait(Duration::from_secs(120));
    assert_eq!(status.code(), Some(0), "{log}");
    assert!(!log.contains("motion capture:"), "no NatNet client ran: {log}");
    let s = summary(&dir.path().join("summary.json"));
    every_drone_home(&s);
    assert_eq!(s["recorded"]["datagrams"], 0, "{s:#}");
}

#[test]
fn a_deck_that_never_settles_the_filter_is_refused_before_arming() {
    let dir = tempfile::tempdir().unwrap();
    let run = sim(dir.path(), &["--no-record", "--no-poses", "cf1"]);
    let (status, log) = run.wait(Duration::from_secs(120));
    assert_eq!(status.code(), Some(1), "{log}");
    let s = summary(&dir.path().join("summary.json"));
    let outcome = drone(&s, "cf1")["outcome"].as_str().unwrap().to_owned();
    assert!(outcome.contains("estimator"), "cf1: {outcome}: {s:#}");
    assert_eq!(s["landed"], 5, "{s:#}");
}
