//! The station against the simulated stock firmware of each release (issue 30): every
//! release the README names connects and flies; an arming-required build is armed by its
//! own report; a locked, tumbled or crashed drone is refused naming the bit; an emergency
//! stop is reported as the drone reports it.

use std::time::Duration;

use crate::station::{Running, drone, sim_of, summary};

fn fleet() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fleet.toml")
}

/// Every stock release from 2023.11 to 2026.04 in one dry run, one per drone (2026.08, the
/// default, flies in every other test): each connects, says which firmware it found, passes
/// the gates without an arming request (auto-arming), flies and lands on its own flags.
/// Below protocol 12 the supervisor port does not exist; the drones fly all the same.
#[test]
fn every_release_the_readme_names_flies() {
    let dir = tempfile::tempdir().unwrap();
    let releases = [
        ("cf1", "2023.11", 7),
        ("cf2", "2024.10", 8),
        ("cf3", "2025.02", 9),
        ("cf4", "2025.09", 10),
        ("cf5", "2025.12.1", 10),
        ("cf6", "2026.04", 12),
    ];
    let flags: Vec<String> = releases.iter().map(|(d, r, _)| format!("{d}:{r}")).collect();
    let mut extra = vec!["--no-record", "--no-live", "--speed", "4"];
    for f in &flags {
        extra.extend(["--firmware", f.as_str()]);
    }
    let (status, log) = sim_of(dir.path(), &fleet(), &extra).wait(Duration::from_secs(180));
    assert_eq!(status.code(), Some(0), "{log}");
    for (d, release, protocol) in releases {
        let connected = format!("{d}: connected: firmware {release} (protocol {protocol})");
        assert!(log.contains(&connected), "{connected}\n{log}");
    }
    assert!(!log.contains("arming it"), "auto-armed drones are sent no arming request:\n{log}");
    let s = summary(&dir.path().join("summary.json"));
    assert_eq!((s["arrived"].as_u64(), s["landed"].as_u64()), (Some(6), Some(6)), "{s:#}");
}

/// A build that requires arming (Crazyflie 2.1 Brushless, Bolt: `supervisor.info` 0x0001 on
/// the pad) is armed, on the supervisor port from protocol 12 and on the platform port
/// before it, counts as armed only when it says so, and flies.
#[test]
fn an_arming_required_build_is_armed_by_its_report_and_flies() {
    let dir = tempfile::tempdir().unwrap();
    let extra = [
        "--no-record",
        "--no-live",
        "--speed",
        "4",
        "--firmware",
        "2026.08-brushless",
        "--firmware",
        "cf2:2025.02-brushless",
    ];
    let (status, log) = sim_of(dir.path(), &fleet(), &extra).wait(Duration::from_secs(180));
    assert_eq!(status.code(), Some(0), "{log}");
    for d in 1..=6 {
        assert!(
            log.contains(&format!("cf{d}: pre-flight checks passed"))
                && log.contains(&format!("cf{d}: arming")),
            "cf{d}\n{log}"
        );
    }
    let s = summary(&dir.path().join("summary.json"));
    assert_eq!((s["arrived"].as_u64(), s["landed"].as_u64()), (Some(6), Some(6)), "{s:#}");
    assert!(!log.contains("is locked"), "no drone's motors were cut by a disarm in flight:\n{log}");
}

/// Locked, tumbled and crashed drones are refused before arming, each naming its bit; the
/// others fly.
#[test]
fn a_locked_tumbled_or_crashed_drone_is_refused_naming_the_bit() {
    let dir = tempfile::tempdir().unwrap();
    let extra = [
        "--no-record",
        "--no-live",
        "--speed",
        "4",
        "--locked",
        "cf1",
        "--tumbled",
        "cf2",
        "--crashed",
        "cf3",
    ];
    let (status, log) = sim_of(dir.path(), &fleet(), &extra).wait(Duration::from_secs(180));
    assert_eq!(status.code(), Some(1), "{log}");
    let s = summary(&dir.path().join("summary.json"));
    for (d, bit) in [("cf1", "0x0040"), ("cf2", "0x0020"), ("cf3", "0x0080")] {
        let state = drone(&s, d)["outcome"].as_str().unwrap_or_default().to_owned();
        assert!(state.contains("refused: supervisor") && state.contains(bit), "{d}: {state}\n{s:#}");
    }
    assert_eq!(s["landed"].as_u64(), Some(3), "{s:#}");
}

/// Starts the default fleet with `extra`, waits until it flies, then sends two SIGINTs: the
/// second is the emergency stop.
fn emergency_stop(extra: &[&str]) -> (std::process::ExitStatus, String) {
    let dir = tempfile::tempdir().unwrap();
    let mut args = vec!["--no-record", "--no-live", "--speed", "2"];
    args.extend_from_slice(extra);
    let mut run: Running = sim_of(dir.path(), &fleet(), &args);
    run.wait_for("cf1: flying", Duration::from_secs(90));
    run.signal("-INT");
    run.wait_for("stop: landing every drone", Duration::from_secs(10));
    run.signal("-INT");
    run.wait(Duration::from_secs(60))
}

/// On a drone that acts on it, "motors off" is printed only once the drone reports it, per
/// drone, with the means that did it.
#[test]
fn an_emergency_stop_is_confirmed_by_the_drone() {
    let (status, log) = emergency_stop(&[]);
    assert_eq!(status.code(), Some(1), "{log}");
    assert!(log.contains("emergency stop (SIGINT): sent; each drone's own report follows"), "{log}");
    for d in 1..=6 {
        // Its word: can-fly clear (free fall) or locked, whichever sample comes first.
        let confirmed = format!("cf{d}: motors off, as it reports");
        assert!(log.contains(&confirmed), "{confirmed}\n{log}");
        // The simulated world's own account agrees.
        let world = format!("dry run: cf{d}'s simulated firmware is locked: an emergency stop");
        assert!(log.contains(&world), "{world}\n{log}");
    }
    assert!(!log.contains("NOT confirmed"), "{log}");
}

/// A drone that ignores the supervisor port's and the localization port's stop (a firmware
/// that does not act on the packets) is sent the stop again by each means; the param
/// `stabilizer.stop` stops it, and it is reported as it reports. One that ignores every
/// means is reported unconfirmed, and never "motors off".
#[test]
fn an_emergency_stop_the_drone_ignores_is_reported_unconfirmed_and_retried() {
    let (status, log) = emergency_stop(&["--ignores-estop-packets", "cf2", "--ignores-estop", "cf3"]);
    assert_eq!(status.code(), Some(1), "{log}");
    assert!(
        log.contains("cf2: motors off, as it reports") && log.contains("by the param stabilizer.stop"),
        "{log}"
    );
    assert!(log.contains("cf3: emergency stop NOT confirmed"), "{log}");
    assert!(!log.contains("cf3: motors off"), "{log}");
    assert!(log.contains("cf1: motors off, as it reports"), "{log}");
}
