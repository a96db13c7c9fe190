//! One flight at any speed: the dry run runs in simulated time, so the same fleet file, seed
//! and flags give the same flight, event for event, at `--speed max`, at 20× and at 1×, on
//! an idle machine or a loaded one; and its recording replays exactly at any speed.

use std::path::{Path, PathBuf};
use std::time::Duration;

use rpf::recording::FlightRecord;
use serde_json::Value;

use crate::station::{Running, summary};

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

/// What one dry run gave: its summary file (less the recording's own path) and its
/// recording.
struct Flown {
    summary: Value,
    record: FlightRecord,
    log: String,
}

/// `rpf sim` of the default fleet at `speed`, recorded, with `extra` flags.
fn fly(dir: &Path, name: &str, speed: &str, extra: &[&str]) -> Flown {
    fly_fleet(dir, &repo("fleet.toml"), name, speed, extra)
}

/// `rpf sim` of `fleet` at `speed`, recorded to `dir/name.mcap`, with `extra` flags.
fn fly_fleet(dir: &Path, fleet: &Path, name: &str, speed: &str, extra: &[&str]) -> Flown {
    let summary_path = dir.join(format!("{name}.json"));
    let recording = dir.join(format!("{name}.mcap"));
    let mut args = vec!["sim", fleet.to_str().unwrap(), "--quiet", "--no-live", "--speed", speed];
    args.extend_from_slice(&["--summary", summary_path.to_str().unwrap()]);
    args.extend_from_slice(&["--record", recording.to_str().unwrap()]);
    args.extend_from_slice(extra);
    let (status, log) = Running::start(dir, &args).wait(Duration::from_secs(300));
    assert!(status.code().is_some(), "{name}: {status:?}\n{log}");
    let mut s = summary(&summary_path);
    // The figures, not the file names or the terminal's own count of lines it dropped.
    s.as_object_mut().unwrap().remove("recording");
    s["station"].as_object_mut().unwrap().remove("output_dropped_lines");
    let record = FlightRecord::read(&recording).unwrap();
    Flown { summary: s, record, log }
}

/// Every figure of the summary and everything the flight decided, in order, are the same.
fn same_flight(a: &Flown, b: &Flown, what: &str) {
    assert_eq!(a.summary, b.summary, "{what}: the summaries differ");
    let (ra, rb) = (&a.record, &b.record);
    assert_eq!(ra.events, rb.events, "{what}: the event logs differ");
    assert_eq!(ra.phases, rb.phases, "{what}: the phases differ");
    assert_eq!(ra.ticks, rb.ticks, "{what}: the ticks differ");
    assert_eq!(ra.setpoints, rb.setpoints, "{what}: the setpoints differ");
    assert_eq!(ra.gains, rb.gains, "{what}: the gains differ");
    assert_eq!(ra.crtp_packets, rb.crtp_packets, "{what}: the CRTP packet counts differ");
}

#[test]
fn the_default_dry_run_is_the_same_flight_at_max_twice_and_at_20x() {
    let dir = tempfile::tempdir().unwrap();
    let first = fly(dir.path(), "max1", "max", &[]);
    assert_eq!(first.summary["arrived"], 6, "{}", first.log);
    assert_eq!(first.summary["collisions"], 0, "{}", first.log);
    assert!(!first.record.events.is_empty() && !first.record.setpoints.is_empty());
    let again = fly(dir.path(), "max2", "max", &[]);
    same_flight(&first, &again, "max, twice");
    let sped = fly(dir.path(), "x20", "20", &[]);
    same_flight(&first, &sped, "max and 20x");
}

/// `rpf replay` of `recording` at each of `speeds`, which must reproduce every setpoint and
/// every event of the recorded flight (`--max-difference 0` fails on either).
fn replays_exactly(dir: &Path, recording: &Path, speeds: &[&str]) {
    for speed in speeds {
        let args =
            ["replay", recording.to_str().unwrap(), "--no-record", "--quiet", "--no-live", "--speed", speed];
        let o = crate::rpf(dir, &[&args[..], &["--max-difference", "0"]].concat());
        let (out, err) = (String::from_utf8_lossy(&o.stdout), crate::stderr(&o));
        // The replayed flight's own outcome is its exit code (1 when failsafes landed
        // drones); a difference from the recording is an error line.
        assert!(matches!(o.status.code(), Some(0 | 1)), "--speed {speed}: {out}\n{err}");
        assert!(!err.contains("differ"), "--speed {speed}: {err}");
        assert!(
            out.contains("largest difference 0.0000 m") && out.contains("0 only recorded, 0 only replayed"),
            "--speed {speed}: {out}"
        );
        assert!(out.contains("events compared, all the same"), "--speed {speed}: {out}");
    }
}

#[test]
fn a_flight_shaped_by_failsafes_is_the_same_flight_twice_and_replays_with_the_same_landings() {
    // A gust, an occlusion, a battery that runs down, a link cut and the time limit: each
    // failsafe lands at the same tick in both runs, with the same words, and again in the
    // replays, which hear the recorded drones' battery and link reports and keep the
    // recorded time limit.
    let dir = tempfile::tempdir().unwrap();
    let faults = [
        "--gust",
        "cf2:6:0.6,0",
        "--occlude",
        "cf3:5-7",
        "--battery-life",
        "cf4:8",
        "--kill-link",
        "cf5:7",
        "--mocap-loss",
        "0.05",
        "--time-limit",
        "14",
    ];
    let first = fly(dir.path(), "a", "max", &faults);
    let again = fly(dir.path(), "b", "max", &faults);
    assert!(first.summary["landed"].as_u64().unwrap() >= 1, "{}", first.log);
    let told = |f: &Flown| f.record.events.iter().filter(|e| e.kind == "safety").count();
    assert!(told(&first) > 0, "no failsafe fired: {:#?}", first.record.events);
    assert!(!first.record.reports.is_empty(), "the drones' reports are recorded");
    assert_eq!(first.record.time_limit_s, Some(14.0));
    same_flight(&first, &again, "with faults, twice");
    replays_exactly(dir.path(), &dir.path().join("a.mcap"), &["max", "20", "1000"]);
}

#[test]
fn a_flight_positioned_on_board_replays_exactly_from_its_recorded_poses() {
    let dir = tempfile::tempdir().unwrap();
    let fleet = dir.path().join("onboard.toml");
    std::fs::write(&fleet, crate::fly_udp::onboard_fleet()).unwrap();
    let flown = fly_fleet(dir.path(), &fleet, "onboard", "max", &[]);
    assert_eq!(flown.summary["arrived"], 6, "{}", flown.log);
    assert_eq!(flown.summary["recorded"]["datagrams"], 0, "no Motive: {:#}", flown.summary);
    replays_exactly(dir.path(), &dir.path().join("onboard.mcap"), &["max", "20"]);
}

/// `from` without what recordings made before rpf recorded the drones' reports lack: the
/// `/station/reports` channel and the ticks' frame counts.
fn without_reports(from: &Path, to: &Path) {
    let bytes = std::fs::read(from).unwrap();
    let mut out = mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(to).unwrap())).unwrap();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let mut m = m.unwrap();
        if m.channel.topic == "/station/reports" {
            continue;
        }
        if m.channel.topic == "/station/ticks" {
            let mut tick: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
            tick.as_object_mut().unwrap().remove("frames");
            m.data = serde_json::to_vec(&tick).unwrap().into();
        }
        out.write(&m).unwrap();
    }
    for record in mcap::read::LinearReader::new(&bytes).unwrap() {
        if let mcap::records::Record::Metadata(meta) = record.unwrap() {
            out.write_metadata(&meta).unwrap();
        }
    }
    out.finish().unwrap();
}

#[test]
fn a_recording_made_before_the_reports_were_recorded_still_replays_and_says_what_it_lacks() {
    let dir = tempfile::tempdir().unwrap();
    let flown = fly(dir.path(), "new", "max", &[]);
    assert_eq!(flown.summary["arrived"], 6, "{}", flown.log);
    let old = dir.path().join("old.mcap");
    without_reports(&dir.path().join("new.mcap"), &old);
    let o = crate::rpf(dir.path(), &["replay", old.to_str().unwrap(), "--no-record", "--quiet", "--no-live"]);
    let (out, err) = (String::from_utf8_lossy(&o.stdout), crate::stderr(&o));
    assert!(o.status.success(), "{out}\n{err}");
    assert!(err.contains("holds no link reports"), "{err}");
    assert!(out.contains("setpoints compared") && !out.contains("events:"), "{out}");
}

#[test]
#[ignore = "flies 20 s of wall time at 1x and loads the machine (CI's ignored step runs it)"]
fn the_default_dry_run_is_the_same_flight_at_1x_and_at_max_beside_a_cpu_hog() {
    let dir = tempfile::tempdir().unwrap();
    let real_time = fly(dir.path(), "x1", "1", &[]);
    // Every core busy with something else: simulated time does not care.
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let hogs: Vec<_> = (0..4)
        .map(|_| {
            let stop = stop.clone();
            std::thread::spawn(move || {
                let mut x = 0u64;
                while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                    x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
                }
            })
        })
        .collect();
    let loaded = fly(dir.path(), "max", "max", &[]);
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    for h in hogs {
        h.join().unwrap();
    }
    same_flight(&real_time, &loaded, "1x idle and max loaded");
}

#[test]
fn a_dry_run_s_recording_replays_exactly_at_max_and_at_20x() {
    let dir = tempfile::tempdir().unwrap();
    let flown = fly(dir.path(), "flight", "max", &[]);
    assert_eq!(flown.summary["arrived"], 6, "{}", flown.log);
    let recording = dir.path().join("flight.mcap");
    for speed in ["max", "20", "1000"] {
        let o = crate::rpf(
            dir.path(),
            &["replay", recording.to_str().unwrap(), "--no-record", "--quiet", "--no-live", "--speed", speed],
        );
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success(), "--speed {speed}: {out}\n{}", crate::stderr(&o));
        assert!(
            out.contains("largest difference 0.0000 m") && out.contains("0 only recorded, 0 only replayed"),
            "--speed {speed}: {out}"
        );
    }
}
