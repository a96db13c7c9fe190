//! The soak test: half an hour of simulated flight in one station process, with every fault
//! the dry run injects, checked for lost records, growing memory and contacts
//! (docs/soak.md has its figures).

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

/// Simulated flight time, s.
const SOAK_S: f64 = 1800.0;
/// As fast as the machine goes: the dry run runs in simulated time, so the flight is the
/// same on a quiet machine or a loaded one, and nothing is gained by waiting for the wall
/// clock (before simulated time it ran at 5×, alone on the machine: docs/soak.md).
const SPEED: &str = "max";

/// Resident memory of process `pid`, KiB (Linux's /proc; `None` elsewhere or once it ended).
fn rss_kib(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

#[test]
#[ignore = "half an hour of simulated flight: CI runs it with --profile checked -- --ignored"]
fn half_an_hour_of_faults_loses_no_record_keeps_memory_flat_and_touches_nobody() {
    let dir = tempfile::tempdir().unwrap();
    // The default fleet patrolling its swap: each drone flies to its goal and back a
    // hundred times (more than half an hour holds), holding a second at each end.
    let fleet = super::default_fleet_with_legs(dir.path(), "patrol.toml", |goal, start| {
        format!("goals = [{goal}, {start}]\nhold_s = 1.0\nrepeat = 100\n")
    });
    // The progress watch at its longest (`stall_after_s`, 600 s): the default room can shut
    // a drone in behind an arrived one for minutes (docs/soak.md), which the watch's 20 s
    // default would end by landing it; the soak is about half an hour of flight, so it lets
    // such a stall clear, as before the watch.
    let text = std::fs::read_to_string(&fleet).unwrap();
    std::fs::write(&fleet, text.replacen("[safety]\n", "[safety]\nstall_after_s = 600\n", 1)).unwrap();
    let summary_path = dir.path().join("summary.json");
    let recording = dir.path().join("soak.mcap");
    let limit = SOAK_S.to_string();
    let mut args: Vec<String> = [
        "sim",
        fleet.to_str().unwrap(),
        "--speed",
        SPEED,
        "--time-limit",
        &limit,
        "--summary",
        summary_path.to_str().unwrap(),
        "--record",
        recording.to_str().unwrap(),
        "--mocap-loss",
        "0.02",
        "--radio-loss",
        "0.02",
    ]
    .iter()
    .map(|s| (*s).to_owned())
    .collect();
    let drones = ["cf1", "cf2", "cf3", "cf4", "cf5", "cf6"];
    for (k, d) in drones.iter().enumerate() {
        // Batteries that outlast the soak; every drone hidden for 0.4 s (it holds on the
        // stale pose, short of pose_lost_s) and pushed by a gust, each at its own times.
        let t = 120.0 + 250.0 * k as f64;
        args.extend(["--battery-life".into(), format!("{d}:20000")]);
        args.extend(["--occlude".into(), format!("{d}:{t}-{}", t + 0.4)]);
        args.extend(["--occlude".into(), format!("{d}:{}-{}", t + 900.0, t + 900.3)]);
        args.extend(["--gust".into(), format!("{d}:{}:0.1,-0.05", t + 60.0)]);
    }
    let began = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_rpf"))
        .current_dir(dir.path())
        .args(&args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("rpf runs");
    let log = {
        let mut stderr = child.stderr.take().unwrap();
        std::thread::spawn(move || {
            let mut text = String::new();
            std::io::Read::read_to_string(&mut stderr, &mut text).ok();
            text
        })
    };
    let mut rss: Vec<(f64, u64)> = Vec::new();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if let Some(kib) = rss_kib(child.id()) {
            rss.push((began.elapsed().as_secs_f64(), kib));
        }
        assert!(began.elapsed() < Duration::from_secs(1200), "the soak did not end in 20 minutes");
        std::thread::sleep(Duration::from_millis(500));
    };
    let log = log.join().unwrap();
    let wall_s = began.elapsed().as_secs_f64();
    assert!(!log.contains("panicked"), "{log}");
    // The time limit lands the fleet mid-patrol: not every drone "arrived", exit 1.
    assert!(matches!(status.code(), Some(0 | 1)), "{status:?}: {log}");
    let s: Value = serde_json::from_str(&std::fs::read_to_string(&summary_path).unwrap()).unwrap();
    assert!(s["duration_s"].as_f64().unwrap() >= SOAK_S - 30.0, "{s:#}");
    assert_eq!(s["collisions"], 0, "{s:#}");
    assert_eq!(s["landed"], 6, "every drone flew to the end and landed: {s:#}");
    let legs: Vec<usize> = drones
        .iter()
        .map(|d| {
            s["drones"].as_array().unwrap().iter().find(|x| x["name"] == *d).unwrap()["legs"]
                .as_array()
                .map_or(0, Vec::len)
        })
        .collect();
    assert!(legs.iter().all(|l| *l >= 30), "legs flown {legs:?}");

    // Nothing lost: the recording holds every tick, setpoint and CRTP packet the station
    // handed it.
    let sent = &s["recorded"];
    let file = rpf::recording::FlightRecord::read(&recording).unwrap();
    assert!(file.truncated.is_none(), "{:?}", file.truncated);
    let crtp: usize = file.crtp_packets.values().sum();
    assert_eq!(sent["ticks"].as_u64(), Some(file.ticks.len() as u64), "{sent}");
    assert_eq!(sent["setpoints"].as_u64(), Some(file.setpoints.len() as u64), "{sent}");
    assert_eq!(sent["crtp_packets"].as_u64(), Some(crtp as u64), "{sent}");
    assert!(file.ticks.len() as f64 >= (SOAK_S - 30.0) * 10.0, "{} ticks", file.ticks.len());

    // Memory flat: once the fleet is flying (after the first tenth), the resident set grows
    // by less than 16 MiB to the end (a leak of a few bytes per tick or per packet would be
    // tens to hundreds of MiB over these 18 000 ticks and millions of packets).
    let settled: Vec<u64> = rss.iter().filter(|(t, _)| *t > wall_s / 10.0).map(|(_, k)| *k).collect();
    let (first, peak) = (settled[0], *settled.iter().max().unwrap());
    eprintln!(
        "soak: {wall_s:.0} s wall, {} ticks, {} setpoints, {crtp} CRTP packets, legs {legs:?}, min separation {:.3} m, RSS {first} → {} KiB (peak {peak})",
        file.ticks.len(),
        file.setpoints.len(),
        s["min_separation_m"].as_f64().unwrap_or(f64::NAN),
        settled.last().unwrap()
    );
    assert!(peak < first + 16 * 1024, "RSS grew from {first} to {peak} KiB: {rss:?}");
}
