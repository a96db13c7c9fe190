use std::sync::Arc;
use std::time::Duration;

use rpf_fleet::Fleet;
use rpf_link::client::usb::{RadioPresent, UsbUnavailable};
use rpf_mocap::PoseFrame;

use super::*;

fn fleet() -> Fleet {
    Fleet::from_toml(include_str!("../../../fleet.toml"), "fleet.toml").unwrap()
}

fn frame(n: i32, t: f64, bodies: Vec<rpf_mocap::BodyPose>) -> PoseFrame {
    PoseFrame {
        frame_number: n,
        timestamp: t,
        mid_exposure: None,
        server_latency: None,
        received: Duration::ZERO,
        models_changed: false,
        bodies,
    }
}

fn body(id: i32, name: &str, x: f32, y: f32) -> rpf_mocap::BodyPose {
    rpf_mocap::BodyPose {
        id,
        name: Some(Arc::from(name)),
        position: [x, y, 0.0],
        orientation: [0.0, 0.0, 0.0, 1.0],
        valid: true,
        mean_marker_error: 0.0,
    }
}

#[test]
fn the_rate_is_the_cameras_and_a_wrong_one_fails_naming_the_key() {
    let at = |hz: f64, keep: i32| {
        (0..120).filter(|n| n % keep == 0).map(|n| frame(n, f64::from(n) / hz, vec![])).collect::<Vec<_>>()
    };
    assert_eq!(rate_check(&at(120.0, 1), 120.0).status, Status::Ok);
    let slow = rate_check(&at(100.0, 1), 120.0);
    assert_eq!(slow.status, Status::Fail);
    assert!(slow.detail.starts_with("100 Hz") && slow.detail.contains("rate_hz = 120"), "{slow}");
    let lossy = rate_check(&at(120.0, 2), 120.0);
    assert_eq!(lossy.status, Status::Warn, "{lossy}");
    assert!(lossy.detail.contains("50 % of frames"), "{lossy}");
    assert_eq!(rate_check(&[], 120.0).status, Status::Fail);
}

#[test]
fn bodies_are_found_by_name_placed_at_their_start_and_near_names_are_named() {
    let f = fleet();
    let mut bodies: Vec<_> = f
        .enabled()
        .enumerate()
        .map(|(i, d)| body(i as i32 + 1, &d.name, d.start.x as f32, d.start.y as f32))
        .collect();
    assert!(body_checks(&f, Some(&frame(1, 0.0, bodies.clone()))).iter().all(|c| c.status == Status::Ok));
    bodies[0].name = Some(Arc::from("CF1"));
    bodies[1].position[0] += 1.0;
    bodies[2].valid = false;
    let checks = body_checks(&f, Some(&frame(1, 0.0, bodies)));
    assert_eq!(checks[0].status, Status::Fail);
    assert!(checks[0].detail.contains("Motive streams \"CF1\": names must match exactly"), "{}", checks[0]);
    assert!(checks[1].detail.contains("more than start_tolerance"), "{}", checks[1]);
    assert!(checks[2].detail.contains("not tracked"), "{}", checks[2]);
    assert!(checks[3..].iter().all(|c| c.status == Status::Ok));
}

#[test]
fn radios_missing_denied_or_without_usb_fail_with_the_fix() {
    let f = fleet();
    let none = radio_checks(&f, Some(&Err(UsbUnavailable { reason: "Input/Output Error".into() })));
    assert_eq!(none.len(), 1);
    assert!(
        none[0].to_string().starts_with("FAIL radios: USB unavailable") && none[0].detail.contains("udev")
    );
    let denied = RadioPresent { index: 0, bus: 1, address: 4, access: Err("Access: Access denied".into()) };
    let checks = radio_checks(&f, Some(&Ok(vec![denied])));
    assert_eq!(checks.len(), 2);
    assert!(checks[0].detail.contains("may not open it") && checks[0].detail.contains("99-bitcraze.rules"));
    assert!(checks[1].detail.starts_with("no Crazyradio at index 1 (1 of USB"), "{}", checks[1]);
    let ok = |index| RadioPresent { index, bus: 1, address: 4, access: Ok(()) };
    assert!(radio_checks(&f, Some(&Ok(vec![ok(0), ok(1)]))).iter().all(|c| c.status == Status::Ok));
    assert_eq!(radio_checks(&f, None)[0].status, Status::Ok);
}

#[test]
fn a_check_is_one_line() {
    let c = Check::new(Status::Fail, "cf1", "a\nb");
    assert_eq!(c.to_string(), "FAIL cf1: a b");
}

#[test]
fn a_fleet_file_that_does_not_check_fails_with_its_error_count() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("fleet.toml");
    std::fs::write(&path, include_str!("../../../fleet.toml")).unwrap();
    let (check, fleet) = fleet_check(&path);
    assert_eq!(check.status, Status::Ok, "{check}");
    assert!(fleet.is_some());
    std::fs::write(&path, "[planner]\nrate_hz = \"fast\"\n").unwrap();
    let (check, fleet) = fleet_check(&path);
    assert_eq!(check.status, Status::Fail, "{check}");
    assert!(check.detail.contains("error") && check.detail.contains("rpf check"), "{check}");
    assert!(fleet.is_none());
    let (missing, _) = fleet_check(&dir.path().join("none.toml"));
    assert_eq!(missing.status, Status::Fail, "{missing}");
}
