//! Inputs that are not regular files are refused, and a fleet file is bounded: `rpf check
//! /dev/zero` read until memory ran out, and a FIFO would block the open for ever.

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use crate::station::Running;

/// `rpf` with `args` in `dir`: its exit status and log, within 60 s (it must not hang).
fn run(dir: &Path, args: &[&str]) -> (Option<i32>, String) {
    let (status, log) = Running::start(dir, args).wait(Duration::from_secs(60));
    (status.code(), log)
}

fn mkfifo(path: &Path) -> bool {
    Command::new("mkfifo").arg(path).status().is_ok_and(|s| s.success())
}

#[test]
fn a_device_or_a_fifo_is_refused_naming_the_path_and_nothing_hangs() {
    let dir = tempfile::tempdir().unwrap();
    if Path::new("/dev/zero").exists() {
        let (code, log) = run(dir.path(), &["check", "/dev/zero"]);
        assert_eq!(code, Some(2), "{log}");
        assert!(log.contains("/dev/zero: a character device, not a regular file"), "{log}");
    }
    let fifo = dir.path().join("fleet.toml");
    if mkfifo(&fifo) {
        for command in ["check", "sim"] {
            let (code, log) = run(dir.path(), &[command, fifo.to_str().unwrap()]);
            assert_eq!(code, Some(2), "{command}: {log}");
            assert!(log.contains("fleet.toml: a FIFO (named pipe), not a regular file"), "{command}: {log}");
        }
        // A recording that is a pipe: refused, not waited on.
        let rec = dir.path().join("flight.mcap");
        assert!(mkfifo(&rec));
        let (code, log) = run(dir.path(), &["replay", rec.to_str().unwrap(), "--no-live"]);
        assert_ne!(code, Some(0), "{log}");
        assert!(
            log.contains("flight.mcap") && log.contains("a FIFO (named pipe), not a regular file"),
            "{log}"
        );
    }
}

#[test]
fn a_fleet_file_over_16_mib_is_an_error_not_a_read() {
    let dir = tempfile::tempdir().unwrap();
    let big = dir.path().join("big.toml");
    let mut text = String::from("# padding\n");
    text.push_str(&"#".repeat(17 * 1024 * 1024));
    std::fs::write(&big, text).unwrap();
    let (code, log) = run(dir.path(), &["check", big.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{log}");
    assert!(log.contains("big.toml: 17.0 MiB, more than a fleet file may hold (16.0 MiB)"), "{log}");
}
