//! The two-room lab (examples/fleets/two-rooms.toml) dry-run end to end: a wall with one
//! door off the middle, three drones in each room swapping rooms. The planner finds the
//! door from the fleet file's obstacles; every drone lands in the other room, none
//! collides, and the station never holds two drones for separation.

use std::path::Path;
use std::time::Duration;

use crate::station::{Running, summary};

#[test]
fn six_drones_swap_rooms_through_one_door_without_contact_or_separation_hold() {
    let dir = tempfile::tempdir().unwrap();
    let fleet = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/fleets/two-rooms.toml");
    let out = dir.path().join("summary.json");
    let args = [
        "sim",
        fleet.to_str().unwrap(),
        "--speed",
        "max",
        "--no-live",
        "--no-record",
        "--time-limit",
        "120",
        "--summary",
        out.to_str().unwrap(),
    ];
    let (status, log) = Running::start(dir.path(), &args).wait(Duration::from_secs(300));
    assert_eq!(status.code(), Some(0), "{log}");
    let s = summary(&out);
    assert_eq!(s["arrived"], 6, "{s:#}");
    assert_eq!(s["landed"], 6, "{s:#}");
    assert_eq!(s["collisions"], 0, "{s:#}");
    // No pair came within min_separation (0.2 m), so no separation hold began.
    assert!(s["min_separation_m"].as_f64().unwrap() >= 0.2, "{s:#}");
    assert!(
        !log.contains("min_separation") && !log.contains("held for separation"),
        "a separation hold: {log}"
    );
    // Every drone crossed the wall (at x = 0): cf1, cf3 and cf5 start in the west room,
    // the others in the east one.
    for d in s["drones"].as_array().unwrap() {
        assert_eq!(d["outcome"], "landed", "{d:#}");
        let west_start = ["cf1", "cf3", "cf5"].contains(&d["name"].as_str().unwrap());
        let x = d["final_position"][0].as_f64().unwrap();
        assert!(if west_start { x > 0.5 } else { x < -0.5 }, "{d:#}");
    }
}
