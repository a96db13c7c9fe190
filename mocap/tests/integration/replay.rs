//! Replay sources: the real pcapng capture, a Motive CSV export. (Recording a simulated
//! Motive to MCAP and replaying it: rpf-record's
//! `record/tests/integration/motive_record.rs`.)

use std::path::{Path, PathBuf};

use rpf_mocap::{PoseFrame, Recording, UpAxis};

fn capture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/natnet-motive21/raw/traffic.pcapng")
}

#[test]
fn pcapng_gives_518_consecutive_frames_of_racequad() {
    let rec = Recording::from_capture(&capture(), UpAxis::Y).unwrap();
    assert_eq!(rec.truncated(), None);
    assert_eq!(rec.counters().decode_errors, 0);
    let span = rec.duration().as_secs_f64();
    assert!((span - 4.3).abs() < 0.05, "recorded span {span} s");
    let frames: Vec<PoseFrame> = rec.collect();
    assert_eq!(frames.len(), 518);
    assert_eq!(frames[0].frame_number, 162_734);
    for pair in frames.windows(2) {
        assert_eq!(pair[1].frame_number, pair[0].frame_number + 1);
        assert!(pair[1].received >= pair[0].received);
    }
    for f in &frames {
        assert_eq!(f.bodies.len(), 1);
        let b = &f.bodies[0];
        assert!(b.id == 2 && b.valid, "frame {}", f.frame_number);
        // Y-up in the capture, Z-up out: the still body sits ~1.447 m up.
        assert!((b.position[2] - 1.447).abs() < 0.01, "{:?}", b.position);
    }
    // MODELDEF is in the capture, after the first frames: from then on the body is named.
    let first_named = frames.iter().position(|f| f.body("RaceQuad").is_some()).expect("named after MODELDEF");
    assert!(frames[first_named..].iter().all(|f| f.body("RaceQuad").is_some()));
    // Motive's latency in the capture: 5.41 ms mean (natnet.md §6).
    let mean = frames.iter().map(|f| f.server_latency.unwrap()).sum::<f64>() / frames.len() as f64;
    assert!((mean - 0.00541).abs() < 0.0002, "{mean}");
}

#[test]
fn cut_captures_give_a_prefix_and_never_panic() {
    let bytes = std::fs::read(capture()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let all: Vec<i32> =
        Recording::from_capture(&capture(), UpAxis::Z).unwrap().map(|f| f.frame_number).collect();
    for cut in (0..bytes.len()).step_by(4_999).chain([bytes.len() - 1]) {
        let path = dir.path().join("cut.pcapng");
        std::fs::write(&path, &bytes[..cut]).unwrap();
        let Ok(rec) = Recording::from_capture(&path, UpAxis::Z) else { continue };
        if cut > 1_000 {
            assert!(rec.truncated().is_some(), "cut at {cut}");
        }
        let got: Vec<i32> = rec.map(|f| f.frame_number).collect();
        assert_eq!(got[..], all[..got.len()], "cut at {cut}");
    }
}

fn csv_fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/motive-csv/take.csv")
}

#[test]
fn motive_csv_export_gives_named_z_up_frames_in_metres() {
    let rec = Recording::from_motive_csv(&csv_fixture(), UpAxis::Y).unwrap();
    let frames: Vec<PoseFrame> = rec.collect();
    assert_eq!(frames.iter().map(|f| f.frame_number).collect::<Vec<_>>(), [0, 1, 2, 3]);
    assert!((frames[3].timestamp - 0.025).abs() < 1e-9);
    let cf1 = frames[1].body("cf1").unwrap();
    // Y-up mm (100.5, 1000, -200) → Z-up m (0.1005, 0.2, 1.0).
    assert_eq!((cf1.id, cf1.valid), (1, true));
    for (a, b) in cf1.position.iter().zip([0.1005, 0.2, 1.0]) {
        assert!((a - b).abs() < 1e-6, "{:?}", cf1.position);
    }
    assert!((cf1.mean_marker_error - 0.00000021).abs() < 1e-9);
    // The marker columns are skipped: two bodies only.
    assert_eq!(frames[0].bodies.len(), 2);
    // Empty cells: cf2 untracked in frame 1 only.
    let valid: Vec<bool> = frames.iter().map(|f| f.body("cf2").unwrap().valid).collect();
    assert_eq!(valid, [true, false, true, true]);
    // 90° about Motive's Y (up) is 90° about Z in the Z-up world: q = (0, 0, 0.7071, 0.7071).
    let q = frames[0].body("cf2").unwrap().orientation;
    assert!(
        q[0].abs() < 1e-6 && q[1].abs() < 1e-6 && (q[2] - std::f32::consts::FRAC_1_SQRT_2).abs() < 1e-5,
        "{q:?}"
    );
}

#[test]
fn bad_motive_csv_names_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let good = std::fs::read_to_string(csv_fixture()).unwrap();
    let path = dir.path().join("bad.csv");
    std::fs::write(&path, good.replace("2,0.016667", "2,zero")).unwrap();
    let err = Recording::from_motive_csv(&path, UpAxis::Y).unwrap_err().to_string();
    assert!(err.contains("bad.csv:10:") && err.contains("`zero` is not a number"), "{err}");
    std::fs::write(&path, good.replace("Quaternion", "XYZ")).unwrap();
    let err = Recording::from_motive_csv(&path, UpAxis::Y).unwrap_err().to_string();
    assert!(err.contains("Rotation Type XYZ"), "{err}");
    std::fs::write(&path, "Format Version,1.23\n").unwrap();
    assert!(Recording::from_motive_csv(&path, UpAxis::Y).is_err());
}
