//! The simulated firmware's CRTP behaviour, packet in and packets out, in virtual time.

use super::*;
use crate::crazyflie::{CrazyflieConfig, FlightState};
use rpf_link::codec::{PackedPosition, supervisor_bits};

fn firmware() -> SimFirmware {
    SimFirmware::new(SimCrazyflie::new(CrazyflieConfig::default(), Vector3::zeros()), 0x01)
}

fn send(fw: &mut SimFirmware, now_ms: u64, packet: Uplink) -> Vec<Downlink> {
    let mut bytes = Vec::new();
    packet.encode(&mut bytes);
    fw.handle_packet(Duration::from_millis(now_ms), &bytes);
    std::iter::from_fn(|| fw.poll_transmit())
        .map(|b| Downlink::decode(&b).expect("firmware sends valid packets"))
        .collect()
}

#[test]
fn it_answers_the_handshake() {
    let mut fw = firmware();
    assert_eq!(send(&mut fw, 0, Uplink::GetProtocolVersion), [Downlink::ProtocolVersion(12)]);
    assert_eq!(send(&mut fw, 0, Uplink::MemoryCount), [Downlink::MemoryCount(0)]);
    assert_eq!(
        send(&mut fw, 0, Uplink::LogControl(LogControl::Reset)),
        [Downlink::LogControlAck { command: 5, block: 0, error: 0 }]
    );
    let [Downlink::TocInfo { count, log_limits: Some(_), .. }] =
        send(&mut fw, 0, Uplink::TocInfo { port: port::LOG })[..]
    else {
        panic!("log TOC info expected")
    };
    assert_eq!(usize::from(count), LOG_TOC.len());
    let item = send(&mut fw, 0, Uplink::TocItem { port: port::LOG, id: 0 });
    let [Downlink::TocItem { ref name, item_type: 7, .. }] = item[..] else { panic!("{item:?}") };
    assert_eq!((name.group.as_str(), name.name.as_str()), ("pm", "vbat"));
    assert!(send(&mut fw, 0, Uplink::TocItem { port: port::PARAM, id: 999 }).is_empty());
}

#[test]
fn a_log_block_streams_at_its_period() {
    let mut fw = firmware();
    let vars = [LogVariable { log_type: 7, id: 0 }, LogVariable { log_type: 2, id: 2 }];
    let create = LogControl::CreateBlock { block: 3, variables: heapless::Vec::from_slice(&vars).unwrap() };
    assert_eq!(
        send(&mut fw, 0, Uplink::LogControl(create)),
        [Downlink::LogControlAck { command: 6, block: 3, error: 0 }]
    );
    let start = LogControl::StartBlock { block: 3, period_10ms: 10 };
    assert_eq!(send(&mut fw, 0, Uplink::LogControl(start)).len(), 1);
    fw.handle_timeout(Duration::from_millis(250));
    let samples: Vec<_> = std::iter::from_fn(|| fw.poll_transmit()).collect();
    assert_eq!(samples.len(), 3, "at 0, 100 and 200 ms");
    let Ok(Downlink::LogData { block: 3, timestamp_ms: 200, values }) = Downlink::decode(&samples[2]) else {
        panic!("log data expected")
    };
    let vbat = f32::from_le_bytes(values[..4].try_into().unwrap());
    assert!((vbat - 4.2).abs() < 0.01, "{vbat}");
    assert_eq!(fw.poll_timeout(), Some(Duration::from_millis(300)));
}

#[test]
fn log_errors_use_the_firmware_errnos() {
    let mut fw = firmware();
    let bad = LogControl::AppendBlock { block: 9, variables: heapless::Vec::new() };
    assert_eq!(
        send(&mut fw, 0, Uplink::LogControl(bad)),
        [Downlink::LogControlAck { command: 7, block: 9, error: ENOENT }]
    );
    let create = LogControl::CreateBlock { block: 1, variables: heapless::Vec::new() };
    send(&mut fw, 0, Uplink::LogControl(create.clone()));
    assert_eq!(
        send(&mut fw, 0, Uplink::LogControl(create)),
        [Downlink::LogControlAck { command: 6, block: 1, error: EEXIST }]
    );
    let wrong_type = LogControl::AppendBlock {
        block: 1,
        variables: heapless::Vec::from_slice(&[LogVariable { log_type: 1, id: 0 }]).unwrap(),
    };
    assert_eq!(
        send(&mut fw, 0, Uplink::LogControl(wrong_type)),
        [Downlink::LogControlAck { command: 7, block: 1, error: EINVAL }]
    );
}

#[test]
fn params_read_write_and_side_effects() {
    let mut fw = firmware();
    let write =
        Uplink::ParamWrite { id: 4, value: heapless::Vec::from_slice(&0.002f32.to_le_bytes()).unwrap() };
    let [Downlink::ParamWritten { id: 4, ref value }] = send(&mut fw, 0, write)[..] else { panic!() };
    assert_eq!(value[..], 0.002f32.to_le_bytes());
    assert!((fw.param("locSrv.extPosStdDev").unwrap() - 0.002).abs() < 1e-9);
    let [Downlink::ParamValue { id: 0, status: 0, ref value }] =
        send(&mut fw, 0, Uplink::ParamRead { id: 0 })[..]
    else {
        panic!()
    };
    assert_eq!(value[..], [2]);
    let read_only = Uplink::ParamWrite { id: 8, value: heapless::Vec::from_slice(&[1]).unwrap() };
    let [Downlink::ParamWritten { ref value, .. }] = send(&mut fw, 0, read_only)[..] else { panic!() };
    assert_eq!(value[..], [0], "read-only param unchanged");
    send(&mut fw, 0, Uplink::ParamWrite { id: 2, value: heapless::Vec::from_slice(&[1]).unwrap() });
    assert_eq!(fw.drone().state(), FlightState::Locked, "stabilizer.stop is an emergency stop");
}

#[test]
fn packed_positions_reach_only_the_drone_with_that_id() {
    let mut fw = firmware();
    let items = [
        PackedPosition { id: 2, position_m: [5.0, 0.0, 0.0] },
        PackedPosition { id: 1, position_m: [0.2, 0.0, 0.0] },
    ];
    send(&mut fw, 0, Uplink::PackedPositions(heapless::Vec::from_slice(&items).unwrap()));
    assert!((fw.drone().estimate().x - 0.1).abs() < 1e-6, "half of the 0.2 m innovation");
}

#[test]
fn high_level_commands_are_answered_and_flown() {
    let mut fw = firmware();
    let takeoff = HighLevel::Takeoff {
        group_mask: 0,
        height_m: 0.5,
        yaw_rad: 0.0,
        use_current_yaw: true,
        duration_s: 1.0,
    };
    assert_eq!(send(&mut fw, 0, Uplink::HighLevel(takeoff)), [Downlink::HighLevelAck { command: 7, ret: 0 }]);
    fw.handle_timeout(Duration::from_millis(2000));
    assert!((fw.drone().position().z - 0.5).abs() < 0.01);
    let other_group = HighLevel::Land {
        group_mask: 2,
        height_m: 0.0,
        yaw_rad: 0.0,
        use_current_yaw: true,
        duration_s: 1.0,
    };
    send(&mut fw, 2000, Uplink::HighLevel(HighLevel::SetGroupMask { group_mask: 1 }));
    send(&mut fw, 2000, Uplink::HighLevel(other_group));
    assert_eq!(fw.drone().state(), FlightState::Flying, "not addressed");
    let [Downlink::StateBitfield(bits)] =
        send(&mut fw, 2000, Uplink::Supervisor(SupervisorCommand::GetStateBitfield))[..]
    else {
        panic!()
    };
    assert_ne!(bits & supervisor_bits::IS_FLYING, 0);
}

#[test]
fn garbage_is_counted_not_fatal() {
    let mut fw = firmware();
    fw.handle_packet(Duration::ZERO, &[]);
    fw.handle_packet(Duration::ZERO, &[0x7C, 0x63]);
    assert_eq!(fw.counters().undecodable, 2);
    assert!(fw.poll_transmit().is_none());
}

#[test]
fn velocity_and_hover_setpoints_move_the_drone() {
    let mut fw = firmware();
    let takeoff = HighLevel::Takeoff {
        group_mask: 0,
        height_m: 1.0,
        yaw_rad: 0.0,
        use_current_yaw: true,
        duration_s: 1.0,
    };
    send(&mut fw, 0, Uplink::HighLevel(takeoff));
    fw.handle_timeout(Duration::from_millis(2000));
    let forward =
        Setpoint::Hover { vx_body_mps: 0.5, vy_body_mps: 0.0, yaw_rate_deg_s: 0.0, z_distance_m: 1.2 };
    for t in (2000..4000).step_by(100) {
        send(&mut fw, t, Uplink::Setpoint(forward));
    }
    fw.handle_timeout(Duration::from_millis(4000));
    let p = fw.drone().position();
    assert!(p.x > 0.7 && p.y.abs() < 1e-6 && (p.z - 1.2).abs() < 0.05, "{p:?}");
    let up = Setpoint::VelocityWorld { velocity_mps: [0.0, 0.0, -0.5], yaw_rate_deg_s: 0.0 };
    for t in (4000..5000).step_by(100) {
        send(&mut fw, t, Uplink::Setpoint(up));
    }
    fw.handle_timeout(Duration::from_millis(5000));
    assert!(fw.drone().position().z < 0.9, "{:?}", fw.drone().position());
}
