//! Replay inputs that panicked (issue 16): each is now a typed error naming the file and the
//! line and column or the byte offset, and the good fixtures still replay. The MCAP ones are
//! rpf-record's (`record/tests/integration/mocap_reader_inputs.rs`).

use std::path::{Path, PathBuf};

use rpf_mocap::{MocapError, Recording, UpAxis};

use crate::replay_support;
use replay_support::fixtures;

fn csv_with(dir: &Path, from: &str, to: &str) -> PathBuf {
    let good = std::fs::read_to_string(fixtures().join("motive-csv/take.csv")).unwrap();
    assert!(good.contains(from), "{from}");
    let path = dir.join("take.csv");
    std::fs::write(&path, good.replace(from, to)).unwrap();
    path
}

#[test]
fn regression_16_a_motive_csv_time_of_1e20_is_an_error_naming_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    // Duration::from_secs_f64(1e20) panicked.
    for time in ["1e20", "-0.5", "86400.5", "NaN", "inf"] {
        let path = csv_with(dir.path(), "2,0.016667", &format!("2,{time}"));
        let err = Recording::from_motive_csv(&path, UpAxis::Y).unwrap_err();
        assert!(matches!(err, MocapError::Csv { line: 10, .. }), "{time}: {err}");
        assert!(err.to_string().contains("take.csv:10: column 2"), "{time}: {err}");
    }
    for (frame, why) in [("1e10", "whole number"), ("2.5", "whole number"), ("-3", "whole number")] {
        let path = csv_with(dir.path(), "2,0.016667", &format!("{frame},0.016667"));
        let err = Recording::from_motive_csv(&path, UpAxis::Y).unwrap_err().to_string();
        assert!(err.contains("take.csv:10: column 1") && err.contains(why), "{frame}: {err}");
    }
}

#[test]
fn regression_16_non_finite_or_unrepresentable_csv_coordinates_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let row = "101.000000,1000.000000,-200.000000";
    for (cell, why) in [("NaN", "not a finite number"), ("1e300", "does not fit in a pose")] {
        let path = csv_with(dir.path(), row, &format!("101.000000,{cell},-200.000000"));
        let err = Recording::from_motive_csv(&path, UpAxis::Y).unwrap_err().to_string();
        assert!(err.contains("take.csv:10: column 8") && err.contains(why), "{cell}: {err}");
    }
    let path = csv_with(dir.path(), "0.000000,1.000000,101.000000", "0.000000,7.000000,101.000000");
    let err = Recording::from_motive_csv(&path, UpAxis::Y).unwrap_err().to_string();
    assert!(err.contains("column 6") && err.contains("not a quaternion component"), "{err}");
    // A finite glitch (1e25 m, here 1e28 mm) is the station's to refuse: it knows the arena.
    let path = csv_with(dir.path(), row, "101.000000,1e28,-200.000000");
    let frames: Vec<_> = Recording::from_motive_csv(&path, UpAxis::Y).unwrap().collect();
    let cf1 = frames[2].body("cf1").unwrap();
    assert!(cf1.valid && (cf1.position[2] - 1e25).abs() < 1e20, "{:?}", cf1.position);
}

/// A little-endian pcapng: section header, one Ethernet interface with `if_tsresol =
/// resolution`, one enhanced packet at `ticks`.
fn pcapng(resolution: u8, ticks: u64) -> Vec<u8> {
    let block = |kind: u32, body: &[u8]| {
        let len = (12 + body.len()) as u32;
        let mut b = kind.to_le_bytes().to_vec();
        b.extend_from_slice(&len.to_le_bytes());
        b.extend_from_slice(body);
        b.extend_from_slice(&len.to_le_bytes());
        b
    };
    let mut shb = 0x1A2B_3C4Du32.to_le_bytes().to_vec();
    shb.extend_from_slice(&[1, 0, 0, 0]);
    shb.extend_from_slice(&(-1i64).to_le_bytes());
    let mut idb = vec![1, 0, 0, 0, 0, 0, 1, 0]; // Ethernet, snaplen 65536
    idb.extend_from_slice(&[9, 0, 1, 0, resolution, 0, 0, 0, 0, 0, 0, 0]); // if_tsresol, end
    let mut epb = 0u32.to_le_bytes().to_vec();
    epb.extend_from_slice(&((ticks >> 32) as u32).to_le_bytes());
    epb.extend_from_slice(&(ticks as u32).to_le_bytes());
    epb.extend_from_slice(&4u32.to_le_bytes());
    epb.extend_from_slice(&4u32.to_le_bytes());
    epb.extend_from_slice(&[0; 4]);
    let mut file = block(0x0A0D_0D0A, &shb);
    let idb_at = file.len();
    file.extend(block(1, &idb));
    assert_eq!(file.len() - idb_at, 32);
    file.extend(block(6, &epb));
    file
}

#[test]
fn regression_16_a_base_2_pcapng_timestamp_with_a_large_tick_count_is_an_error_at_its_offset() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.pcapng");
    // Duration::from_secs_f64(u64::MAX as f64 / 2^0) panicked.
    std::fs::write(&path, pcapng(0x80, u64::MAX)).unwrap();
    let err = Recording::from_capture(&path, UpAxis::Z).unwrap_err();
    assert!(matches!(err, MocapError::Malformed { offset: 60, .. }), "{err}");
    assert!(
        err.to_string().contains("t.pcapng: byte 60: timestamp") && err.to_string().contains("2106"),
        "{err}"
    );
    // The same count in microseconds (the default) lies in 586 524 AD: refused too.
    std::fs::write(&path, pcapng(6, u64::MAX)).unwrap();
    assert!(matches!(Recording::from_capture(&path, UpAxis::Z), Err(MocapError::Malformed { .. })));
    // A plausible base-2 time is read: 2^-10 s ticks, 1.7e9 s.
    std::fs::write(&path, pcapng(0x80 | 10, 1_700_000_000 << 10)).unwrap();
    let rec = Recording::from_capture(&path, UpAxis::Z).unwrap();
    assert_eq!((rec.len(), rec.truncated()), (0, None));
}
