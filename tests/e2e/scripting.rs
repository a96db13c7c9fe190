//! Scripting the dry run: the Python client (`clients/python`) flies its test script
//! against `rpf sim --live 127.0.0.1:0`, and the commands a script needs beyond one goal
//! (a batch, a leg's height, landing and taking off one drone, one drone's emergency stop)
//! are flown through the protocol by the Rust client too, so they stay tested where Python
//! is missing.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{Value, json};

// The example's client, as tests/e2e/live.rs loads it (its module there is private).
#[path = "../../examples/live_client/client.rs"]
#[allow(dead_code, clippy::duplicate_mod)]
mod client;
use client::Client;

/// A running `rpf sim` of the scripting fleet, killed if the test fails first.
struct Sim {
    child: Child,
    lines: std::sync::mpsc::Receiver<String>,
    addr: String,
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

impl Sim {
    fn start(cwd: &Path) -> Sim {
        Sim::start_with(cwd, &repo().join("clients/python/examples/fleet.toml"))
    }

    fn start_with(cwd: &Path, fleet: &Path) -> Sim {
        let mut child = Command::new(env!("CARGO_BIN_EXE_rpf"))
            .current_dir(cwd)
            .args(["sim", "--quiet", "--live", "127.0.0.1:0", "--no-record", "--time-limit", "300"])
            .args(["--summary", "summary.json"])
            .arg(fleet)
            .stdout(Stdio::piped())
            // The warnings (-q keeps them) go to standard error, which the tests read.
            .stderr(std::fs::File::create(cwd.join("stderr.txt")).expect("a file for stderr"))
            .spawn()
            .expect("rpf sim starts");
        let (lines, addr) = crate::live::stdout_lines_and_address(&mut child);
        Sim { child, lines, addr }
    }

    /// Waits for the exit; its code and what it printed on both outputs.
    fn wait(mut self, cwd: &Path) -> (Option<i32>, String) {
        let deadline = Instant::now() + Duration::from_secs(120);
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                let out: Vec<String> = self.lines.try_iter().collect();
                let err = std::fs::read_to_string(cwd.join("stderr.txt")).unwrap_or_default();
                return (status.code(), format!("{}\n{err}", out.join("\n")));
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

/// Whether `python3` with `websockets` is here; without it the Python test is skipped with
/// a note, unless `RPF_REQUIRE_PYTHON=1` (CI) makes that a failure.
fn python() -> Option<&'static str> {
    let ok = Command::new("python3")
        .args(["-c", "import websockets"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    let required = std::env::var("RPF_REQUIRE_PYTHON").is_ok_and(|v| v == "1");
    match (ok, required) {
        (true, _) => Some("python3"),
        (false, true) => panic!(
            "RPF_REQUIRE_PYTHON=1, but python3 with websockets is missing (pip install ./clients/python)"
        ),
        (false, false) => {
            eprintln!(
                "note: skipped: python3 with websockets is missing (pip install ./clients/python; RPF_REQUIRE_PYTHON=1 makes this a failure)"
            );
            None
        }
    }
}

fn summary(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

fn outcome(s: &Value, name: &str) -> String {
    let d = s["drones"].as_array().unwrap().iter().find(|d| d["name"] == name).unwrap();
    d["outcome"].as_str().unwrap().to_owned()
}

#[test]
fn the_python_client_flies_a_swap_a_hold_one_landing_and_lands_all() {
    let Some(python) = python() else { return };
    let unit = Command::new(python)
        .args(["-m", "unittest", "-q", "test_protocol"])
        .current_dir(repo().join("clients/python/tests"))
        .env("PYTHONPATH", repo().join("clients/python"))
        .output()
        .expect("python3 runs");
    assert!(unit.status.success(), "the client's unit tests: {}", String::from_utf8_lossy(&unit.stderr));
    let dir = tempfile::tempdir().unwrap();
    let sim = Sim::start(dir.path());
    let script = repo().join("clients/python/tests/flight_test.py");
    let out = Command::new(python)
        .arg(&script)
        .arg(&sim.addr)
        .env("PYTHONPATH", repo().join("clients/python"))
        .output()
        .expect("python3 runs");
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success() && stdout.contains("[flight_test] ok"), "{stdout}\n{stderr}");
    let (code, printed) = sim.wait(dir.path());
    // A drone the operator stopped fell: not a flight that ended on the ground (exit 1,
    // as after any emergency stop), though land_all was the operator's stop.
    assert_eq!(code, Some(1), "{printed}");
    let s = summary(dir.path());
    assert_eq!(outcome(&s, "cf4"), "emergency stopped by the operator", "{s:#}");
    assert_eq!(s["landed"].as_u64(), Some(3), "{s:#}");
    assert!(printed.contains("refused from client") && printed.contains("already holding"), "{printed}");
}

/// The Rust client's call, its answer's message or the refusal.
fn call(c: &mut Client, service: &str, request: Value) -> Result<String, String> {
    c.call(service, request).map(|a| a["message"].as_str().unwrap_or_default().to_owned())
}

fn row(c: &Client, name: &str) -> Value {
    c.drones().into_iter().find(|r| r["name"] == name).unwrap_or(Value::Null)
}

#[test]
fn a_batch_a_height_a_take_off_again_and_one_drones_stop_fly_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    let sim = Sim::start(dir.path());
    let mut c = Client::connect(&sim.addr).unwrap();
    // One subscribe for both: the client numbers each call's subscriptions from 1.
    c.subscribe(&["/station/drones", "/scene"]).unwrap();
    let hovering = |c: &Client| {
        let rows = c.drones();
        rows.len() == 4 && rows.iter().all(|r| r["mission_phase"] == "holding")
    };
    assert!(c.until(Duration::from_secs(60), hovering), "the fleet hovers over its pads: {:?}", c.rows);

    // The swap: goal by goal refused, as one batch taken; cf3 flies its leg at 1.4 m.
    let alone = call(&mut c, "goal", json!({"drone": "cf1", "x": -1.0, "y": 0.0})).unwrap_err();
    assert!(alone.starts_with("drone \"cf1\"'s goal is 0.00 m from drone \"cf3\"'s goal"), "{alone}");
    let swap = json!({"goals": [{"drone": "cf1", "x": -1.0, "y": 0.0}, {"drone": "cf3", "x": 1.0, "y": 0.0, "z": 1.4}]});
    let taken = call(&mut c, "goals", swap).unwrap();
    assert!(taken.contains("cf3 → goal [1.00, 0.00] at z 1.40 m"), "{taken}");
    let arrived = |c: &Client| {
        let (a, b) = (row(c, "cf1"), row(c, "cf3"));
        a["mission_phase"] == "holding"
            && a["goal"]["x"] == -1.0
            && b["mission_phase"] == "holding"
            && b["goal"]["x"] == 1.0
    };
    assert!(c.until(Duration::from_secs(90), arrived), "swapped: {:?}", c.rows);
    let z = row(&c, "cf3")["position"]["z"].as_f64().unwrap();
    assert!((z - 1.4).abs() < 0.1, "cf3 flies at {z} m");
    let bad = call(&mut c, "goal", json!({"drone": "cf2", "x": 0.0, "y": 1.0, "z": 0.1})).unwrap_err();
    assert!(bad.contains("height z = 0.1 m is outside [0.3,"), "{bad}");

    // Land cf2 alone; the others hover on. It takes off again where it landed.
    call(&mut c, "land", json!({"drone": "cf2"})).unwrap();
    assert!(c.until(Duration::from_secs(30), |c| row(c, "cf2")["mission_phase"] == "done"), "{:?}", c.rows);
    assert!(["cf1", "cf3", "cf4"].iter().all(|d| row(&c, d)["mission_phase"] == "holding"), "{:?}", c.rows);
    let down = row(&c, "cf2")["position"].clone();
    call(&mut c, "takeoff", json!({"drone": "cf2"})).unwrap();
    let up = |c: &Client| {
        let r = row(c, "cf2");
        r["mission_phase"] == "holding" && r["position"]["z"].as_f64().is_some_and(|z| z > 0.8)
    };
    assert!(c.until(Duration::from_secs(40), up), "cf2 up again: {:?}", c.rows);
    let at = row(&c, "cf2")["position"].clone();
    let moved = (at["x"].as_f64().unwrap() - down["x"].as_f64().unwrap())
        .hypot(at["y"].as_f64().unwrap() - down["y"].as_f64().unwrap());
    assert!(moved < 0.15, "hovers where it landed: {down} → {at}");

    // The hold reads "held" on /station/drones.
    call(&mut c, "hold_all", json!({})).unwrap();
    let held = |c: &Client| c.drones().iter().all(|r| r["phase"] == "held" && r["held"] == true);
    assert!(c.until(Duration::from_secs(5), held), "{:?}", c.rows);
    let label = |c: &Client| {
        let texts = c.scene.iter().flat_map(|s| &s.entities).flat_map(|e| &e.texts);
        texts.map(|t| t.text.clone()).any(|t| t.starts_with("cf3 · held"))
    };
    assert!(c.until(Duration::from_secs(5), label), "the 3D label says held: {:?}", c.scene);
    call(&mut c, "resume_all", json!({})).unwrap();

    // One drone's emergency stop; the others fly on, and land when told.
    // cf4 was the last drone between legs: the others, all at their last goals, then land
    // by themselves (the fleet's rule), in the air until they do.
    call(&mut c, "emergency_stop", json!({"drone": "cf4"})).unwrap();
    assert!(
        c.until(Duration::from_secs(5), |c| row(c, "cf4")["phase"] == "emergency stopped"),
        "{:?}",
        c.rows
    );
    for d in ["cf1", "cf2", "cf3"] {
        let r = row(&c, d);
        let up = r["position"]["z"].as_f64().is_some_and(|z| z > 0.5);
        assert!(up && ["holding", "landing"].contains(&r["mission_phase"].as_str().unwrap()), "{d}: {r}");
    }
    let (code, printed) = sim.wait(dir.path());
    assert_eq!(code, Some(1), "a drone the operator stopped fell: {printed}");
    let s = summary(dir.path());
    assert_eq!(outcome(&s, "cf4"), "emergency stopped by the operator", "{s:#}");
    assert_eq!(s["landed"].as_u64(), Some(3), "{s:#}");
    assert!(printed.contains("operator: emergency stop of cf4"), "a warning even with -q: {printed}");
}

/// Both outputs of a finished `rpf` run, as text.
fn printed(o: &std::process::Output) -> String {
    format!("{}\n{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

#[test]
fn a_failsafe_is_a_warning_with_its_reason_even_quiet_and_in_the_summary() {
    let dir = tempfile::tempdir().unwrap();
    let fleet = repo().join("fleet.toml");
    let o = crate::rpf(
        dir.path(),
        &[
            "sim",
            "-q",
            "--no-live",
            "--no-record",
            "--speed",
            "max",
            "--occlude",
            "cf1:6-8",
            fleet.to_str().unwrap(),
        ],
    );
    let out = printed(&o);
    assert!(out.lines().any(|l| l.contains("WARN") && l.contains("cf1 lands: pose lost")), "{out}");
    let cf1 = out.lines().find(|l| l.trim_start().starts_with("cf1 ")).unwrap_or_default();
    assert!(cf1.contains("landed short of its goal: pose lost"), "{out}");
    assert!(out.lines().any(|l| l.trim_start().starts_with("cf7") && l.contains("disabled")), "{out}");
}

#[test]
fn a_stop_is_told_once_with_its_reason() {
    let dir = tempfile::tempdir().unwrap();
    let fleet = repo().join("fleet.toml");
    let o = crate::rpf(
        dir.path(),
        &["sim", "--no-live", "--no-record", "--speed", "max", "--time-limit", "4", fleet.to_str().unwrap()],
    );
    let out = printed(&o);
    assert_eq!(out.matches("time limit of 4 s reached: landing all").count(), 1, "{out}");
    assert!(!out.contains("stop: landing every drone"), "the stop's reason is its one line: {out}");
    // The status lines name the disabled drone so, not by its cancelled mission.
    assert!(out.lines().any(|l| l.contains("cf7") && l.contains("disabled")), "{out}");
    assert!(!out.contains("refused: cancelled"), "{out}");
}

#[test]
fn a_hold_stops_the_drones_where_they_are_not_at_the_setpoint_ahead() {
    let dir = tempfile::tempdir().unwrap();
    let sim = Sim::start_with(dir.path(), &repo().join("fleet.toml"));
    let mut c = Client::connect(&sim.addr).unwrap();
    c.subscribe(&["/station/drones"]).unwrap();
    let cruising = |c: &Client| {
        let rows = c.drones();
        let t = c.rows.as_ref().and_then(|r| r["t"].as_f64());
        rows.len() == 6 && rows.iter().all(|r| r["phase"] == "flying") && t.is_some_and(|t| t > 7.0)
    };
    assert!(c.until(Duration::from_secs(60), cruising), "the fleet cruises: {:?}", c.rows);
    let answer = c.call("hold_all", json!({})).unwrap();
    let t = answer["t"].as_f64().expect("the answer says when the hold began");
    let at = |c: &Client| -> Vec<(f64, f64)> {
        let xy = |r: &Value| (r["position"]["x"].as_f64().unwrap(), r["position"]["y"].as_f64().unwrap());
        c.drones().iter().map(xy).collect()
    };
    let after =
        |c: &Client, s: f64| c.rows.as_ref().and_then(|r| r["t"].as_f64()).is_some_and(|now| now > t + s);
    assert!(c.until(Duration::from_secs(5), |c| after(c, 0.0)));
    let start = at(&c);
    assert!(c.until(Duration::from_secs(10), |c| after(c, 3.0)));
    for ((x0, y0), (x1, y1)) in start.iter().zip(at(&c)) {
        // At 0.5 m/s with a 0.5 s lead, the last setpoint was 0.25 m ahead.
        assert!((x1 - x0).hypot(y1 - y0) < 0.12, "drifted from ({x0}, {y0}) to ({x1}, {y1})");
    }
    call(&mut c, "land_all", json!({})).unwrap();
    let (code, printed) = sim.wait(dir.path());
    assert_eq!(code, Some(130), "{printed}");
}
