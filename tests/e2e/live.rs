//! The live view as a Foxglove client sees it: `rpf sim --live 127.0.0.1:0`, a WebSocket
//! client speaking the Foxglove protocol (the example's, `examples/live_client/client.rs`,
//! written from the protocol's spec, not the SDK's client), goals and services, the
//! recording of a steered flight, and the example's sequence.

use std::collections::BTreeSet;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use foxglove::messages::SceneUpdate;
use prost::Message as _;
use serde_json::{Value, json};

#[path = "../../examples/live_client/client.rs"]
mod client;
use client::Client;

/// A running `rpf sim`, killed if the test fails first.
struct Sim {
    child: Child,
    lines: std::sync::mpsc::Receiver<String>,
    addr: String,
}

impl Sim {
    fn start(cwd: &Path, args: &[&str]) -> Sim {
        let mut child = Command::new(env!("CARGO_BIN_EXE_rpf"))
            .current_dir(cwd)
            .args(["sim", "--quiet", "--live", "127.0.0.1:0"])
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("rpf sim starts");
        let (lines, addr) = crate::live::stdout_lines_and_address(&mut child);
        Sim { child, lines, addr }
    }

    /// Waits for the exit; its code and what it printed.
    fn wait(mut self) -> (Option<i32>, String) {
        let deadline = Instant::now() + Duration::from_secs(120);
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                let out: Vec<String> = self.lines.try_iter().collect();
                return (status.code(), out.join("\n"));
            }
            assert!(Instant::now() < deadline, "rpf sim did not end");
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

impl Drop for Sim {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

const ENABLED: [&str; 6] = ["cf1", "cf2", "cf3", "cf4", "cf5", "cf6"];

fn default_fleet(dir: &Path) -> String {
    let fleet = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/fleet.toml")).unwrap();
    let path = dir.join("fleet.toml");
    std::fs::write(&path, fleet).unwrap();
    path.to_str().unwrap().to_owned()
}

fn summary(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn a_client_sees_the_fleet_sends_a_drone_elsewhere_and_the_steered_flight_replays() {
    let dir = tempfile::tempdir().unwrap();
    let fleet = default_fleet(dir.path());
    let sim = Sim::start(dir.path(), &[&fleet, "--record", "steered.mcap", "--summary", "summary.json"]);
    let mut c = Client::connect(&sim.addr).unwrap();
    c.subscribe(&["/scene", "/mocap/tf", "/station/drones"]).unwrap();

    // Every enabled drone is in the scene, none other, and each has a transform.
    let whole = |c: &Client| {
        let ids: BTreeSet<String> = c
            .scene
            .iter()
            .flat_map(|s| &s.entities)
            .map(|e| e.id.clone())
            .filter(|id| id.starts_with("drone/"))
            .collect();
        let want: BTreeSet<String> = ENABLED.iter().map(|d| format!("drone/{d}")).collect();
        ids == want && ENABLED.iter().all(|d| c.transformed.contains(*d))
    };
    assert!(c.until(Duration::from_secs(60), whole), "scene {:?}, transforms {:?}", c.scene, c.transformed);
    assert!(c.scene.as_ref().unwrap().entities.iter().any(|e| e.id == "arena" && !e.cylinders.is_empty()));

    // cf1 takes off; a goal outside the geofence is refused with the reason, and a goal
    // elsewhere in the arena is taken.
    assert!(c.until(Duration::from_secs(60), |c| c.phase("cf1").as_deref() == Some("flying")), "cf1 flies");
    c.publish(1, "/goal", json!({"drone": "cf1", "x": 3.0, "y": 0.0})).unwrap();
    assert!(c.until(Duration::from_secs(10), |c| !c.statuses.is_empty()), "the refusal is answered");
    assert!(c.statuses[0].contains("outside the geofence"), "{:?}", c.statuses);
    let taken = c.call("goal", json!({"drone": "cf1", "x": 1.2, "y": 0.8})).expect("the goal is taken");
    assert_eq!(taken["accepted"], true, "{taken}");
    let refused = c.call("land", json!({"drone": "cf9"})).unwrap_err();
    assert!(refused.contains("no drone named \"cf9\""), "{refused}");

    // It flies there and the fleet lands.
    let (code, out) = sim.wait();
    assert_eq!(code, Some(0), "{out}");
    let s: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap()).unwrap();
    let cf1 = s["drones"].as_array().unwrap().iter().find(|d| d["name"] == "cf1").unwrap();
    let at = cf1["final_position"].as_array().unwrap();
    let (x, y) = (at[0].as_f64().unwrap(), at[1].as_f64().unwrap());
    assert!((x - 1.2).hypot(y - 0.8) < 0.15, "cf1 landed at ({x}, {y}): {s:#}");
    assert_eq!((cf1["arrived"].as_bool(), cf1["landed"].as_bool()), (Some(true), Some(true)), "{s:#}");
    assert_eq!(s["landed"].as_u64(), Some(6), "{s:#}");

    // The recording: its /scene is Foxglove's SceneUpdate with the SDK's published schema,
    // its commands replay to the same setpoints.
    let recording = dir.path().join("steered.mcap");
    let bytes = std::fs::read(&recording).unwrap();
    let published = <SceneUpdate as foxglove::Encode>::get_schema().unwrap();
    let mut scenes = 0;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        if m.channel.topic == "/scene" {
            let schema = m.channel.schema.as_ref().expect("/scene has a schema");
            assert_eq!(
                (schema.name.as_str(), schema.encoding.as_str()),
                ("foxglove.SceneUpdate", "protobuf")
            );
            assert_eq!(schema.data.as_ref(), published.data.as_ref(), "the SDK's schema");
            assert_eq!(m.channel.message_encoding, "protobuf");
            let scene = SceneUpdate::decode(m.data.as_ref()).unwrap();
            assert!(scene.entities.iter().any(|e| e.id == "drone/cf1"));
            scenes += 1;
        }
    }
    // Two a second in a recording (live/src/scene.rs, RECORDED_HZ), each whole.
    assert!(scenes > 10, "{scenes} scene updates recorded");
    let o = crate::rpf(
        dir.path(),
        &["replay", recording.to_str().unwrap(), "--quiet", "--speed", "4", "--no-record", "--no-live"],
    );
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("largest difference 0.0000 m"), "{out}\n{}", crate::stderr(&o));
    let cf1_replayed = out.lines().find(|l| l.trim_start().starts_with("cf1")).unwrap();
    assert!(cf1_replayed.contains("arrived"), "the replay flies the steered goal too: {out}");
}

#[test]
fn land_all_from_a_client_lands_everyone_as_ctrl_c_does() {
    let dir = tempfile::tempdir().unwrap();
    let fleet = default_fleet(dir.path());
    let sim = Sim::start(dir.path(), &[&fleet, "--no-record", "--summary", "summary.json"]);
    let mut c = Client::connect(&sim.addr).unwrap();
    c.subscribe(&["/station/drones"]).unwrap();
    let flying = |c: &Client| ENABLED.iter().all(|d| c.phase(d).as_deref() == Some("flying"));
    assert!(c.until(Duration::from_secs(60), flying), "the fleet flies: {:?}", c.rows);
    let held = c.call("hold_all", json!({})).expect("hold_all is taken");
    assert_eq!(held["message"], "operator: hold all");
    assert!(c.call("hold_all", json!({})).unwrap_err().contains("already holding"));
    assert!(c.call("resume_all", json!({})).is_ok());
    assert!(c.call("land_all", json!({"now": true})).unwrap_err().contains("no arguments"));
    assert!(c.call("land_all", json!({})).is_ok());
    let (code, out) = sim.wait();
    assert_eq!(code, Some(130), "{out}");
    let s: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["landed"].as_u64(), Some(6), "{s:#}");
}

#[test]
fn the_example_client_flies_its_formation_change_and_the_fleet_lands_there() {
    let dir = tempfile::tempdir().unwrap();
    let fleet = default_fleet(dir.path());
    let sim = Sim::start(dir.path(), &[&fleet, "--no-record", "--summary", "summary.json"]);
    let mut c = Client::connect(&sim.addr).unwrap();
    let answers = client::shrink_formation(&mut c, Duration::from_secs(60)).unwrap();
    assert_eq!(answers.len(), 8, "hold, six goals, resume: {answers:#?}");
    assert!(answers.iter().all(|a| !a.contains("refused")), "{answers:#?}");
    let (code, out) = sim.wait();
    assert_eq!(code, Some(0), "{out}");
    // Each landed halfway from its file goal to the centre.
    let s = summary(dir.path());
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/fleet.toml")).unwrap();
    let fleet: toml::Value = toml::from_str(&text).unwrap();
    for d in fleet["drone"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|d| d.get("enabled").and_then(toml::Value::as_bool) != Some(false))
    {
        let name = d["name"].as_str().unwrap();
        let goal: Vec<f64> = d["goal"].as_array().unwrap().iter().map(|v| v.as_float().unwrap()).collect();
        let flown = s["drones"].as_array().unwrap().iter().find(|x| x["name"] == name).unwrap();
        let at = flown["final_position"].as_array().unwrap();
        let (x, y) = (at[0].as_f64().unwrap(), at[1].as_f64().unwrap());
        assert!((x - goal[0] / 2.0).hypot(y - goal[1] / 2.0) < 0.15, "{name} landed at ({x}, {y}): {s:#}");
    }
    assert_eq!(s["landed"].as_u64(), Some(6), "{s:#}");
}

#[test]
fn a_busy_port_is_a_warning_and_the_fleet_flies_without_the_view() {
    let dir = tempfile::tempdir().unwrap();
    let fleet = default_fleet(dir.path());
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap().to_string();
    let o =
        crate::rpf(dir.path(), &["sim", &fleet, "--quiet", "--speed", "4", "--no-record", "--live", &addr]);
    let err = crate::stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(err.contains(&format!("warning: cannot serve the live view on {addr}")), "{err}");
    assert!(err.contains("flying without the live view"), "{err}");
    assert!(!String::from_utf8_lossy(&o.stdout).contains("live view: ws://"));
}

/// A running `rpf sim --live`'s standard output, line by line, and the live view's address
/// from its first line.
pub(crate) fn stdout_lines_and_address(
    child: &mut std::process::Child,
) -> (std::sync::mpsc::Receiver<String>, String) {
    let stdout = child.stdout.take().unwrap();
    let (tx, lines) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                return;
            }
        }
    });
    let first = lines.recv_timeout(Duration::from_secs(30)).expect("rpf sim prints the live view's address");
    let addr =
        first.strip_prefix("live view: ").unwrap_or_else(|| panic!("not the address: {first}")).to_owned();
    (lines, addr)
}
