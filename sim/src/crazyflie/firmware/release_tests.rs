//! The simulated firmware's ports per release: the supervisor port only from protocol 12,
//! the legacy platform and localization commands in every release, the version channel,
//! no answer to a null, and the SITL build's log TOC.

use super::*;
use crate::crazyflie::{CrazyflieConfig, FlightState};
use rpf_link::codec::supervisor_bits;

fn send(fw: &mut SimFirmware, now_ms: u64, packet: Uplink) -> Vec<Downlink> {
    let mut bytes = Vec::new();
    packet.encode(&mut bytes);
    fw.handle_packet(Duration::from_millis(now_ms), &bytes);
    std::iter::from_fn(|| fw.poll_transmit())
        .map(|b| Downlink::decode(&b).expect("firmware sends valid packets"))
        .collect()
}

fn firmware() -> SimFirmware {
    SimFirmware::new(SimCrazyflie::new(CrazyflieConfig::default(), Vector3::zeros()), 0x01)
}

/// A drone of `build`, booted at the origin.
fn firmware_of(build: &str) -> SimFirmware {
    let config = CrazyflieConfig::with_firmware(build.parse().expect("a known build"));
    SimFirmware::new(SimCrazyflie::new(config, Vector3::zeros()), 0x01)
}

#[test]
fn each_release_reports_its_protocol_and_tag() {
    use crate::crazyflie::FirmwareRelease;
    for release in FirmwareRelease::ALL {
        let mut fw = firmware_of(release.name());
        assert_eq!(
            send(&mut fw, 0, Uplink::GetProtocolVersion),
            [Downlink::ProtocolVersion(release.protocol_version())]
        );
        assert_eq!(
            send(&mut fw, 0, Uplink::GetFirmwareVersion),
            [Downlink::FirmwareVersion(release.tag().try_into().unwrap())]
        );
    }
    // The int32 the firmware writes (`versionCommandProcess`, size 5).
    let mut fw = firmware_of("2025.09");
    let mut bytes = Vec::new();
    Uplink::GetProtocolVersion.encode(&mut bytes);
    fw.handle_packet(Duration::ZERO, &bytes);
    assert_eq!(fw.poll_transmit().unwrap()[1..], [0x00, 10, 0, 0, 0]);
}

#[test]
fn the_supervisor_port_is_ignored_before_protocol_12() {
    let mut old = firmware_of("2025.12.1-brushless");
    let arm = Uplink::Supervisor(SupervisorCommand::Arm { arm: true });
    assert!(send(&mut old, 0, arm.clone()).is_empty(), "no answer");
    assert!(send(&mut old, 0, Uplink::Supervisor(SupervisorCommand::GetStateBitfield)).is_empty());
    assert_eq!(old.counters().unserved, 2);
    assert_eq!(old.drone().supervisor_bits() & supervisor_bits::IS_ARMED, 0, "not armed");
    let mut new = firmware_of("2026.04-brushless");
    assert_eq!(send(&mut new, 0, arm), [Downlink::ArmAck { success: true, armed: true }]);
}

#[test]
fn legacy_arming_and_emergency_stop_work_in_every_release() {
    use crate::crazyflie::FirmwareRelease;
    for release in FirmwareRelease::ALL {
        let mut fw = firmware_of(&format!("{release}-brushless"));
        let answer = send(&mut fw, 0, Uplink::PlatformArm { arm: true });
        assert_eq!(
            answer,
            [Downlink::PlatformEcho(heapless::Vec::from_slice(&[0x01, 1]).unwrap())],
            "{release}"
        );
        fw.handle_timeout(Duration::from_millis(100));
        assert_eq!(fw.drone().supervisor_bits() & 0x000B, 0x000A, "{release}: armed, can fly");
        let takeoff = HighLevel::Takeoff {
            group_mask: 0,
            height_m: 0.5,
            yaw_rad: 0.0,
            use_current_yaw: true,
            duration_s: 1.0,
        };
        assert_eq!(
            send(&mut fw, 100, Uplink::HighLevel(takeoff)),
            [Downlink::HighLevelAck { command: 7, ret: 0 }]
        );
        fw.handle_timeout(Duration::from_millis(1500));
        assert!(send(&mut fw, 1500, Uplink::LegacyEmergencyStop).is_empty());
        fw.handle_timeout(Duration::from_millis(1600));
        assert_eq!(fw.drone().state(), FlightState::Locked, "{release}");
        assert_ne!(fw.drone().supervisor_bits() & supervisor_bits::IS_LOCKED, 0);
    }
}

#[test]
fn an_arming_request_outside_pre_flight_checks_is_answered_with_failure() {
    let mut fw = firmware_of("2024.10-brushless");
    let tumbled = CrazyflieConfig {
        supervisor: Some(crate::crazyflie::SupervisorFault::Tumbled),
        ..CrazyflieConfig::with_firmware("2024.10-brushless".parse().unwrap())
    };
    let mut tumbled = SimFirmware::new(SimCrazyflie::new(tumbled, Vector3::zeros()), 1);
    let refused = [Downlink::PlatformEcho(heapless::Vec::from_slice(&[0x01, 0]).unwrap())];
    assert_eq!(send(&mut tumbled, 0, Uplink::PlatformArm { arm: true }), refused);
    assert_eq!(tumbled.drone().supervisor_bits(), 0x0020);
    let ok = [Downlink::PlatformEcho(heapless::Vec::from_slice(&[0x02, 1]).unwrap())];
    assert_eq!(send(&mut fw, 0, Uplink::PlatformRecoverCrash), ok, "not crashed: recovery succeeds");
}

#[test]
fn a_null_packet_is_never_answered() {
    for bytes in [&[0xFF][..], &[0xF3], &[0xFF, 0x01, 0x01], &[0xF7]] {
        let mut fw = firmware();
        fw.handle_packet(Duration::ZERO, bytes);
        assert!(fw.poll_transmit().is_none(), "{bytes:?}");
    }
}

#[test]
fn the_sitl_build_has_no_pm_log_group() {
    let mut fw = firmware_of("crazysim");
    let [Downlink::TocInfo { count, .. }] = send(&mut fw, 0, Uplink::TocInfo { port: port::LOG })[..] else {
        panic!("log TOC info expected")
    };
    let names: Vec<String> = (0..count)
        .flat_map(|id| send(&mut fw, 0, Uplink::TocItem { port: port::LOG, id }))
        .filter_map(|d| match d {
            Downlink::TocItem { name, .. } => Some(format!("{}.{}", name.group, name.name)),
            _ => None,
        })
        .collect();
    assert!(!names.iter().any(|n| n.starts_with("pm.")), "{names:?}");
    assert!(names.iter().any(|n| n == "supervisor.info"));
    assert!(names.iter().any(|n| n == "stateEstimate.z"));
}
