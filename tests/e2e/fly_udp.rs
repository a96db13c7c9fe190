//! `rpf fly` over UDP, two processes: `rpf sim --serve` serves the default fleet's drones
//! and its simulated Motive; `rpf fly` of a fleet file whose URIs are their `udp://`
//! addresses flies them, on the served Motive's poses or (`source = "onboard"`) on the
//! drones' own estimates with no Motive at all. Real time (the served drones cannot be sped
//! up), so these run in CI's ignored step.

use std::collections::HashMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use crate::station::{Running, drone, every_drone_home, replay_reproduces, summary};
use crate::stderr;

/// A running `rpf sim --serve`, killed when dropped.
pub(crate) struct Served {
    pub(crate) child: Child,
    /// The simulated Motive's command address; `None` when the served fleet positions itself.
    pub(crate) motive: Option<String>,
    pub(crate) drones: HashMap<String, String>,
}

impl Drop for Served {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

pub(crate) fn default_fleet() -> String {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/fleet.toml")).unwrap();
    // Unicast, so no multicast group is shared with other tests.
    text.replace("transmission = \"multicast\"", "transmission = \"unicast\"")
}

/// Serves the default fleet on free ports; reads where each drone and Motive listen.
pub(crate) fn serve(dir: &Path) -> Served {
    serve_text(dir, &default_fleet())
}

/// The default fleet positioned on board: `[mocap]` holds only `source = "onboard"`.
pub(crate) fn onboard_fleet() -> String {
    let text = default_fleet();
    let start = text.find("[mocap]").unwrap();
    let end = start + text[start..].find("\n# ---").unwrap();
    format!("{}[mocap]\nsource = \"onboard\"\n{}", &text[..start], &text[end..])
}

/// Serves the fleet `text` on free ports; reads where each drone (and Motive) listen.
fn serve_text(dir: &Path, text: &str) -> Served {
    serve_with(dir, text, &[])
}

/// [`serve_text`] with more flags for `rpf sim --serve` (the firmware, its faults).
pub(crate) fn serve_with(dir: &Path, text: &str, extra: &[&str]) -> Served {
    let path = dir.join("served.toml");
    std::fs::write(&path, text).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_rpf"))
        .args(["sim", path.to_str().unwrap(), "--serve", "--base-port", "0", "--motive", "127.0.0.1:0"])
        .args(["--duration", "300"])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("rpf sim --serve starts");
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let first = lines.next().unwrap().unwrap();
    let motive = first
        .strip_prefix("simulated Motive on ")
        .map(|rest| rest.split_whitespace().next().unwrap().to_owned());
    assert!(motive.is_some() || first.starts_with("no simulated Motive"), "{first}");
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
    fleet_at(dir, served, &default_fleet())
}

/// `text` with its enabled drones at their served `udp://` addresses and, if the served
/// fleet has a Motive, `[mocap]` at it.
pub(crate) fn fleet_at(dir: &Path, served: &Served, text: &str) -> PathBuf {
    let (host, port) = served.motive.as_deref().and_then(|m| m.rsplit_once(':')).unwrap_or_default();
    let mut name = String::new();
    let mut out = String::new();
    for line in text.lines() {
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

pub(crate) fn fly(dir: &Path, fleet: &Path, extra: &[&str]) -> Running {
    let summary = dir.join("summary.json");
    let mut args = vec!["fly", fleet.to_str().unwrap(), "--summary", summary.to_str().unwrap()];
    args.extend_from_slice(&["--time-limit", "90"]);
    args.extend_from_slice(extra);
    Running::start(dir, &args)
}

/// `rpf check` accepts `fleet`, and `rpf fly` of it, recorded, exits 0: the recording and
/// the flight's log.
fn checked_recorded_flight(dir: &Path, fleet: &Path) -> (PathBuf, String) {
    let check = crate::rpf(dir, &["check", fleet.to_str().unwrap()]);
    assert!(check.status.success(), "{}\n{}", String::from_utf8_lossy(&check.stdout), stderr(&check));
    let rec = dir.join("flight.mcap");
    let run = fly(dir, fleet, &["--record", rec.to_str().unwrap()]);
    let (status, log) = run.wait(Duration::from_secs(180));
    assert_eq!(status.code(), Some(0), "{log}");
    (rec, log)
}

#[test]
#[ignore = "real time, about a minute: CI's ignored step"]
fn fly_over_udp_flies_the_served_fleet_and_its_recording_replays() {
    let dir = tempfile::tempdir().unwrap();
    let served = serve(dir.path());
    let fleet = fly_fleet(dir.path(), &served);
    let (rec, _log) = checked_recorded_flight(dir.path(), &fleet);
    let s = summary(&dir.path().join("summary.json"));
    every_drone_home(&s);
    drop(served);

    // Replayed with its simulated drones: the same setpoints, tick for tick.
    replay_reproduces(dir.path(), &rec);
}

/// The UDP peers of the real world (issue 30): a firmware that never answers a null, a
/// CrazySim plugin that relays a client only after its `0xF3`, and a host firmware whose
/// full receive queue loses the first request of every kind (protocol version, firmware
/// version, TOC info and items, memory, log reset, create and start, params, high-level
/// commands, arming), on a release without the supervisor port: the fleet flies all the
/// same, each link retransmitting what went unanswered.
#[test]
#[ignore = "real time, about a minute: CI's ignored step"]
fn fly_over_udp_survives_silent_nulls_a_lost_request_at_each_step_and_crazysims_handshake() {
    let dir = tempfile::tempdir().unwrap();
    let faults = ["--silent-nulls", "--crazysim-handshake", "--lose-first", "all", "--firmware", "2025.02"];
    let served = serve_with(dir.path(), &default_fleet(), &faults);
    let fleet = fly_fleet(dir.path(), &served);
    let (status, log) = fly(dir.path(), &fleet, &["--no-record"]).wait(Duration::from_secs(180));
    assert_eq!(status.code(), Some(0), "{log}");
    for d in 1..=6 {
        let connected = format!("cf{d}: connected: firmware 2025.02 (protocol 9)");
        assert!(log.contains(&connected), "{connected}\n{log}");
    }
    every_drone_home(&summary(&dir.path().join("summary.json")));
}

#[test]
#[ignore = "real time: CI's ignored step"]
fn ctrl_c_on_fly_over_udp_lands_everyone_and_exits_130() {
    ctrl_c_lands_everyone(&default_fleet());
    ctrl_c_lands_everyone(&onboard_fleet());
}

fn ctrl_c_lands_everyone(text: &str) {
    let dir = tempfile::tempdir().unwrap();
    let served = serve_text(dir.path(), text);
    let fleet = fleet_at(dir.path(), &served, text);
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
#[ignore = "real time: CI's ignored step"]
fn killing_the_serving_process_mid_flight_is_reported_as_lost_links() {
    killing_the_server_loses_every_link(&default_fleet());
    killing_the_server_loses_every_link(&onboard_fleet());
}

fn killing_the_server_loses_every_link(text: &str) {
    let dir = tempfile::tempdir().unwrap();
    let served = serve_text(dir.path(), text);
    let fleet = fleet_at(dir.path(), &served, text);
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

#[test]
#[ignore = "real time, about a minute: CI's ignored step"]
fn fly_over_udp_positioned_on_board_flies_with_no_motive_at_all() {
    let dir = tempfile::tempdir().unwrap();
    let served = serve_text(dir.path(), &onboard_fleet());
    assert!(served.motive.is_none(), "a fleet positioned on board is served without a Motive");
    let fleet = fleet_at(dir.path(), &served, &onboard_fleet());
    let (rec, log) = checked_recorded_flight(dir.path(), &fleet);
    assert!(!log.contains("motion capture"), "no NatNet client ran: {log}");
    let s = summary(&dir.path().join("summary.json"));
    every_drone_home(&s);
    // No NatNet datagram was recorded; the drones' own poses are on /mocap/poses, each drone's
    // from start to goal.
    assert_eq!(s["recorded"]["datagrams"], 0, "{s:#}");
    let bytes = std::fs::read(&rec).unwrap();
    let poses: Vec<serde_json::Value> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == rpf_record::POSES_TOPIC)
        .map(|m| serde_json::from_slice(&m.data).unwrap())
        .collect();
    for name in ["cf1", "cf2", "cf3", "cf4", "cf5", "cf6"] {
        let mine = poses.iter().filter(|p| p["bodies"][0]["name"] == name).count();
        assert!(mine > 500, "{name}: {mine} pose samples recorded");
    }
    // Its replay plays the drones' recorded poses and reports: the same flight.
    replay_reproduces(dir.path(), &rec);
}
