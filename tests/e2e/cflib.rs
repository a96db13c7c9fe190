//! Stock cflib (`pip install cflib`) against `rpf sim --serve` (issue 30): cflib's own
//! workflow, `scan_interfaces()` from one socket and then `SyncCrazyflie` from another, takes
//! off and lands a served drone (`tests/cflib/scan_connect_fly.py`). Real time, and it needs
//! Python with cflib: CI's ignored step installs it and sets `RPF_REQUIRE_CFLIB=1`, without
//! which a machine lacking cflib skips the test with a line saying so.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

fn cflib_present() -> bool {
    Command::new("python3")
        .args(["-c", "import cflib"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

#[test]
#[ignore = "real time, needs Python with cflib: CI's ignored step"]
fn stock_cflib_scans_connects_takes_off_and_lands_a_served_drone() {
    if !cflib_present() {
        assert!(
            std::env::var_os("RPF_REQUIRE_CFLIB").is_none(),
            "RPF_REQUIRE_CFLIB is set but cflib is missing"
        );
        eprintln!("skipped: python3 has no cflib (pip install cflib)");
        return;
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    // cflib's scan probes 127.0.0.1:19850-19859, the served fleet's default ports.
    let mut served = Command::new(env!("CARGO_BIN_EXE_rpf"))
        .current_dir(dir.path())
        .args(["sim", root.join("fleet.toml").to_str().unwrap(), "--serve", "--motive", "127.0.0.1:0"])
        .args(["--duration", "120"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("rpf sim --serve starts");
    let mut lines = BufReader::new(served.stdout.take().unwrap()).lines();
    let first_drone = lines.by_ref().map_while(Result::ok).find(|l| l.starts_with("cf1 "));
    let uri = first_drone.and_then(|l| l.split_whitespace().nth(1).map(str::to_owned));
    let uri = uri.expect("the served fleet says where cf1 listens");
    assert_eq!(uri, "udp://127.0.0.1:19850", "cf1 on cflib's first scanned port");
    let script = root.join("tests/cflib/scan_connect_fly.py");
    let mut child = Command::new("python3")
        .arg(&script)
        .arg(&uri)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = std::time::Instant::now() + Duration::from_secs(90);
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if std::time::Instant::now() > deadline {
            let _ = child.kill();
            break child.wait().unwrap();
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let out = child.wait_with_output().unwrap();
    let _ = served.kill();
    let _ = served.wait();
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(status.success(), "{text}");
    assert!(text.contains("PASS scan, connect, take off, land"), "{text}");
}
