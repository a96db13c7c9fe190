//! The station end to end: `rpf sim` flies the default fleet, its recording replays with
//! the same setpoints, SIGINT lands everything, and each injected fault triggers its
//! failsafe (docs/failsafes.md).

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use serde_json::Value;

use crate::stderr;

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

/// A running `rpf`, killed if the test ends first; its log lines (stderr) stream in.
pub(crate) struct Running {
    child: Child,
    lines: mpsc::Receiver<String>,
    seen: Vec<String>,
}

impl Running {
    pub(crate) fn start(cwd: &Path, args: &[&str]) -> Self {
        let mut child = Command::new(env!("CARGO_BIN_EXE_rpf"))
            .current_dir(cwd)
            .args(args)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("rpf starts");
        let stderr = child.stderr.take().unwrap();
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    return;
                }
            }
        });
        Running { child, lines, seen: Vec::new() }
    }

    /// Waits (at most `within`) for a log line containing `text`.
    pub(crate) fn wait_for(&mut self, text: &str, within: Duration) {
        let deadline = Instant::now() + within;
        while Instant::now() < deadline {
            if let Ok(line) = self.lines.recv_timeout(Duration::from_millis(100)) {
                let found = line.contains(text);
                self.seen.push(line);
                if found {
                    return;
                }
            }
        }
        panic!("no log line with {text:?} within {within:?}:\n{}", self.seen.join("\n"));
    }

    pub(crate) fn signal(&self, name: &str) {
        let ok = Command::new("kill").args([name, &self.child.id().to_string()]).status().unwrap();
        assert!(ok.success());
    }

    /// Waits (at most `within`) for the exit; returns its status and every log line.
    pub(crate) fn wait(mut self, within: Duration) -> (ExitStatus, String) {
        let deadline = Instant::now() + within;
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                // The reader thread ends at EOF.
                while let Ok(line) = self.lines.recv_timeout(Duration::from_millis(500)) {
                    self.seen.push(line);
                }
                return (status, self.seen.join("\n"));
            }
            while let Ok(line) = self.lines.try_recv() {
                self.seen.push(line);
            }
            assert!(
                Instant::now() < deadline,
                "rpf did not exit within {within:?}:\n{}",
                self.seen.join("\n")
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

pub(crate) fn summary(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

/// The default fleet's six enabled drones all arrived and landed, and none collided.
pub(crate) fn every_drone_home(s: &Value) {
    assert_eq!(s["arrived"], 6, "{s:#}");
    assert_eq!(s["landed"], 6, "{s:#}");
    assert_eq!(s["collisions"], 0, "{s:#}");
}

pub(crate) fn drone<'a>(s: &'a Value, name: &str) -> &'a Value {
    s["drones"].as_array().unwrap().iter().find(|d| d["name"] == name).unwrap()
}

/// `rpf sim` with `extra` arguments on the default fleet, in `dir`, bounded in time.
fn sim(dir: &Path, extra: &[&str]) -> Running {
    sim_of(dir, &repo("fleet.toml"), extra)
}

/// `rpf sim` with `extra` arguments on `fleet`, in `dir`, its summary in `dir/summary.json`,
/// bounded in time. At `--speed max` unless `extra` names a speed: the dry run is on
/// simulated time, so every speed flies the same flight (tests/e2e/determinism.rs), and a
/// test that needs the wall clock (a signal mid-flight, a stalled loop) asks for `1`.
pub(crate) fn sim_of(dir: &Path, fleet: &Path, extra: &[&str]) -> Running {
    let summary = dir.join("summary.json");
    let mut args = vec!["sim", fleet.to_str().unwrap(), "--summary", summary.to_str().unwrap()];
    args.extend_from_slice(&["--time-limit", "60"]);
    if !extra.contains(&"--speed") {
        args.extend_from_slice(&["--speed", "max"]);
    }
    args.extend_from_slice(extra);
    Running::start(dir, &args)
}

#[test]
fn sim_flies_the_default_fleet_and_replaying_its_recording_reproduces_its_setpoints() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("flight.mcap");
    let run = sim(dir.path(), &["--record", rec.to_str().unwrap()]);
    let (status, log) = run.wait(Duration::from_secs(120));
    assert_eq!(status.code(), Some(0), "{log}");
    let s = summary(&dir.path().join("summary.json"));
    assert_eq!(s["arrived"], 6, "{s:#}");
    assert_eq!(s["landed"], 6);
    assert_eq!(s["collisions"], 0);
    assert!(s["min_separation_m"].as_f64().unwrap() >= 0.2, "{s:#}");
    assert!(drone(&s, "cf7")["enabled"] == false);
    assert!(rec.is_file() && dir.path().join("flight.svg").is_file());

    // The recording drives the station again: the same setpoints, tick for tick.
    replay_reproduces(dir.path(), &rec);
}

/// Replays the recording `rec` (from `dir`) and requires every recorded setpoint back,
/// tick for tick: none only recorded or only replayed, the largest difference 0.0000 m.
pub(crate) fn replay_reproduces(dir: &Path, rec: &Path) {
    // In simulated time every speed replays the same flight: two of them.
    for speed in ["max", "20"] {
        let replay = dir.join("replay.json");
        let o = Command::new(env!("CARGO_BIN_EXE_rpf"))
            .current_dir(dir)
            .args(["replay", rec.to_str().unwrap(), "--no-record", "--no-live", "--quiet", "--speed", speed])
            .args(["--max-difference", "1e-6", "--summary", replay.to_str().unwrap()])
            .output()
            .unwrap();
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success(), "--speed {speed}: {out}\n{}", stderr(&o));
        let line = out.lines().find(|l| l.starts_with("setpoints:")).unwrap_or_else(|| panic!("{out}"));
        assert!(line.contains("largest difference 0.0000 m"), "--speed {speed}: {line}");
        assert!(line.contains("0 only recorded, 0 only replayed"), "--speed {speed}: {line}");
        // A recording of the drones' reports replays the flight's events too.
        let events = out.lines().find(|l| l.starts_with("events:")).unwrap_or_else(|| panic!("{out}"));
        assert!(events.contains("all the same"), "--speed {speed}: {events}");
    }
}

#[test]
fn sigint_lands_every_drone_and_exits_130() {
    let dir = tempfile::tempdir().unwrap();
    let mut run = sim(dir.path(), &["--no-record", "--speed", "1"]);
    run.wait_for("cf1: flying", Duration::from_secs(60));
    run.signal("-INT");
    run.wait_for("stop: landing every drone", Duration::from_secs(10));
    let (status, log) = run.wait(Duration::from_secs(60));
    assert_eq!(status.code(), Some(130), "{log}");
    let s = summary(&dir.path().join("summary.json"));
    assert_eq!(s["landed"], 6, "{s:#}");
    assert_eq!(s["arrived"], 0, "stopped in flight: {s:#}");
}

#[test]
fn a_second_sigint_is_an_emergency_stop() {
    let dir = tempfile::tempdir().unwrap();
    let mut run = sim(dir.path(), &["--no-record", "--speed", "1"]);
    run.wait_for("cf1: flying", Duration::from_secs(60));
    run.signal("-INT");
    run.wait_for("stop: landing every drone", Duration::from_secs(10));
    run.signal("-INT");
    let (status, log) = run.wait(Duration::from_secs(30));
    assert_eq!(status.code(), Some(1), "{log}");
    assert!(log.contains("emergency stop"), "{log}");
}

#[test]
fn an_occluded_drone_holds_then_lands_and_the_others_fly_on() {
    let dir = tempfile::tempdir().unwrap();
    // At 8 s cf2 is flying even on a loaded machine (it flies from about 2.3 s).
    let mut run = sim(dir.path(), &["--no-record", "--occlude", "cf2:8-30"]);
    run.wait_for("cf2 holds: pose stale", Duration::from_secs(60));
    run.wait_for("cf2 lands: pose lost", Duration::from_secs(10));
    let (status, log) = run.wait(Duration::from_secs(90));
    assert_eq!(status.code(), Some(1), "{log}");
    let s = summary(&dir.path().join("summary.json"));
    assert_eq!(drone(&s, "cf2")["arrived"], false, "{s:#}");
    assert_eq!(drone(&s, "cf2")["landed"], true, "{s:#}");
    // The others plan around where Motive last saw cf2 and all come down safely (whether
    // each reaches its goal past that obstacle is the planner's business, not this test's).
    assert_eq!(s["landed"], 6, "{s:#}");
    assert_eq!(s["collisions"], 0, "{s:#}");
}

#[test]
fn a_killed_link_is_reported_and_the_others_land() {
    let dir = tempfile::tempdir().unwrap();
    let mut run = sim(dir.path(), &["--no-record", "--kill-link", "cf3:5"]);
    run.wait_for("cf3: link lost", Duration::from_secs(60));
    let (status, log) = run.wait(Duration::from_secs(90));
    assert_eq!(status.code(), Some(1), "{log}");
    let s = summary(&dir.path().join("summary.json"));
    assert!(drone(&s, "cf3")["outcome"].as_str().unwrap().contains("link lost"), "{s:#}");
    assert_eq!(s["landed"], 5, "{s:#}");
    // Without setpoints the firmware's watchdog levels cf3 out, then cuts its motors after
    // 2 s: Motive last sees it on the floor (the row "the station process dies").
    let z = drone(&s, "cf3")["final_position"][2].as_f64().unwrap();
    assert!(z < 0.1, "cf3 is still {z} m up: {s:#}");
}

#[test]
fn a_panicking_drone_task_is_reported_as_a_lost_link_and_the_others_land() {
    let dir = tempfile::tempdir().unwrap();
    // At 6 s cf2 is flying even on a loaded machine; its task panics then.
    let mut run = sim(dir.path(), &["--no-record", "--panic-task", "cf2:6"]);
    run.wait_for("cf2: drone task panicked: injected fault", Duration::from_secs(60));
    run.wait_for("cf2: link lost", Duration::from_secs(10));
    let (status, log) = run.wait(Duration::from_secs(90));
    assert_eq!(status.code(), Some(1), "{log}");
    // The station's own event too (live status and recording), not only the error line.
    assert!(log.contains("cf2: drone task panicked (injected fault"), "{log}");
    let s = summary(&dir.path().join("summary.json"));
    assert!(drone(&s, "cf2")["outcome"].as_str().unwrap().contains("link lost"), "{s:#}");
    assert_eq!(drone(&s, "cf2")["arrived"], false, "{s:#}");
    // The others fly on around where Motive last saw cf2, and land.
    assert_eq!(s["landed"], 5, "{s:#}");
    for other in ["cf1", "cf3", "cf4", "cf5", "cf6"] {
        assert_eq!(drone(&s, other)["landed"], true, "{other}: {s:#}");
    }
    assert_eq!(s["collisions"], 0, "{s:#}");
    // Its link went with the task: the firmware's watchdog brought cf2 down, as for a cut
    // link (the row "the station process dies").
    let z = drone(&s, "cf2")["final_position"][2].as_f64().unwrap();
    assert!(z < 0.1, "cf2 is still {z} m up: {s:#}");
}

/// A fleet of many legs flies every leg together and lands; the summary lists each leg
/// with its arrival, and the log each departure.
#[test]
fn a_fleet_with_three_legs_each_flies_every_leg_and_the_summary_lists_them() {
    let dir = tempfile::tempdir().unwrap();
    // Swap, swap back, swap again, together, holding a second at each goal.
    let fleet = super::default_fleet_with_legs(dir.path(), "legs.toml", |goal, start| {
        format!("goals = [{goal}, {start}, {goal}]\nhold_s = 1.0\n")
    });
    let summary_path = dir.path().join("summary.json");
    let args = [
        "sim",
        fleet.to_str().unwrap(),
        "--no-record",
        "--summary",
        summary_path.to_str().unwrap(),
        "--speed",
        "4",
        "--time-limit",
        "150",
    ];
    let (status, log) = Running::start(dir.path(), &args).wait(Duration::from_secs(150));
    assert_eq!(status.code(), Some(0), "{log}");
    let s = summary(&summary_path);
    assert_eq!(s["arrived"], 6, "{s:#}");
    assert_eq!(s["landed"], 6, "{s:#}");
    assert_eq!(s["collisions"], 0, "{s:#}");
    for d in ["cf1", "cf2", "cf3", "cf4", "cf5", "cf6"] {
        let legs = drone(&s, d)["legs"].as_array().unwrap_or_else(|| panic!("{d}: no legs: {s:#}"));
        assert_eq!(legs.len(), 3, "{d}: {s:#}");
        let times: Vec<f64> = legs.iter().map(|l| l["arrived_s"].as_f64().expect("arrived")).collect();
        assert!(times.windows(2).all(|w| w[0] < w[1]), "{d}: {times:?}");
        assert!(legs.iter().all(|l| l["flying_distance_m"].as_f64().unwrap() > 1.0), "{d}: {s:#}");
        for leg in [2, 3] {
            assert!(log.contains(&format!("{d}: leg {leg} of 3, to (")), "{d} leg {leg}: {log}");
        }
    }
    // Together: nobody left for leg 2 before the last drone arrived at leg 1 and held 1 s.
    let last_first = ["cf1", "cf2", "cf3", "cf4", "cf5", "cf6"]
        .iter()
        .map(|d| drone(&s, d)["legs"][0]["arrived_s"].as_f64().unwrap())
        .fold(0.0, f64::max);
    let first_second = ["cf1", "cf2", "cf3", "cf4", "cf5", "cf6"]
        .iter()
        .map(|d| drone(&s, d)["legs"][1]["arrived_s"].as_f64().unwrap())
        .fold(f64::INFINITY, f64::min);
    assert!(first_second > last_first + 1.0, "{last_first} {first_second}");
}

/// Each pre-flight gate refuses its injected failure before arming, with the reason, and
/// the drone that passes them flies (docs/failsafes.md, "pre-flight gates").
#[test]
fn each_preflight_gate_refuses_its_injected_failure_and_the_others_fly() {
    let dir = tempfile::tempdir().unwrap();
    let faults = [
        "--no-poses",
        "cf1",
        "--estimate-bias",
        "cf2:0.5,0",
        "--battery-charge",
        "cf3:0.3",
        "--tumbled",
        "cf4",
        "--locked",
        "cf5",
    ];
    let mut args = vec!["--no-record"];
    args.extend_from_slice(&faults);
    let run = sim(dir.path(), &args);
    let (status, log) = run.wait(Duration::from_secs(120));
    // Refusals: the flight did not do what it was asked, exit 1 (docs/station.md).
    assert_eq!(status.code(), Some(1), "{log}");
    let s = summary(&dir.path().join("summary.json"));
    let outcome = |d: &str| drone(&s, d)["outcome"].as_str().unwrap_or_default().to_owned();
    for (d, why) in [
        ("cf1", "refused: estimator did not converge"),
        ("cf2", "refused: its estimate is 0.50 m from Motive's pose"),
        ("cf3", "below battery_takeoff_v"),
        ("cf4", "refused: supervisor: tumbled"),
        ("cf5", "refused: supervisor: locked"),
    ] {
        assert!(outcome(d).contains(why), "{d}: {} ({why}): {s:#}", outcome(d));
        assert!(log.contains(&format!("{d}: refused: ")), "{d} logged: {log}");
        for phase in ["arming", "ready", "taking off"] {
            assert!(!log.contains(&format!("{d}: {phase}")), "{d} reached {phase}: {log}");
        }
        assert_eq!(drone(&s, d)["landed"], false, "{s:#}");
    }
    assert!(outcome("cf3").starts_with("refused: battery 3."), "{s:#}");
    // cf6 passes, logs what the gates read, and flies.
    assert!(log.contains("cf6: pre-flight checks passed: battery 4."), "{log}");
    assert_eq!(drone(&s, "cf6")["landed"], true, "{s:#}");
    assert!(drone(&s, "cf6")["flying_distance_m"].as_f64().unwrap() > 1.0, "{s:#}");
    assert_eq!(s["collisions"], 0, "{s:#}");
}

#[test]
fn a_drone_whose_telemetry_cannot_start_is_never_armed_and_the_others_fly() {
    let dir = tempfile::tempdir().unwrap();
    let mut run = sim(dir.path(), &["--no-record", "--no-telemetry", "cf2"]);
    run.wait_for("cf2: refused: telemetry did not start", Duration::from_secs(60));
    let (status, log) = run.wait(Duration::from_secs(90));
    // A refusal: the flight did not do what it was asked, exit 1 (docs/station.md).
    assert_eq!(status.code(), Some(1), "{log}");
    assert!(log.contains("telemetry did not start (no battery readings"), "{log}");
    for phase in ["cf2: arming", "cf2: ready", "cf2: taking off"] {
        assert!(!log.contains(phase), "{phase}: {log}");
    }
    let s = summary(&dir.path().join("summary.json"));
    assert_eq!(drone(&s, "cf2")["outcome"], "refused: telemetry did not start", "{s:#}");
    assert_eq!(drone(&s, "cf2")["landed"], false, "{s:#}");
    // The others fly. cf5's goal is cf2's pad, where cf2 stays on the ground as a
    // neighbour to avoid: cf5 flies towards it and lands short once it comes no closer
    // (docs/failsafes.md, "No progress").
    assert_eq!(s["landed"], 5, "{s:#}");
    for other in ["cf1", "cf3", "cf4", "cf6"] {
        assert_eq!(drone(&s, other)["arrived"], true, "{other}: {s:#}");
    }
    assert!(drone(&s, "cf5")["flying_distance_m"].as_f64().unwrap() > 1.0, "{s:#}");
    assert_eq!(s["collisions"], 0, "{s:#}");
    let z = drone(&s, "cf2")["final_position"][2].as_f64().unwrap();
    assert!(z < 0.1, "cf2 is {z} m up: {s:#}");
}

#[test]
fn a_critical_battery_lands_its_drone() {
    let dir = tempfile::tempdir().unwrap();
    let mut run = sim(dir.path(), &["--no-record", "--battery-life", "cf4:6"]);
    run.wait_for("cf4 lands: battery critical", Duration::from_secs(60));
    let (status, log) = run.wait(Duration::from_secs(90));
    assert_eq!(status.code(), Some(1), "{log}");
    assert!(log.contains("cf4 battery low"), "{log}");
    let s = summary(&dir.path().join("summary.json"));
    assert_eq!(drone(&s, "cf4")["landed"], true, "{s:#}");
    assert_eq!(drone(&s, "cf4")["arrived"], false, "{s:#}");
}

/// The default fleet with `from` replaced by `to`, written into `dir` with its policy path
/// made absolute.
fn edited_fleet(dir: &Path, from: &str, to: &str) -> PathBuf {
    let text = std::fs::read_to_string(repo("fleet.toml")).unwrap();
    assert!(text.contains(from), "fleet.toml has no {from:?}");
    let policy = repo("models/rpf.onnx");
    let text = text
        .replacen(from, to, 1)
        .replace("policy = \"models/rpf.onnx\"", &format!("policy = {:?}", policy.to_str().unwrap()));
    let path = dir.join("fleet.toml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn a_gust_towards_the_net_lands_the_drone_at_the_geofence() {
    let dir = tempfile::tempdir().unwrap();
    // cf1 leaves (1.4, 0) westwards at about 2.3 s; at 4 s, a metre or less on, a gust
    // throws it 1.2 m east, past the geofence at x = 1.7 (the arena's 2 m less the 0.3 m
    // margin). On a loaded machine it may still be climbing at 4 s: it lands all the same.
    let mut run = sim(dir.path(), &["--no-record", "--gust", "cf1:4:1.2,0"]);
    run.wait_for("cf1 lands: geofence", Duration::from_secs(60));
    let (status, log) = run.wait(Duration::from_secs(90));
    assert_eq!(status.code(), Some(1), "{log}");
    let s = summary(&dir.path().join("summary.json"));
    assert_eq!(drone(&s, "cf1")["landed"], true, "{s:#}");
    assert_eq!(drone(&s, "cf1")["arrived"], false, "{s:#}");
}

#[test]
fn drones_closer_than_min_separation_hold_then_land() {
    let dir = tempfile::tempdir().unwrap();
    // The planner keeps about a metre between these drones; a 1.3 m min_separation trips.
    let fleet = edited_fleet(dir.path(), "min_separation = 0.2", "min_separation = 1.3");
    let summary_path = dir.path().join("summary.json");
    let mut run = Running::start(
        dir.path(),
        &["sim", fleet.to_str().unwrap(), "--no-record", "--time-limit", "60", "--speed", "max"]
            .into_iter()
            .chain(["--summary", summary_path.to_str().unwrap()])
            .collect::<Vec<_>>(),
    );
    run.wait_for("below min_separation", Duration::from_secs(60));
    run.wait_for("held for separation too long: landing it", Duration::from_secs(10));
    let (status, log) = run.wait(Duration::from_secs(90));
    assert_eq!(status.code(), Some(1), "{log}");
    let s = summary(&summary_path);
    assert_eq!(s["collisions"], 0, "{s:#}");
    assert_eq!(s["landed"], 6, "{s:#}");
}

#[test]
fn fly_without_a_crazyradio_fails_before_anything_takes_off() {
    let dir = tempfile::tempdir().unwrap();
    let fleet = edited_fleet(
        dir.path(),
        "server = \"192.168.1.10\"          # the Motive PC\nlocal_interface = \"192.168.1.20\"",
        "server = \"127.0.0.1\"\nlocal_interface = \"127.0.0.1\"",
    );
    let o = Command::new(env!("CARGO_BIN_EXE_rpf"))
        .current_dir(dir.path())
        .args(["fly", fleet.to_str().unwrap(), "--no-record"])
        .output()
        .unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("Crazyradio") && err.contains("1915:7777"), "{err}");
}

#[test]
fn sim_bench_reports_the_datagram_to_crtp_latency() {
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_rpf"))
        .current_dir(dir.path())
        .args(["sim", repo("fleet.toml").to_str().unwrap(), "--bench", "--bench-drones", "3"])
        .args(["--bench-seconds", "2"])
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out}\n{}", stderr(&o));
    let line =
        out.lines().find(|l| l.starts_with("datagram → CRTP, 3 drones")).unwrap_or_else(|| panic!("{out}"));
    let number = |key: &str| -> f64 {
        let rest = &line[line.find(key).unwrap() + key.len()..];
        rest.split_whitespace().next().unwrap().parse().unwrap()
    };
    let (p50, p99) = (number("p50 "), number("p99 "));
    assert!(p50 > 0.0 && p50 <= p99, "{line}");
    let poses: f64 = line.split(" over ").nth(1).unwrap().split_whitespace().next().unwrap().parse().unwrap();
    assert!(poses > 3.0 * 30.0, "3 drones for 2 s at 60 Hz send more poses than that: {line}");
}

#[test]
fn a_natnet_capture_drives_the_station() {
    // Motive 2.1 traffic (Y-up) of one still rigid body "RaceQuad", 1.45 m up at
    // (0.174, 0.734) in Z-up: the station matches it to its drone and sees it on its start.
    let dir = tempfile::tempdir().unwrap();
    let fleet = dir.path().join("bench.toml");
    std::fs::write(
        &fleet,
        r#"[mocap]
server = "127.0.0.1"
up_axis = "y"
[[radio]]
dongle = 0
channel = 80
pose_broadcast = false
[arena]
min = [-2.0, -2.0]
max = [2.0, 2.0]
ceiling = 2.5
[planner]
method = "apf"
[[drone]]
name = "cf1"
uri = "radio://0/80/2M/E7E7E7E701"
rigid_body = "RaceQuad"
start = [0.17, 0.73]
goal = [1.0, 0.73]
"#,
    )
    .unwrap();
    let capture = repo("mocap/tests/fixtures/natnet-motive21/raw/traffic.pcapng");
    let mut run = Running::start(
        dir.path(),
        &["replay", capture.to_str().unwrap(), "--fleet", fleet.to_str().unwrap(), "--no-record"],
    );
    run.wait_for("cf1: arming", Duration::from_secs(30));
    let (status, log) = run.wait(Duration::from_secs(60));
    // The capture ends 4.3 s in, long before a flight could: everything lands, exit 1.
    assert_eq!(status.code(), Some(1), "{log}");
    assert!(log.contains("end of the recording"), "{log}");
}

#[test]
fn a_sped_up_dry_run_flies_and_replays_at_its_speed() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("fast.mcap");
    let started = Instant::now();
    let run = sim(dir.path(), &["--record", rec.to_str().unwrap(), "--speed", "4", "--quiet"]);
    let (status, log) = run.wait(Duration::from_secs(60));
    assert_eq!(status.code(), Some(0), "{log}");
    let s = summary(&dir.path().join("summary.json"));
    assert_eq!((s["arrived"].clone(), s["landed"].clone()), (6.into(), 6.into()), "{s:#}");
    let flown = s["duration_s"].as_f64().unwrap();
    // About 20 s of simulated flight; wall time is far less (bounded loosely for CI).
    assert!(flown > 10.0 && started.elapsed().as_secs_f64() < flown, "{flown} s in {:?}", started.elapsed());
    let o = Command::new(env!("CARGO_BIN_EXE_rpf"))
        .current_dir(dir.path())
        .args(["replay", rec.to_str().unwrap(), "--no-record", "--quiet", "--speed", "4"])
        .args(["--max-difference", "1e-6"])
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out}\n{}", stderr(&o));
    assert!(
        out.contains("largest difference 0.0000 m") && out.contains("0 only recorded, 0 only replayed"),
        "{out}"
    );
}

/// The fastest a dry run goes: simulated time, as fast as the machine computes it.
const LARGEST_SPEED: &str = "max";

#[test]
fn a_dry_run_at_the_largest_speed_is_the_real_time_flight_sooner_over() {
    let dir = tempfile::tempdir().unwrap();
    let run = sim(dir.path(), &["--no-record", "--quiet", "--speed", LARGEST_SPEED]);
    let (status, log) = run.wait(Duration::from_secs(120));
    assert_eq!(status.code(), Some(0), "{log}");
    let s = summary(&dir.path().join("summary.json"));
    assert_eq!((s["arrived"].clone(), s["landed"].clone()), (6.into(), 6.into()), "{s:#}");
    assert_eq!(s["collisions"], 0, "{s:#}");
    assert!(s["min_separation_m"].as_f64().unwrap() >= 0.2, "{s:#}");
    // The real-time flight takes 15–20 s (README); a sped-up one is the same flight.
    let flown = s["duration_s"].as_f64().unwrap();
    assert!((10.0..40.0).contains(&flown), "{flown} s: {s:#}");
}

#[test]
fn a_fleet_brought_down_by_failsafes_ends_and_exits_1() {
    // Every battery runs flat within seconds: each drone lands through the failsafe, none
    // arrives, and the run ends once the last one is down, at the largest speed too.
    let dir = tempfile::tempdir().unwrap();
    let mut args = vec!["--no-record", "--quiet", "--speed", LARGEST_SPEED];
    let lives: Vec<String> = (1..=6).map(|k| format!("cf{k}:5")).collect();
    for life in &lives {
        args.extend_from_slice(&["--battery-life", life]);
    }
    let run = sim(dir.path(), &args);
    let (status, log) = run.wait(Duration::from_secs(60));
    assert_eq!(status.code(), Some(1), "{log}");
    let s = summary(&dir.path().join("summary.json"));
    assert_eq!((s["arrived"].clone(), s["landed"].clone()), (0.into(), 6.into()), "{s:#}");
    // Well within the 60 s time limit `sim` sets: the flight ended when the drones were down.
    assert!(s["duration_s"].as_f64().unwrap() < 40.0, "{s:#}");
}

/// A policy file that cannot be loaded stops `rpf sim` before any drone connects, with exit 2
/// and an error naming `[planner]` and the file: missing (which `rpf check` only warns
/// about), and not ONNX. The binary loads it where it read the fleet file (rpf-policy).
#[test]
fn a_policy_file_that_does_not_load_stops_the_dry_run_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let fleet = edited_fleet(dir.path(), "# policy = \"lab.onnx\"", "policy = \"lab.onnx\"");
    let policy = dir.path().join("lab.onnx");
    let args = ["sim", fleet.to_str().unwrap(), "--no-record", "--time-limit", "5"];
    let o = crate::rpf(dir.path(), &args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(&format!("[planner]: {}: ", policy.display())), "{err}");
    std::fs::write(&policy, b"not a model").unwrap();
    let o = crate::rpf(dir.path(), &args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains(&format!("[planner]: {}: not an ONNX model: ", policy.display())), "{err}");
}
