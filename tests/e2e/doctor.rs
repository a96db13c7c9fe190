//! `rpf doctor`: on this machine (no Crazyradio, often no USB at all) against a simulated
//! Motive every check is one line and nothing panics; against a served fleet (`rpf sim
//! --serve`: drones over UDP and its simulated Motive) every check passes. And `rpf fly`
//! without USB is one clear line, never the USB layer's panics.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};

use crate::fly_udp::{default_fleet, fleet_at, serve};
use crate::{rpf, stderr};

/// The default fleet with Motive at `127.0.0.1:port`, unicast, as `dir/lab.toml`.
fn lab_fleet(dir: &Path, port: u16, edit: impl Fn(String) -> String) -> std::path::PathBuf {
    let text = default_fleet()
        .replace("server = \"192.168.1.10\"", &format!("server = \"127.0.0.1\"\ncommand_port = {port}"))
        .replace("local_interface = \"192.168.1.20\"", "local_interface = \"127.0.0.1\"");
    let path = dir.join("lab.toml");
    std::fs::write(&path, edit(text)).unwrap();
    path
}

/// Each line of the doctor's report: a status word, what was checked, what was found.
fn lines(out: &str) -> Vec<(&str, &str)> {
    out.lines()
        .map(|l| {
            let (status, rest) = l.split_once(' ').unwrap_or((l, ""));
            assert!(["ok", "FAIL", "skip", "warn"].contains(&status), "not a check line: {l}");
            (status, rest.trim_start())
        })
        .collect()
}

#[test]
fn without_radios_each_check_is_one_line_and_motive_and_its_bodies_are_checked() {
    let dir = tempfile::tempdir().unwrap();
    // The simulated Motive streams the fleet's bodies at their starts.
    let bodies = lab_fleet(dir.path(), 1510, |t| t);
    let mut motive = Command::new(env!("CARGO_BIN_EXE_rpf"))
        .args(["mocap", "serve", "--bind", "127.0.0.1:0", "--mode", "unicast", "--duration", "120"])
        .args(["--fleet", bodies.to_str().unwrap()])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let first = BufReader::new(motive.stderr.take().unwrap()).lines().next().unwrap().unwrap();
    let addr = first.strip_prefix("simulated Motive on ").and_then(|r| r.split(':').nth(1)).unwrap();
    let port: u16 = addr.parse().unwrap();
    // cf2's body is named otherwise in the fleet than in Motive.
    let fleet = lab_fleet(dir.path(), port, |t| {
        t.replacen("name = \"cf2\"", "name = \"cf2\"\nrigid_body = \"CF2\"", 1)
    });
    let o = rpf(dir.path(), &["doctor", fleet.to_str().unwrap(), "--timeout", "20"]);
    let _ = motive.kill();
    let _ = motive.wait();
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    let err = stderr(&o);
    assert!(!err.contains("panicked") && !out.contains("panicked"), "{out}\n{err}");
    assert_eq!(o.status.code(), Some(1), "{out}\n{err}");
    let checks = lines(&out);
    assert!(checks[0].0 == "ok" && checks[0].1.ends_with("lab.toml checks"), "{out}");
    // No Crazyradio here: the radios fail (no USB, or no dongle), and the drones behind them
    // are skipped, one line each.
    let radios: Vec<_> = checks.iter().filter(|(_, w)| w.starts_with("radio")).collect();
    assert!(!radios.is_empty() && radios.iter().all(|(s, _)| *s == "FAIL"), "{out}");
    assert_eq!(checks.iter().filter(|(s, w)| *s == "skip" && w.contains(" radio://")).count(), 6, "{out}");
    let motive_line = checks.iter().find(|(_, w)| w.starts_with("Motive 127.0.0.1:")).unwrap();
    assert_eq!(motive_line.0, "ok", "{out}");
    let streaming = checks.iter().find(|(_, w)| w.starts_with("streaming:")).unwrap();
    assert!(streaming.0 != "FAIL" && streaming.1.contains("120 Hz"), "{out}");
    let bodies: Vec<_> = checks.iter().filter(|(_, w)| w.contains(" rigid body ")).collect();
    assert_eq!(bodies.len(), 6, "{out}");
    for (status, what) in &bodies {
        if what.starts_with("cf2 ") {
            assert_eq!(*status, "FAIL", "{out}");
            assert!(what.contains("Motive streams \"cf2\": names must match exactly"), "{out}");
        } else {
            assert!(*status == "ok" && what.contains("0.00 m from its start"), "{out}");
        }
    }
}

#[test]
fn a_served_fleet_passes_every_check() {
    let dir = tempfile::tempdir().unwrap();
    let served = serve(dir.path());
    let fleet = fleet_at(dir.path(), &served, &default_fleet());
    let o = rpf(dir.path(), &["doctor", fleet.to_str().unwrap(), "--timeout", "30"]);
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success(), "{out}\n{}", stderr(&o));
    let checks = lines(&out);
    // The fleet, the radios (none needed), six drones, Motive, its stream, six bodies.
    assert_eq!(checks.len(), 16, "{out}");
    for (status, what) in &checks {
        // A loaded machine may lose frames of the loopback stream (a warning, not a failure).
        assert!(*status == "ok" || (*status == "warn" && what.starts_with("streaming")), "{out}");
    }
    let drones: Vec<_> = checks.iter().filter(|(_, w)| w.contains(" udp://127.0.0.1:")).collect();
    assert_eq!(drones.len(), 6, "{out}");
    assert!(drones.iter().all(|(_, w)| w.contains("reachable, firmware 2026.08 (protocol 12)")), "{out}");
}

#[test]
fn fly_without_usb_is_one_line_and_no_panic() {
    if rpf_link::client::usb::check().is_ok() {
        eprintln!("libusb starts here: `rpf fly` would look for a Crazyradio; nothing to check");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let fleet = lab_fleet(dir.path(), 1510, |t| t);
    let o = rpf(dir.path(), &["fly", fleet.to_str().unwrap()]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(!err.contains("panicked") && !err.contains("unwrap"), "{err}");
    let usb: Vec<&str> = err.lines().filter(|l| l.contains("USB unavailable")).collect();
    assert_eq!(usb.len(), 1, "{err}");
    assert!(usb[0].starts_with("error: ") && usb[0].contains("udev rule"), "{err}");
}
