//! The reference vectors of `crtp.md` §8, one test each, and decoding of arbitrary bytes.

use super::*;
use proptest::prelude::*;

fn hex(s: &str) -> Vec<u8> {
    s.split_whitespace().map(|b| u8::from_str_radix(b, 16).expect("test vector hex")).collect()
}

fn encoded(packet: &Uplink) -> Vec<u8> {
    let mut out = Vec::new();
    packet.encode(&mut out);
    out
}

/// A cflib vector (header bits 3..2 = 11): our encoder gives exactly these bytes, and
/// decoding them gives the packet back.
fn cflib(packet: Uplink, vector: &str) {
    let bytes = hex(vector);
    assert_eq!(encoded(&packet), bytes, "encoding {packet:?}");
    assert_eq!(Uplink::decode(&bytes), Ok(packet));
}

/// A crazyflie-lib vector (bits 3..2 = 00): same payload, header equal once masked, and
/// decoding the library's bytes gives the packet.
fn crazyflie_lib(packet: Uplink, vector: &str) {
    let bytes = hex(vector);
    let ours = encoded(&packet);
    assert_eq!(ours[0] & 0xF3, bytes[0], "header of {packet:?}");
    assert_eq!(ours[1..], bytes[1..], "payload of {packet:?}");
    assert_eq!(Uplink::decode(&bytes), Ok(packet));
}

fn position(x: f32, y: f32, z: f32, yaw_deg: f32) -> Uplink {
    Uplink::Setpoint(CrtpSetpoint::Position { position_m: [x, y, z], yaw_deg })
}

const IDENTITY: [f32; 4] = [0.0, 0.0, 0.0, 1.0];

fn takeoff(height_m: f32, yaw_rad: f32, use_current_yaw: bool, duration_s: f32) -> Uplink {
    Uplink::HighLevel(HighLevel::Takeoff { group_mask: 0, height_m, yaw_rad, use_current_yaw, duration_s })
}

fn go_to_1_0_half() -> Uplink {
    Uplink::HighLevel(HighLevel::GoTo {
        group_mask: 1,
        relative: false,
        linear: false,
        position_m: [1.0, 0.0, 0.5],
        yaw_rad: 0.0,
        duration_s: 2.0,
    })
}

#[test]
fn cflib_position_setpoint() {
    cflib(position(1.0, 2.0, 0.5, 90.0), "7c 07 00 00 80 3f 00 00 00 40 00 00 00 3f 00 00 b4 42");
}

#[test]
fn cflib_notify_setpoint_stop() {
    cflib(Uplink::NotifySetpointsStop { remain_valid_ms: 0 }, "7d 00 00 00 00 00");
}

#[test]
fn cflib_velocity_world_setpoint() {
    cflib(
        Uplink::Setpoint(CrtpSetpoint::VelocityWorld {
            velocity_mps: [0.1, -0.2, 0.3],
            yaw_rate_deg_s: 10.0,
        }),
        "7c 08 cd cc cc 3d cd cc 4c be 9a 99 99 3e 00 00 20 41",
    );
}

#[test]
fn cflib_hover_setpoint() {
    cflib(
        Uplink::Setpoint(CrtpSetpoint::Hover {
            vx_body_mps: 0.1,
            vy_body_mps: 0.2,
            yaw_rate_deg_s: 5.0,
            z_distance_m: 0.4,
        }),
        "7c 0a cd cc cc 3d cd cc 4c 3e 00 00 a0 40 cd cc cc 3e",
    );
}

#[test]
fn cflib_stop_setpoint() {
    cflib(Uplink::Setpoint(CrtpSetpoint::Stop), "7c 00");
}

#[test]
fn cflib_extpos() {
    cflib(Uplink::ExternalPosition { position_m: [1.0, 2.0, 0.5] }, "6c 00 00 80 3f 00 00 00 40 00 00 00 3f");
}

#[test]
fn cflib_extpose() {
    cflib(
        Uplink::ExternalPose { position_m: [1.0, 2.0, 0.5], quat_xyzw: IDENTITY },
        "6d 08 00 00 80 3f 00 00 00 40 00 00 00 3f 00 00 00 00 00 00 00 00 00 00 00 00 00 00 80 3f",
    );
}

#[test]
fn cflib_takeoff_keeping_yaw() {
    cflib(takeoff(0.5, 0.0, true, 3.0), "8c 07 00 00 00 00 3f 00 00 00 00 01 00 00 40 40");
}

#[test]
fn cflib_takeoff_to_yaw_zero() {
    cflib(takeoff(0.5, 0.0, false, 3.0), "8c 07 00 00 00 00 3f 00 00 00 00 00 00 00 40 40");
}

#[test]
fn cflib_land() {
    let land = Uplink::HighLevel(HighLevel::Land {
        group_mask: 0,
        height_m: 0.0,
        yaw_rad: 0.0,
        use_current_yaw: true,
        duration_s: 2.0,
    });
    cflib(land, "8c 08 00 00 00 00 00 00 00 00 00 01 00 00 00 40");
}

#[test]
fn cflib_go_to() {
    cflib(go_to_1_0_half(), "8c 0c 01 00 00 00 00 80 3f 00 00 00 00 00 00 00 3f 00 00 00 00 00 00 00 40");
}

#[test]
fn cflib_high_level_stop() {
    cflib(Uplink::HighLevel(HighLevel::Stop { group_mask: 0 }), "8c 03 00");
}

#[test]
fn cflib_set_group_mask() {
    cflib(Uplink::HighLevel(HighLevel::SetGroupMask { group_mask: 3 }), "8c 00 03");
}

#[test]
fn crazyflie_lib_position_setpoint() {
    crazyflie_lib(position(1.0, 2.0, 0.5, 90.0), "70 07 00 00 80 3f 00 00 00 40 00 00 00 3f 00 00 b4 42");
}

#[test]
fn crazyflie_lib_notify_setpoint_stop() {
    crazyflie_lib(Uplink::NotifySetpointsStop { remain_valid_ms: 0 }, "71 00 00 00 00 00");
}

#[test]
fn crazyflie_lib_external_position() {
    crazyflie_lib(
        Uplink::ExternalPosition { position_m: [1.0, 2.0, 0.5] },
        "60 00 00 80 3f 00 00 00 40 00 00 00 3f",
    );
}

#[test]
fn crazyflie_lib_external_pose() {
    crazyflie_lib(
        Uplink::ExternalPose { position_m: [1.0, 2.0, 0.5], quat_xyzw: IDENTITY },
        "61 08 00 00 80 3f 00 00 00 40 00 00 00 3f 00 00 00 00 00 00 00 00 00 00 00 00 00 00 80 3f",
    );
}

#[test]
fn crazyflie_lib_take_off() {
    crazyflie_lib(takeoff(0.5, 0.0, true, 3.0), "80 07 00 00 00 00 3f 00 00 00 00 01 00 00 40 40");
}

#[test]
fn crazyflie_lib_go_to() {
    crazyflie_lib(
        go_to_1_0_half(),
        "80 0c 01 00 00 00 00 80 3f 00 00 00 00 00 00 00 3f 00 00 00 00 00 00 00 40",
    );
}

#[test]
fn crazyflie_lib_emergency_stop() {
    crazyflie_lib(Uplink::Supervisor(SupervisorCommand::EmergencyStop), "91 03");
}

#[test]
fn crazyradio_example_take_off_on_channel_3() {
    assert_eq!(
        Uplink::decode(&hex("8f 07 00 00 00 00 3f 00 00 00 00 01 00 00 40 40")),
        Ok(takeoff(0.5, 0.0, true, 3.0))
    );
}

#[test]
fn packed_positions() {
    let items = [
        PackedPosition { id: 1, position_m: [1.0, 2.0, 0.5] },
        PackedPosition { id: 2, position_m: [-1.0, 0.0, 1.25] },
    ];
    let packet = Uplink::PackedPositions(heapless::Vec::from_slice(&items).expect("two items fit"));
    crazyflie_lib(packet.clone(), "62 01 e8 03 d0 07 f4 01 02 18 fc 00 00 e2 04");
    cflib(packet, "6e 01 e8 03 d0 07 f4 01 02 18 fc 00 00 e2 04");
}

#[test]
fn packed_poses() {
    let item = PackedPose { id: 1, position_m: [1.0, 2.0, 0.5], quat_xyzw: IDENTITY };
    let packet = Uplink::PackedPoses(heapless::Vec::from_slice(&[item]).expect("one item fits"));
    crazyflie_lib(packet.clone(), "61 09 01 e8 03 d0 07 f4 01 00 00 00 c0");
    cflib(packet, "6d 09 01 e8 03 d0 07 f4 01 00 00 00 c0");
}

#[test]
fn fixed_packets_of_section_8_4() {
    crazyflie_lib(Uplink::Supervisor(SupervisorCommand::GetStateBitfield), "90 0c");
    crazyflie_lib(Uplink::Supervisor(SupervisorCommand::Arm { arm: true }), "91 01 01");
    crazyflie_lib(Uplink::Supervisor(SupervisorCommand::EmergencyStopWatchdog), "91 04");
    crazyflie_lib(Uplink::GetProtocolVersion, "d1 00");
    crazyflie_lib(Uplink::LinkServiceSource, "f1 00");
}

/// The ports a release before protocol 12 has (firmware.md): arming on the platform port,
/// the emergency stop and its keepalive on the localization port, as cflib sends them.
#[test]
fn legacy_command_ports() {
    cflib(Uplink::PlatformArm { arm: true }, "dc 01 01");
    cflib(Uplink::PlatformArm { arm: false }, "dc 01 00");
    cflib(Uplink::PlatformRecoverCrash, "dc 02");
    cflib(Uplink::LegacyEmergencyStop, "6d 03");
    cflib(Uplink::LegacyEmergencyStopWatchdog, "6d 04");
    cflib(Uplink::GetFirmwareVersion, "dd 01");
    // The legacy stop is not the supervisor port's: a model of a release tells them apart.
    assert_ne!(Uplink::decode(&hex("6d 03")), Ok(Uplink::Supervisor(SupervisorCommand::EmergencyStop)));
}

/// The firmware answers the protocol version as an int32 (`versionCommandProcess`: size 5)
/// and the release tag without a NUL; a platform command comes back as it went.
#[test]
fn version_answers_as_the_firmware_sends_them() {
    assert_eq!(Downlink::decode(&hex("d1 00 0a 00 00 00")), Ok(Downlink::ProtocolVersion(10)));
    assert_eq!(Downlink::decode(&hex("d1 00 0c")), Ok(Downlink::ProtocolVersion(12)));
    assert!(Downlink::decode(&hex("d1 00 0c 00")).is_err());
    let tag = Downlink::decode(&hex("d1 01 32 30 32 35 2e 30 39"));
    assert_eq!(tag, Ok(Downlink::FirmwareVersion("2025.09".try_into().unwrap())));
    let mut out = Vec::new();
    Downlink::ProtocolVersion(7).encode(&mut out);
    assert_eq!(out[1..], [0x00, 7, 0, 0, 0]);
    let echo = Downlink::decode(&hex("d0 01 01"));
    assert_eq!(echo, Ok(Downlink::PlatformEcho(heapless::Vec::from_slice(&[1, 1]).unwrap())));
}

#[test]
fn handshake_requests_of_section_9() {
    crazyflie_lib(Uplink::TocInfo { port: port::LOG }, "50 03");
    crazyflie_lib(Uplink::TocInfo { port: port::PARAM }, "20 03");
    crazyflie_lib(Uplink::MemoryCount, "40 01");
    crazyflie_lib(Uplink::LogControl(LogControl::Reset), "51 05");
    crazyflie_lib(Uplink::TocItem { port: port::LOG, id: 0x0102 }, "50 02 02 01");
}

#[test]
fn null_probe_and_its_answer() {
    assert_eq!(Uplink::decode(&[0xFF]), Ok(Uplink::Null(heapless::Vec::new())));
    assert_eq!(Uplink::decode(&[0xF3, 1]).map(|p| matches!(p, Uplink::Null(_))), Ok(true));
    assert_eq!(Downlink::decode(&[0xF7]), Ok(Downlink::Null));
    let mut out = Vec::new();
    Downlink::Null.encode(&mut out);
    assert_eq!(out, [0xFF]);
}

#[test]
fn downlink_round_trips() {
    let name = TocItemName::parse("pm.vbat").expect("fits");
    let packets = [
        Downlink::ProtocolVersion(12),
        Downlink::LinkServiceSource("Bitcraze Crazyflie".try_into().expect("fits")),
        Downlink::TocInfo { port: port::LOG, count: 9, crc: 0xDEAD_BEEF, log_limits: Some((16, 128)) },
        Downlink::TocInfo { port: port::PARAM, count: 3, crc: 7, log_limits: None },
        Downlink::TocItem { port: port::LOG, id: 4, item_type: 7, name },
        Downlink::MemoryCount(0),
        Downlink::LogControlAck { command: 5, block: 0, error: 0 },
        Downlink::LogData {
            block: 1,
            timestamp_ms: 0x12_3456,
            values: heapless::Vec::from_slice(&[1, 2]).unwrap(),
        },
        Downlink::ParamValue { id: 2, status: 0, value: heapless::Vec::from_slice(&[1]).unwrap() },
        Downlink::ParamWritten { id: 2, value: heapless::Vec::from_slice(&[0, 0, 128, 63]).unwrap() },
        Downlink::HighLevelAck { command: 7, ret: 0 },
        Downlink::ArmAck { success: true, armed: true },
        Downlink::RecoverAck { success: true, recovered: false },
        Downlink::StateBitfield(supervisor_bits::IS_ARMED | supervisor_bits::IS_FLYING),
        Downlink::Echo(heapless::Vec::from_slice(&[0xAA; 30]).unwrap()),
    ];
    for packet in packets {
        let mut out = Vec::new();
        packet.encode(&mut out);
        assert!(out.len() <= MAX_PACKET, "{packet:?}");
        assert_eq!(Downlink::decode(&out), Ok(packet));
    }
    assert_eq!(Downlink::decode(&hex("d1 00 0c")), Ok(Downlink::ProtocolVersion(12)));
}

#[test]
fn uplink_round_trips() {
    let variables = heapless::Vec::from_slice(&[LogVariable { log_type: 7, id: 3 }]).unwrap();
    let packets = [
        Uplink::LogControl(LogControl::CreateBlock { block: 0, variables: heapless::Vec::new() }),
        Uplink::LogControl(LogControl::AppendBlock { block: 0, variables }),
        Uplink::LogControl(LogControl::StartBlock { block: 0, period_10ms: 10 }),
        Uplink::LogControl(LogControl::StopBlock { block: 0 }),
        Uplink::LogControl(LogControl::DeleteBlock { block: 0 }),
        Uplink::ParamRead { id: 513 },
        Uplink::ParamWrite { id: 1, value: heapless::Vec::from_slice(&[1]).unwrap() },
        Uplink::Supervisor(SupervisorCommand::RecoverCrash),
        Uplink::Supervisor(SupervisorCommand::Arm { arm: false }),
        Uplink::Echo(heapless::Vec::from_slice(&[1, 2, 3]).unwrap()),
    ];
    for packet in packets {
        assert_eq!(Uplink::decode(&encoded(&packet)), Ok(packet));
    }
}

#[test]
fn errors_name_what_and_where() {
    assert_eq!(Uplink::decode(&[]), Err(DecodeError::Empty));
    assert_eq!(Uplink::decode(&[0x7C; 32]), Err(DecodeError::TooLong { len: 32 }));
    assert_eq!(
        Uplink::decode(&hex("7c 07 00 00")),
        Err(DecodeError::Length { what: "setpoint of four floats", expected: 18, got: 4 })
    );
    assert_eq!(
        Uplink::decode(&hex("7c 63")),
        Err(DecodeError::UnknownKind { port: 7, channel: 0, kind: 0x63, offset: 1 })
    );
    assert_eq!(Uplink::decode(&hex("a0 00")), Err(DecodeError::UnknownChannel { port: 10, channel: 0 }));
    let bad_bool = hex("8c 07 00 00 00 00 3f 00 00 00 00 02 00 00 40 40");
    assert_eq!(
        Uplink::decode(&bad_bool),
        Err(DecodeError::Field { what: "high-level takeoff or land", offset: 11, value: 2 })
    );
    assert!(Uplink::decode(&hex("62 01 e8 03")).is_err(), "a partial packed item is refused");
    let message = Uplink::decode(&hex("7c 07 00 00")).unwrap_err().to_string();
    assert_eq!(message, "setpoint of four floats needs 18 bytes (header included), got 4");
}

#[test]
fn a_toc_item_too_long_for_a_packet_is_refused_when_named() {
    assert!(TocItemName::parse("stabilizer.estimator").is_some());
    assert!(TocItemName::parse("a_very_long_group_name.and_a_long_name").is_none());
    assert!(TocItemName::parse("nodot").is_none());
}

proptest! {
    #[test]
    fn decoding_arbitrary_bytes_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..40)) {
        let _ = Uplink::decode(&bytes);
        let _ = Downlink::decode(&bytes);
    }

    /// Whatever decodes re-encodes to a packet that decodes to the same value: no packet
    /// is accepted that the codec could not also produce.
    #[test]
    fn decoded_packets_re_encode(port in 0u8..16, channel in 0u8..4, payload in proptest::collection::vec(any::<u8>(), 0..31)) {
        let mut bytes = vec![(port << 4) | channel];
        bytes.extend_from_slice(&payload);
        if let Ok(packet) = Uplink::decode(&bytes) {
            let mut out = Vec::new();
            packet.encode(&mut out);
            prop_assert!(out.len() <= MAX_PACKET);
            let again = Uplink::decode(&out);
            // Floats that are NaN compare unequal; compare the bytes instead.
            let mut twice = Vec::new();
            again.expect("re-encoded packet decodes").encode(&mut twice);
            prop_assert_eq!(out, twice);
        }
        if let Ok(packet) = Downlink::decode(&bytes) {
            let mut out = Vec::new();
            packet.encode(&mut out);
            prop_assert!(Downlink::decode(&out).is_ok());
        }
    }
}
