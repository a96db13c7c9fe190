//! A link that stalls in flight (`rpf sim --link-pause`, docs/failsafes.md, "Link silent
//! in flight"): within the firmware's window (it levels out 0.5 s after its last setpoint
//! and cuts the motors at 2 s) the station lands the drone under control; past it the
//! drone is reported lost, never landed. Whether a drone fell is the simulated firmware's
//! own account, which `rpf sim` prints at the end ("dry run: cfN's simulated firmware is
//! locked: …"), not the station's belief.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

use crate::fly_udp::{Served, default_fleet, fleet_at, fly};
use crate::station::{drone, sim_of, summary};

const NAMES: [&str; 6] = ["cf1", "cf2", "cf3", "cf4", "cf5", "cf6"];

fn repo_fleet() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fleet.toml")
}

/// Flies the default fleet with `--link-pause SPEC` (at 7 s every drone flies, even on a
/// loaded machine); returns the exit code, the log and the summary.
fn paused(spec: &str) -> (Option<i32>, String, serde_json::Value) {
    let dir = tempfile::tempdir().unwrap();
    let run = sim_of(dir.path(), &repo_fleet(), &["--no-record", "--link-pause", spec]);
    let (status, log) = run.wait(Duration::from_secs(120));
    let s = summary(&dir.path().join("summary.json"));
    (status.code(), log, s)
}

/// No simulated firmware cut its motors: nobody fell.
fn none_fell(log: &str) {
    assert!(!log.contains("simulated firmware is locked"), "a drone fell:\n{log}");
    assert!(!log.contains("reports itself locked"), "{log}");
}

/// Every drone of the fleet landed under control, whether or not it reached its goal.
fn every_drone_landed(log: &str, s: &serde_json::Value) {
    none_fell(log);
    assert_eq!(s["landed"], 6, "{s:#}\n{log}");
    for name in NAMES {
        assert_eq!(drone(s, name)["landed"], true, "{name}: {s:#}");
    }
    assert_eq!(s["collisions"], 0, "{s:#}\n{log}");
}

#[test]
fn a_one_second_pause_of_one_link_lands_that_drone_under_control_and_the_others_fly_on() {
    let (_, log, s) = paused("cf2:7:1.0");
    assert!(log.contains("cf2: link silent for 0.5"), "{log}");
    assert!(log.contains("cf2: link back after"), "{log}");
    every_drone_landed(&log, &s);
    assert_eq!(drone(&s, "cf2")["arrived"], false, "it landed where it was: {s:#}");
    assert!(!log.contains("link lost"), "{log}");
}

#[test]
fn a_pause_past_the_firmwares_watchdog_is_a_lost_link_and_never_a_landing() {
    let (code, log, s) = paused("cf2:7:3.0");
    assert_eq!(code, Some(1), "{log}");
    // The station gives up once the watchdog has passed (0.5 s of silence, then 2 s from
    // the last setpoint that could have reached it), says so without claiming the motors
    // are off, and tells what the drone reports when it is heard again.
    assert!(log.contains("cf2: link lost: nothing heard for 2.4"), "{log}");
    assert!(log.contains("cf2: link back after 3."), "{log}");
    assert!(log.contains("it reports itself locked"), "{log}");
    assert!(log.contains("dry run: cf2's simulated firmware is locked: its setpoint watchdog"), "{log}");
    let cf2 = drone(&s, "cf2");
    assert!(cf2["outcome"].as_str().unwrap().contains("link lost"), "{s:#}");
    assert_eq!(cf2["landed"], false, "it fell: {s:#}");
    assert_eq!(s["landed"], 5, "the others land: {s:#}");
}

#[test]
#[ignore = "three dry runs of about 25 s: CI's ignored step"]
fn pauses_of_every_link_within_the_firmwares_window_land_every_drone_under_control() {
    for pause in ["0.3", "1.0", "1.8"] {
        let (code, log, s) = paused(&format!("7:{pause}"));
        every_drone_landed(&log, &s);
        if pause == "0.3" {
            // Shorter than link_lost_s: nothing to recover; the flight goes on unchanged.
            assert_eq!(code, Some(0), "{log}");
            assert!(!log.contains("link silent"), "{log}");
            assert_eq!(s["arrived"], 6, "{s:#}");
        } else {
            for name in NAMES {
                assert!(log.contains(&format!("{name}: link back after")), "{pause} s, {name}:\n{log}");
            }
        }
    }
}

#[test]
#[ignore = "a dry run of about 25 s: CI's ignored step"]
fn a_pause_of_every_link_past_the_watchdog_loses_every_drone_and_lands_none() {
    let (code, log, s) = paused("7:3.0");
    assert_eq!(code, Some(1), "{log}");
    for name in NAMES {
        let outcome = drone(&s, name)["outcome"].as_str().unwrap().to_owned();
        assert!(outcome.contains("link lost"), "{name}: {outcome}: {s:#}");
        assert!(log.contains(&format!("dry run: {name}'s simulated firmware is locked")), "{log}");
    }
    assert_eq!(s["landed"], 0, "{s:#}");
    assert!(
        !log.contains("motors are off until"),
        "the drones never said so before the station ended:\n{log}"
    );
}

/// `rpf sim --serve` of the default fleet with `--link-pause SPEC` (times from the start of
/// serving) for `duration` seconds; its output lines stream into the returned channel.
fn serve_paused(dir: &std::path::Path, spec: &str, duration: &str) -> (Served, mpsc::Receiver<String>) {
    let path = dir.join("served.toml");
    std::fs::write(&path, default_fleet()).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_rpf"))
        .args(["sim", path.to_str().unwrap(), "--serve", "--base-port", "0", "--motive", "127.0.0.1:0"])
        .args(["--duration", duration, "--link-pause", spec])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("rpf sim --serve starts");
    let (tx, lines) = mpsc::channel();
    let stdout = child.stdout.take().unwrap();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                return;
            }
        }
    });
    let next = || lines.recv_timeout(Duration::from_secs(30)).expect("rpf sim --serve prints its addresses");
    let first = next();
    let motive =
        first.strip_prefix("simulated Motive on ").map(|r| r.split_whitespace().next().unwrap().to_owned());
    assert!(motive.is_some(), "{first}");
    let drones = (0..6)
        .map(|_| {
            let l = next();
            let mut words = l.split_whitespace();
            (words.next().unwrap().to_owned(), words.next().unwrap().to_owned())
        })
        .collect();
    (Served { child, motive, drones }, lines)
}

/// `rpf fly` over UDP while every served link pauses for `pause` s (at 8 s of serving, about
/// 6 s into the flight): every drone lands under control, and the served firmware, asked
/// when serving ends, says none of them locked.
fn fly_over_udp_through(pause: &str) {
    let dir = tempfile::tempdir().unwrap();
    // At 6 s of serving every drone flies, still apart: the default room's swap brings
    // pairs within a few tenths of a metre of each other around 8 s, and a paused link
    // leaves them uncommanded (levelled out, drifting), which no station can keep apart.
    let (mut served, lines) = serve_paused(dir.path(), &format!("6:{pause}"), "35");
    let fleet = fleet_at(dir.path(), &served, &default_fleet());
    let run = fly(dir.path(), &fleet, &["--no-record"]);
    let (_, log) = run.wait(Duration::from_secs(60));
    let s = summary(&dir.path().join("summary.json"));
    assert!(log.contains("link silent"), "the pause came before the flight ended:\n{log}");
    every_drone_landed(&log, &s);
    let ended = served.child.wait().unwrap();
    assert!(ended.success(), "rpf sim --serve ends at --duration");
    let told: Vec<String> = lines.try_iter().collect();
    assert!(!told.iter().any(|l| l.contains("locked")), "a served drone fell: {told:?}\n{log}");
}

#[test]
#[ignore = "real time, two processes, about a minute: CI's ignored step"]
fn fly_over_udp_lands_every_drone_through_link_pauses_of_one_and_of_almost_two_seconds() {
    fly_over_udp_through("1.0");
    fly_over_udp_through("1.8");
}
