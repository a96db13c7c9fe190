//! `rpf fly` over UDP, two processes: `rpf sim --serve` serves the default fleet's drones
//! and its simulated Motive; `rpf fly` of a fleet file whose URIs are their `udp://`
//! addresses flies them. Real time (the served drones cannot be sped up), so these run in
//! CI's release step.

use std::collections::HashMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use crate::station::{Running, drone, replay_reproduces, summary};
use crate::stderr;

/// A running `rpf sim --serve`, killed when dropped.
struct Served {
    child: Child,
    motive: String,
    drones: HashMap<String, String>,
}

impl Drop for Served {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn default_fleet() -> String {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/fleet.toml")).unwrap();
    // Unicast, so no multicast group is shared with other tests.
    text.replace("transmission = \"multicast\"", "transmission = \"unicast\"")
}

/// Serves the default fleet on free ports; reads where each drone and Motive listen.
fn serve(dir: &Path) -> Served {
    let path = dir.join("served.toml");
    std::fs::write(&path, default_fleet()).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_rpf"))
        .args(["sim", path.to_str().unwrap(), "--serve", "--base-port", "0", "--motive", "127.0.0.1:0"])
        .args(["--duration", "300"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("rpf sim --serve starts");
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let first = lines.next().unwrap().unwrap();
    let motive = first.split_whitespace().nth(3).expect("the Motive address").to_owned();
    let drones = lines
        .by_ref()
        .take(6)
        .map(|l| {
            let l = l.unwrap();
            let mut words = l.split_whitespace();
            (words.next().unwrap().to_owned(), words.next().unwrap().to_owned())
        })
        .collect();
    Served { child, motive, drones }
}

/// The default fleet with its enabled drones at their served `udp://` addresses and
/// `[mocap]` at the served Motive.
fn fly_fleet(dir: &Path, served: &Served) -> PathBuf {
    let (host, port) = served.motive.rsplit_once(':').unwrap();
    let mut name = String::new();
    let mut out = String::new();
    for line in default_fleet().lines() {
        let line = if let Some(n) = line.strip_prefix("name = ") {
            name = n.trim_matches('"').to_owned();
            line.to_owned()
        } else if line.starts_with("uri = ") && served.drones.contains_key(&name) {
            format!("uri = \"{}\"", served.drones[&name])
        } else if line.starts_with("server = ") {
            format!("server = \"{host}\"\ncommand_port = {port}")
        } else if line.starts_with("local_interface = ") {
            "local_interface = \"127.0.0.1\"".to_owned()
        } else {
            line.to_owned()
        };
        out.push_str(&line);
        out.push('\n');
    }
    assert!(out.contains("udp://127.0.0.1:"), "{out}");
    let path = dir.join("fleet.toml");
    std::fs::write(&path, out).unwrap();
    path
}

fn fly(dir: &Path, fleet: &Path, extra: &[&str]) -> Running {
    let summary = dir.join("summary.json");
    let mut args = vec!["fly", fleet.to_str().unwrap(), "--summary", summary.to_str().unwrap()];
    args.extend_from_slice(&["--time-limit", "90"]);
    args.extend_from_slice(extra);
    Running::start(dir, &args)
}

#[test]
#[ignore = "real time, about a minute: CI's release step"]
fn fly_over_udp_flies_the_served_fleet_and_its_recording_replays() {
    let dir = tempfile::tempdir().unwrap();
    let served = serve(dir.path());
    let fleet = fly_fleet(dir.path(), &served);
    let check = crate::rpf(dir.path(), &["check", fleet.to_str().unwrap()]);
    assert!(check.status.success(), "{}\n{}", String::from_utf8_lossy(&check.stdout), stderr(&check));

    let rec = dir.path().join("flight.mcap");
    let run = fly(dir.path(), &fleet, &["--record", rec.to_str().unwrap()]);
    let (status, log) = run.wait(Duration::from_secs(180));
    assert_eq!(status.code(), Some(0), "{log}");
    let s = summary(&dir.path().join("summary.json"));
    assert_eq!(s["arrived"], 6, "{s:#}");
    assert_eq!(s["landed"], 6, "{s:#}");
    assert_eq!(s["collisions"], 0, "{s:#}");
    drop(served);

    // Replayed with its simulated drones: the same setpoints, tick for tick.
    replay_reproduces(dir.path(), &rec);
}

#[test]
#[ignore = "real time: CI's release step"]
fn ctrl_c_on_fly_over_udp_lands_everyone_and_exits_130() {
    let dir = tempfile::tempdir().unwrap();
    let served = serve(dir.path());
    let fleet = fly_fleet(dir.path(), &served);
    let mut run = fly(dir.path(), &fleet, &["--no-record"]);
    run.wait_for("cf1: flying", Duration::from_secs(60));
    run.signal("-INT");
    run.wait_for("stop: landing every drone", Duration::from_secs(10));
    let (status, log) = run.wait(Duration::from_secs(60));
    assert_eq!(status.code(), Some(130), "{log}");
    let s = summary(&dir.path().join("summary.json"));
    assert_eq!(s["landed"], 6, "{s:#}");
}

#[test]
#[ignore = "real time: CI's release step"]
fn killing_the_serving_process_mid_flight_is_reported_as_lost_links() {
    let dir = tempfile::tempdir().unwrap();
    let served = serve(dir.path());
    let fleet = fly_fleet(dir.path(), &served);
    let mut run = fly(dir.path(), &fleet, &["--no-record"]);
    run.wait_for("cf1: flying", Duration::from_secs(60));
    drop(served);
    run.wait_for("link lost", Duration::from_secs(10));
    let (status, log) = run.wait(Duration::from_secs(60));
    assert_eq!(status.code(), Some(1), "{log}");
    let s = summary(&dir.path().join("summary.json"));
    for name in ["cf1", "cf2", "cf3", "cf4", "cf5", "cf6"] {
        let outcome = drone(&s, name)["outcome"].as_str().unwrap().to_owned();
        assert!(outcome.contains("link lost"), "{name}: {outcome}: {s:#}");
    }
}
