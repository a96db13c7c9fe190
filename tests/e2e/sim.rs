//! `rpf sim --serve`: the default fleet's simulated drones answer cflib's UDP probe, and the
//! simulated Motive streams their poses to `rpf mocap listen`.

use std::io::{BufRead, BufReader};
use std::net::UdpSocket;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use crate::{rpf, stderr};

/// A running `rpf sim --serve`, killed when dropped (it also stops by itself after 30 s).
struct Served(Child);

impl Drop for Served {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn serve_runs_the_fleet_on_udp_and_streams_its_poses() {
    let dir = tempfile::tempdir().unwrap();
    let fleet = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/fleet.toml")).unwrap();
    // Unicast, so no multicast group is shared with other tests.
    let fleet = fleet.replace("transmission = \"multicast\"", "transmission = \"unicast\"");
    let path = dir.path().join("fleet.toml");
    std::fs::write(&path, fleet).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_rpf"))
        .args(["sim", path.to_str().unwrap(), "--serve", "--base-port", "0", "--motive", "127.0.0.1:0"])
        .args(["--duration", "30"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("rpf sim --serve starts");
    let stdout = child.stdout.take().unwrap();
    let _served = Served(child);
    let mut lines = BufReader::new(stdout).lines();
    let first = lines.next().unwrap().unwrap();
    let motive = first.split_whitespace().nth(3).expect("the Motive address").to_owned();
    let drones: Vec<String> = lines.by_ref().take(6).map(|l| l.unwrap()).collect();
    assert!(drones[0].starts_with("cf1") && drones[5].starts_with("cf6"), "{drones:?}");
    let addr = drones[0].split_whitespace().nth(1).unwrap().trim_start_matches("udp://").to_owned();

    // cflib's udp:// driver probes with one null packet and waits for an answer.
    let probe = UdpSocket::bind("127.0.0.1:0").unwrap();
    probe.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    probe.send_to(&[0xFF], &addr).unwrap();
    let mut buf = [0u8; 64];
    let (n, from) = probe.recv_from(&mut buf).expect("the simulated drone answers the probe");
    assert!(n >= 1 && from.to_string() == addr, "{n} bytes from {from}");

    // The simulated Motive streams every enabled drone where fleet.toml puts it on the ground.
    let o = rpf(
        dir.path(),
        &[
            "mocap",
            "listen",
            "--server",
            &motive,
            "--local",
            "127.0.0.1",
            "--mode",
            "unicast",
            "--count",
            "5",
            "--json",
            "--timeout",
            "10",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    let frame: serde_json::Value = serde_json::from_str(out.lines().last().unwrap()).unwrap();
    let bodies = frame["bodies"].as_array().unwrap();
    assert_eq!(bodies.len(), 6, "{frame}");
    let cf1 = bodies.iter().find(|b| b["name"] == "cf1").expect("cf1 streams");
    assert!(cf1["pos"][2].as_f64().unwrap().abs() < 1e-3, "cf1 sits on the floor: {cf1}");
}

#[test]
fn sim_without_a_fleet_file_says_which_file_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    let o = rpf(dir.path(), &["sim"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("fleet.toml"), "{}", stderr(&o));
}

#[test]
fn a_malformed_fault_is_a_usage_error_naming_the_flag() {
    let fleet = concat!(env!("CARGO_MANIFEST_DIR"), "/fleet.toml");
    let dir = tempfile::tempdir().unwrap();
    for (flag, value) in [
        ("--occlude", "cf1:5"),
        ("--kill-link", "cf9:3"),
        ("--gust", "cf1:2:x,0"),
        ("--panic-task", "cf9:3"),
        ("--panic-task", "cf2"),
        ("--no-telemetry", "cf9"),
    ] {
        let o = rpf(dir.path(), &["sim", fleet, "--no-record", flag, value]);
        assert_eq!(o.status.code(), Some(2), "{flag} {value}: {}", stderr(&o));
        assert!(stderr(&o).contains(flag), "{flag} {value}: {}", stderr(&o));
    }
}
