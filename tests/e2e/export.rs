//! `rpf export RECORDING --csv DIR`: the CSV rows are the recording's, value for value:
//! each drone's poses are every mocap frame of its rigid body (decoded again from the
//! datagrams), its setpoints and events those of the recording's station channels.

use rpf::recording::{FlightRecord, read_mocap};

use crate::{rpf, stderr};

fn rows(path: &std::path::Path) -> Vec<Vec<String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    r.records().map(|row| row.unwrap().iter().map(str::to_owned).collect()).collect()
}

#[test]
fn the_csv_rows_match_the_recording() {
    let dir = tempfile::tempdir().unwrap();
    let fleet = concat!(env!("CARGO_MANIFEST_DIR"), "/fleet.toml");
    let rec = dir.path().join("flight.mcap");
    let o = rpf(
        dir.path(),
        &["sim", fleet, "--speed", "max", "--no-live", "-q", "--record", rec.to_str().unwrap()],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = dir.path().join("csv");
    let o = rpf(dir.path(), &["export", rec.to_str().unwrap(), "--csv", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let said = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(said.starts_with(&format!("wrote {}: 7 drones", out.display())), "{said}");

    let record = FlightRecord::read(&rec).unwrap();
    let frames: Vec<_> = read_mocap(&rec, rpf_mocap::UpAxis::Z).unwrap().collect();
    let origin = record.clock_origin.unwrap();
    for (i, name) in ["cf1", "cf2", "cf3", "cf4", "cf5", "cf6"].into_iter().enumerate() {
        let folder = out.join(name);
        // Setpoints: every recorded one of this drone, each number reading back exactly.
        let setpoints = rows(&folder.join("setpoints.csv"));
        let recorded: Vec<_> = record.setpoints.iter().filter(|s| s.drone == i).collect();
        assert!(!recorded.is_empty());
        assert_eq!(setpoints.len(), recorded.len(), "{name}");
        for (row, s) in setpoints.iter().zip(&recorded) {
            let n = |k: usize| row[k].parse::<f64>().unwrap();
            assert_eq!(
                (n(0), n(2), n(3), n(4), n(5)),
                (s.t, s.position[0], s.position[1], s.position[2], s.yaw)
            );
            assert_eq!(row[1], if s.hold { "hold" } else { "fly" });
        }
        // Poses: one row per frame that holds the drone's body, at the frame's station time.
        let poses = rows(&folder.join("poses.csv"));
        let mine: Vec<_> = frames
            .iter()
            .filter_map(|f| f.bodies.iter().find(|b| b.name.as_deref() == Some(name)).map(|b| (f, b)))
            .collect();
        assert!(mine.len() > 1000, "{name}: {} frames", mine.len());
        assert_eq!(poses.len(), mine.len(), "{name}");
        for (row, (f, b)) in poses.iter().zip(&mine) {
            assert_eq!(row[1].parse::<i32>().unwrap(), f.frame_number);
            let t = (f.received - origin).as_secs_f64();
            assert!((row[0].parse::<f64>().unwrap() - t).abs() < 1e-6, "{row:?} at {t}");
            let p: Vec<f32> = row[2..5].iter().map(|v| v.parse().unwrap()).collect();
            assert_eq!(p, b.position);
            assert_eq!(row[9], if b.valid { "1" } else { "0" });
        }
        // Events: this drone's, in order.
        let events = rows(&folder.join("events.csv"));
        let recorded: Vec<_> = record.events.iter().filter(|e| e.drone.as_deref() == Some(name)).collect();
        assert_eq!(events.len(), recorded.len(), "{name}");
        for (row, e) in events.iter().zip(&recorded) {
            assert_eq!((row[0].parse::<f64>().unwrap(), &row[1], &row[3]), (e.t, &e.kind, &e.text));
        }
    }
    let all = rows(&out.join("events.csv"));
    assert_eq!(all.len(), record.events.len());
    assert!(all.iter().any(|r| r[2].is_empty()), "fleet-wide events are there too: {all:?}");
}

#[test]
fn a_file_that_is_no_recording_is_a_usage_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("x.mcap");
    std::fs::write(&path, b"not mcap").unwrap();
    let o = rpf(dir.path(), &["export", path.to_str().unwrap(), "--csv", "out"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("not an MCAP file"), "{}", stderr(&o));
}

/// A lab can keep its recordings: a minute of the default fleet flying (its six drones
/// swapping back and forth) is at most 5 MB, and replays exactly. In debug the minute takes
/// some seconds and its replay as long: CI's ignored step.
#[test]
#[ignore = "a minute of flight and its replay: CI's ignored step"]
fn a_minute_of_six_drones_is_at_most_5_mb_and_replays_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let fleet = crate::default_fleet_with_legs(dir.path(), "minute.toml", |goal, start| {
        format!("goals = [{goal}, {start}]\nrepeat = 10\n")
    });
    let rec = dir.path().join("minute.mcap");
    let f = fleet.to_str().unwrap();
    let args = ["--speed", "max", "--no-live", "-q", "--time-limit", "60"];
    // Batteries that outlast the minute; stopped by the time limit, mid-mission (exit 1).
    let batteries: Vec<String> =
        (1..=6).flat_map(|i| ["--battery-life".to_owned(), format!("cf{i}:1200")]).collect();
    let batteries: Vec<&str> = batteries.iter().map(String::as_str).collect();
    let sim = [&["sim", f, "--record", rec.to_str().unwrap()][..], &args, &batteries].concat();
    let o = rpf(dir.path(), &sim);
    assert!(o.status.code().is_some_and(|c| c <= 1) && rec.is_file(), "{}", stderr(&o));
    let record = FlightRecord::read(&rec).unwrap();
    let last = record.ticks.last().map_or(0.0, |t| t.t);
    assert!(last >= 60.0, "the flight lasted {last} s");
    let size = std::fs::metadata(&rec).unwrap().len();
    assert!(size <= 5_000_000, "a minute is {size} bytes");
    let o = rpf(
        dir.path(),
        &[&["replay", rec.to_str().unwrap(), "--no-record", "--max-difference", "0"][..], &args].concat(),
    );
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    // Exit 1 as the flight's (stopped mid-mission), never for a difference.
    assert!(
        o.status.code().is_some_and(|c| c <= 1) && !stderr(&o).contains("differ"),
        "{out}\n{}",
        stderr(&o)
    );
    assert!(out.contains("events compared, all the same"), "{out}");
    assert!(out.contains("0 only recorded, 0 only replayed"), "{out}");
}
