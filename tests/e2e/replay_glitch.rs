//! `rpf replay` of a Motive CSV in which one drone's height jumps to 1e25 m mid-flight
//! (issue 16): the station refuses those poses as implausible, counts and logs them, and
//! the drone lands on the lost-pose failsafe while the others fly on until the recording
//! ends (docs/failsafes.md); nothing panics, exit 1 (a failsafe landing, docs/station.md).

use std::fmt::Write as _;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Three drones in a 4 m square arena, the APF planner (no policy file needed).
const FLEET: &str = r#"[mocap]
server = "127.0.0.1"
up_axis = "z"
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
start = [-1.0, -1.0]
goal = [1.0, -1.0]
[[drone]]
name = "cf2"
uri = "radio://0/80/2M/E7E7E7E702"
start = [-1.0, 0.0]
goal = [1.0, 0.0]
[[drone]]
name = "cf3"
uri = "radio://0/80/2M/E7E7E7E703"
start = [-1.0, 1.0]
goal = [1.0, 1.0]
"#;

/// When cf2's height becomes 1e25 m, and when the take ends, s.
const GLITCH_S: f64 = 8.0;
const END_S: f64 = 12.0;

/// The height Motive sees a drone at, at `t`: on its pad, then a climb to the fleet's
/// default 1 m from 2.5 s on (the takeoff is commanded within the first seconds), then a hover.
fn height(t: f64) -> f64 {
    (0.02 + (t - 2.5).max(0.0) * 0.4).min(1.0)
}

/// A Motive CSV take export (metres, Z up, quaternions) at 100 Hz of the three drones
/// hovering over their pads; cf2 at 1e25 m from [`GLITCH_S`] on.
fn take() -> String {
    let names = ["cf1", "cf2", "cf3"];
    let mut csv = String::from(
        "Format Version,1.23,Take Name,glitch,Capture Frame Rate,100.000000,Rotation Type,Quaternion,\
         Length Units,Meters,Coordinate Space,Global\n\n",
    );
    let columns = |f: &dyn Fn(usize) -> String| (0..3).map(f).collect::<Vec<_>>().join(",");
    let _ = writeln!(csv, ",Type,{}", columns(&|_| ["Rigid Body"; 8].join(",")));
    let _ = writeln!(csv, ",Name,{}", columns(&|i| [names[i]; 8].join(",")));
    let _ = writeln!(csv, ",ID,{}", columns(&|i| vec![(i + 1).to_string(); 8].join(",")));
    let kinds = "Rotation,Rotation,Rotation,Rotation,Position,Position,Position,Mean Marker Error";
    let _ = writeln!(csv, ",,{}", columns(&|_| kinds.to_owned()));
    let _ = writeln!(csv, "Frame,Time (Seconds),{}", columns(&|_| "X,Y,Z,W,X,Y,Z,".to_owned()));
    for k in 0..(END_S * 100.0) as usize {
        let t = k as f64 / 100.0;
        let body = |i: usize| {
            let y = i as f64 - 1.0;
            let z = if i == 1 && t >= GLITCH_S { 1e25 } else { height(t) };
            format!("0,0,0,1,-1.0,{y},{z},0.0002")
        };
        let _ = writeln!(csv, "{k},{t:.6},{}", columns(&body));
    }
    csv
}

/// The line numbers of the first lines of `log` containing `text`, for order checks.
fn first(log: &str, text: &str) -> Option<usize> {
    log.lines().position(|l| l.contains(text))
}

#[test]
fn regression_16_a_drone_whose_mocap_height_jumps_to_1e25_m_lands_and_the_others_fly_on() {
    let dir = tempfile::tempdir().unwrap();
    let fleet = dir.path().join("fleet.toml");
    std::fs::write(&fleet, FLEET).unwrap();
    let csv = dir.path().join("glitch.csv");
    std::fs::write(&csv, take()).unwrap();
    let summary = dir.path().join("summary.json");
    let args = ["replay", csv.to_str().unwrap(), "--fleet", fleet.to_str().unwrap(), "--no-record"];
    let mut child = Command::new(env!("CARGO_BIN_EXE_rpf"))
        .current_dir(dir.path())
        .args(args)
        .args(["--summary", summary.to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("rpf starts");
    let deadline = Instant::now() + Duration::from_secs(90);
    while child.try_wait().unwrap().is_none() {
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("rpf replay did not end within 90 s");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let out = child.wait_with_output().unwrap();
    let log = crate::stderr(&out);
    assert!(!log.contains("panicked"), "{log}");
    assert_eq!(out.status.code(), Some(1), "{log}");
    // Refused, counted and logged (rate-limited: a few lines for 400 samples), then the
    // lost-pose failsafe lands cf2 in place.
    let refused: Vec<&str> = log.lines().filter(|l| l.contains("cf2: ") && l.contains("refused")).collect();
    assert!(!refused.is_empty() && refused.len() <= 8, "{log}");
    assert!(refused[0].contains("lies beyond the arena by more than 1 m"), "{log}");
    let lands = first(&log, "cf2 lands: pose lost").unwrap_or_else(|| panic!("no pose-lost landing:\n{log}"));
    let end = first(&log, "end of the recording").unwrap_or_else(|| panic!("no end of recording:\n{log}"));
    assert!(lands < end, "cf2 lands only at the end of the recording:\n{log}");
    // The others fly on until the recording ends; no one lands before cf2 but cf2.
    for other in ["cf1", "cf3"] {
        assert!(first(&log, &format!("{other}: flying")).is_some(), "{other} never flew:\n{log}");
        assert!(first(&log, &format!("{other} lands")).is_none_or(|l| l > end), "{other}:\n{log}");
        assert!(first(&log, &format!("{other}: landing")).is_some_and(|l| l > end), "{other}:\n{log}");
    }
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    let cf2 = s["drones"].as_array().unwrap().iter().find(|d| d["name"] == "cf2").unwrap();
    // The planner and the log never saw 1e25 m: its last pose is the hover before.
    let z = cf2["final_position"][2].as_f64().unwrap();
    assert!((0.5..1.5).contains(&z), "{cf2:#}");
    assert_eq!(s["arrived"], 0, "{s:#}");
    assert!(Path::new(&summary).exists());
}

#[test]
fn regression_16_a_recorded_tick_at_1e300_s_is_refused_with_exit_2_not_waited_for() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ticks.mcap");
    let origin = Duration::from_secs(1_765_616_400);
    let mut rec = rpf::recording::FlightRecorder::create(
        &path,
        FLEET,
        "fleet.toml",
        origin,
        1.0,
        None,
        &Default::default(),
    )
    .unwrap();
    for (k, t) in [0.1, 0.2, 1e300].into_iter().enumerate() {
        rec.record_tick(origin + Duration::from_millis(100 * (k as u64 + 1)), t, 0).unwrap();
    }
    rec.finish().unwrap();
    let started = Instant::now();
    let out = crate::rpf(dir.path(), &["replay", path.to_str().unwrap(), "--no-record"]);
    let log = crate::stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{log}");
    assert!(log.contains("message 2 on /station/ticks: t = 1e300 is not a station time"), "{log}");
    assert!(!log.contains("panicked") && started.elapsed() < Duration::from_secs(30), "{log}");
}
