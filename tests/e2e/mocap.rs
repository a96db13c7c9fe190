//! `rpf mocap serve` and `rpf mocap listen` / `record` on loopback, as a user runs them.

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use rpf_mocap::UpAxis;

use crate::{rpf, stderr};

fn free_port() -> u16 {
    std::net::UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

/// A `rpf mocap serve` child, killed when dropped (it also stops by itself after 20 s).
struct Serve(Child);

impl Drop for Serve {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn serve(mode: &str, natnet: &str, command_port: u16, data_port: u16) -> Serve {
    let child = Command::new(env!("CARGO_BIN_EXE_rpf"))
        .args([
            "mocap",
            "serve",
            "--bind",
            &format!("127.0.0.1:{command_port}"),
            "--mode",
            mode,
            "--natnet",
            natnet,
        ])
        .args(["--data-port", &data_port.to_string(), "--rate", "200", "--duration", "20"])
        .args(["--body", "cf1=0.5,-0.25,1.0", "--body", "cf2=1,1,0.5", "--occlude", "cf2=0-0.2"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("rpf mocap serve starts");
    Serve(child)
}

fn connect_args(mode: &str, command_port: u16, data_port: u16) -> Vec<String> {
    let server = format!("127.0.0.1:{command_port}");
    ["--server", &server, "--local", "127.0.0.1", "--mode", mode, "--data-port", &data_port.to_string()]
        .map(str::to_string)
        .to_vec()
}

#[test]
fn serve_then_listen_json_in_both_modes() {
    for (mode, natnet) in [("unicast", "4.1"), ("multicast", "3.0")] {
        let (cmd, data) = (free_port(), free_port());
        let _server = serve(mode, natnet, cmd, data);
        let dir = tempfile::tempdir().unwrap();
        let mut args: Vec<String> =
            ["mocap", "listen", "--count", "40", "--json"].map(str::to_string).to_vec();
        args.extend(connect_args(mode, cmd, data));
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = rpf(dir.path(), &args);
        assert!(out.status.success(), "{mode}: {}", stderr(&out));
        let err = stderr(&out);
        assert!(err.contains(&format!("NatNet {natnet}.0.0")) && err.contains("cf1 (1), cf2 (2)"), "{err}");
        let lines: Vec<serde_json::Value> =
            String::from_utf8_lossy(&out.stdout).lines().map(|l| serde_json::from_str(l).unwrap()).collect();
        assert_eq!(lines.len(), 40);
        let last = &lines[39];
        let cf1 = last["bodies"].as_array().unwrap().iter().find(|b| b["name"] == "cf1").unwrap();
        assert_eq!(cf1["pos"], serde_json::json!([0.5, -0.25, 1.0]));
        assert_eq!(cf1["valid"], true);
        let frames: Vec<i64> = lines.iter().map(|l| l["frame"].as_i64().unwrap()).collect();
        assert!(frames.windows(2).all(|w| w[1] == w[0] + 1), "{frames:?}");
    }
}

#[test]
fn record_then_replay_the_mcap() {
    let (cmd, data) = (free_port(), free_port());
    let _server = serve("unicast", "4.1", cmd, data);
    let dir = tempfile::tempdir().unwrap();
    let mut args: Vec<String> =
        ["mocap", "record", "--out", "take.mcap", "--count", "100"].map(str::to_string).to_vec();
    args.extend(connect_args("unicast", cmd, data));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let started = Instant::now();
    let out = rpf(dir.path(), &args);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(started.elapsed() < Duration::from_secs(15));
    let path = dir.path().join("take.mcap");
    let rec = rpf_record::read_mocap(&path, UpAxis::Z).unwrap();
    assert_eq!(rec.truncated(), None);
    let frames: Vec<_> = rec.collect();
    assert_eq!(frames.len(), 100);
    assert!(frames.iter().all(|f| f.bodies.len() == 2));
    assert!(frames.last().unwrap().body("cf2").is_some_and(|b| b.valid));
    // The replay (re-decoded from the raw datagrams) equals what `record` decoded live and
    // wrote on /mocap/poses.
    let bytes = std::fs::read(&path).unwrap();
    let live: Vec<String> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == rpf_record::POSES_TOPIC)
        .map(|m| String::from_utf8(m.data.to_vec()).unwrap())
        .collect();
    let replayed: Vec<String> = frames.iter().map(|f| f.to_json().to_string()).collect();
    assert_eq!(replayed, live);
}

#[test]
fn bad_flags_exit_2_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let out =
        rpf(dir.path(), &["mocap", "serve", "--rate", "1000", "--bind", "127.0.0.1:0", "--duration", "0"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("outside 100–360 Hz"));
    let out = rpf(dir.path(), &["mocap", "serve", "--body", "cf1=1,2", "--bind", "127.0.0.1:0"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("--body cf1=1,2"));
    let out = rpf(dir.path(), &["mocap", "listen", "--server", "nowhere"]);
    assert_eq!(out.status.code(), Some(2));
}

/// `rpf mocap serve --fleet`: the default fleet's enabled drones stream where fleet.toml
/// starts them, on the floor.
#[test]
fn serve_the_bodies_of_a_fleet_file() {
    let (cmd, data) = (free_port(), free_port());
    let fleet = concat!(env!("CARGO_MANIFEST_DIR"), "/fleet.toml");
    let child = Command::new(env!("CARGO_BIN_EXE_rpf"))
        .args(["mocap", "serve", "--bind", &format!("127.0.0.1:{cmd}"), "--mode", "unicast"])
        .args(["--data-port", &data.to_string(), "--duration", "20", "--fleet", fleet])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("rpf mocap serve starts");
    let _server = Serve(child);
    let dir = tempfile::tempdir().unwrap();
    let mut args: Vec<String> = ["mocap", "listen", "--count", "3", "--json"].map(str::to_string).to_vec();
    args.extend(connect_args("unicast", cmd, data));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = rpf(dir.path(), &args);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    let frame: serde_json::Value = serde_json::from_str(out.lines().last().unwrap()).unwrap();
    let names: Vec<&str> =
        frame["bodies"].as_array().unwrap().iter().map(|b| b["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["cf1", "cf2", "cf3", "cf4", "cf5", "cf6"], "the enabled drones, in file order");
    let fleet = rpf_fleet::Fleet::load(std::path::Path::new(fleet)).unwrap();
    for (body, drone) in frame["bodies"].as_array().unwrap().iter().zip(fleet.enabled()) {
        let p = &body["pos"];
        assert!((p[0].as_f64().unwrap() - drone.start.x).abs() < 1e-4, "{body} vs {}", drone.name);
        assert!((p[1].as_f64().unwrap() - drone.start.y).abs() < 1e-4 && p[2].as_f64().unwrap().abs() < 1e-6);
    }
}

/// A Motive on loopback that streams every frame twice, from the two sockets a server's
/// frames may come from (its command port and the data port it announces: the same frame by
/// two paths), and once sends SERVERINFO from the data socket instead of its command port.
/// Runs until `stop` is set (or 20 s).
fn duplicating_motive(
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
) -> (u16, std::thread::JoinHandle<u64>) {
    use rpf_mocap::natnet::Version;
    use rpf_sim::motive::{FixedScene, MotiveConfig, MotiveCore, SceneBody};
    use std::net::UdpSocket;
    use std::sync::atomic::Ordering;

    let data = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut config = MotiveConfig::new(Version::V4_1, 200.0, rpf_mocap::Mode::Unicast);
    config.data_port = data.local_addr().unwrap().port();
    let scene = FixedScene(vec![SceneBody::at(1, "cf1", [0.5, -0.25, 1.0])]);
    let mut core = MotiveCore::new(config, Box::new(scene)).unwrap();
    let command = UdpSocket::bind("127.0.0.1:0").unwrap();
    command.set_read_timeout(Some(Duration::from_millis(1))).unwrap();
    let port = command.local_addr().unwrap().port();
    let paths = [command.try_clone().unwrap(), data];
    let thread = std::thread::spawn(move || {
        let start = Instant::now();
        let mut next = Duration::ZERO;
        let mut spoofed = false;
        let mut copies = 0;
        let mut buf = [0u8; 65_536];
        while !stop.load(Ordering::Relaxed) && start.elapsed() < Duration::from_secs(20) {
            if let Ok((n, from)) = command.recv_from(&mut buf) {
                let _ = core.handle_datagram(start.elapsed(), from, &buf[..n]);
            }
            while let Some(reply) = core.poll_reply() {
                command.send_to(&reply.payload, reply.destination).unwrap();
                if !spoofed {
                    // The same SERVERINFO from Motive's address, but not its command port.
                    let info = core.server_info().to_datagram().unwrap();
                    paths[1].send_to(&info, reply.destination).unwrap();
                    spoofed = true;
                }
            }
            while next <= start.elapsed() {
                core.handle_tick(next).unwrap();
                next += core.period();
            }
            while let Some((bytes, destinations)) = core.poll_frame(start.elapsed()) {
                for to in destinations {
                    for path in &paths {
                        path.send_to(&bytes, to).unwrap();
                    }
                    copies += 1;
                }
            }
        }
        copies
    });
    (port, thread)
}

/// Issue 16: the same frames on two paths are printed once each; the copies and the
/// SERVERINFO from the wrong port are counted in the statistics, and the rate is the
/// stream's own.
#[test]
fn listen_prints_each_frame_once_when_it_arrives_twice() {
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let (port, motive) = duplicating_motive(stop.clone());
    let dir = tempfile::tempdir().unwrap();
    let server = format!("127.0.0.1:{port}");
    let args = ["mocap", "listen", "--count", "60", "--json", "--mode", "unicast", "--local", "127.0.0.1"];
    let out = rpf(dir.path(), &[&args[..], &["--server", &server]].concat());
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let copies = motive.join().unwrap();
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    let frames: Vec<i64> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["frame"].as_i64().unwrap())
        .collect();
    assert_eq!(frames.len(), 60);
    assert!(frames.windows(2).all(|w| w[1] == w[0] + 1), "each frame once, in order: {frames:?}");
    assert!(copies >= 60, "the server sent {copies} frames twice");
    // "60 frames, 0 missing (0.0 %), 199.8 Hz; 59 duplicate and 0 older frames dropped; 0 foreign, 1 off-path …"
    let summary = err.lines().last().unwrap();
    let number_before = |what: &str| -> f64 {
        let head = &summary[..summary.find(what).unwrap_or_else(|| panic!("no {what:?} in {summary}"))];
        head.rsplit([' ', ',', ';']).find(|w| !w.is_empty()).unwrap().parse().unwrap()
    };
    assert!(summary.starts_with("60 frames, 0 missing"), "{summary}");
    assert!(number_before(" duplicate") >= 59.0, "{summary}");
    assert_eq!(number_before(" off-path"), 1.0, "{summary}");
    let rate = number_before(" Hz");
    assert!(rate < 300.0, "the 200 Hz stream's rate, not doubled: {summary}");
}
