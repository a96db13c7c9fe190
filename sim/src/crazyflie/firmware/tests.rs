//! The simulated firmware's CRTP behaviour, packet in and packets out, in virtual time.

use super::*;
use crate::crazyflie::toc::LOG_TOC;
use crate::crazyflie::{CrazyflieConfig, FlightState};
use rpf_link::codec::{LogControl, PackedPosition, supervisor_bits};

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
    fw.handle_timeout(Duration::from_millis(100));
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
        CrtpSetpoint::Hover { vx_body_mps: 0.5, vy_body_mps: 0.0, yaw_rate_deg_s: 0.0, z_distance_m: 1.2 };
    for t in (2000..4000).step_by(100) {
        send(&mut fw, t, Uplink::Setpoint(forward));
    }
    fw.handle_timeout(Duration::from_millis(4000));
    let p = fw.drone().position();
    assert!(p.x > 0.7 && p.y.abs() < 1e-6 && (p.z - 1.2).abs() < 0.05, "{p:?}");
    let up = CrtpSetpoint::VelocityWorld { velocity_mps: [0.0, 0.0, -0.5], yaw_rate_deg_s: 0.0 };
    for t in (4000..5000).step_by(100) {
        send(&mut fw, t, Uplink::Setpoint(up));
    }
    fw.handle_timeout(Duration::from_millis(5000));
    assert!(fw.drone().position().z < 0.9, "{:?}", fw.drone().position());
}

/// A drone hovering at 0.5 m under the high-level commander, its estimate on the truth.
fn hovering() -> SimFirmware {
    let mut fw = firmware();
    let takeoff = HighLevel::Takeoff {
        group_mask: 0,
        height_m: 0.5,
        yaw_rad: 0.0,
        use_current_yaw: true,
        duration_s: 1.0,
    };
    send(&mut fw, 0, Uplink::HighLevel(takeoff));
    fw.handle_timeout(Duration::from_millis(2000));
    fw
}

fn assert_finite(fw: &SimFirmware) {
    let d = fw.drone();
    let numbers = [d.position(), d.velocity(), d.estimate()];
    assert!(numbers.iter().all(|v| v.iter().all(|c| c.is_finite())), "{numbers:?}");
    assert!(d.yaw().is_finite() && d.battery_voltage().is_finite(), "{} {}", d.yaw(), d.battery_voltage());
    for &(name, ..) in PARAM_TOC {
        assert!(fw.param(name).is_some_and(f64::is_finite), "{name}");
    }
}

const BAD: [f32; 3] = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY];

#[test]
fn non_finite_position_setpoints_are_ignored() {
    for bad in BAD {
        let mut fw = hovering();
        let before = fw.drone().supervisor_bits();
        for setpoint in [
            CrtpSetpoint::Position { position_m: [bad, 0.0, 0.5], yaw_deg: 0.0 },
            CrtpSetpoint::Position { position_m: [0.0, 0.0, bad], yaw_deg: 0.0 },
            CrtpSetpoint::Position { position_m: [0.0, 0.0, 0.5], yaw_deg: bad },
        ] {
            assert!(send(&mut fw, 2000, Uplink::Setpoint(setpoint)).is_empty());
        }
        assert_eq!(fw.counters().rejected, 3);
        // Not applied: the high-level commander still flies it, nothing streamed.
        assert_eq!(fw.drone().supervisor_bits(), before);
        assert_eq!(fw.drone().supervisor_bits() & supervisor_bits::HL_CONTROL_DISABLED, 0);
        fw.handle_timeout(Duration::from_millis(5000));
        assert_finite(&fw);
        assert_eq!(fw.drone().state(), FlightState::Flying, "no watchdog either");
        assert!((fw.drone().position().z - 0.5).abs() < 0.01);
    }
}

#[test]
fn non_finite_velocity_and_hover_setpoints_are_ignored() {
    for bad in BAD {
        let mut fw = hovering();
        let packets = [
            CrtpSetpoint::VelocityWorld { velocity_mps: [bad, 0.0, 0.0], yaw_rate_deg_s: 0.0 },
            CrtpSetpoint::VelocityWorld { velocity_mps: [0.0, 0.0, 0.0], yaw_rate_deg_s: bad },
            CrtpSetpoint::Hover {
                vx_body_mps: bad,
                vy_body_mps: 0.0,
                yaw_rate_deg_s: 0.0,
                z_distance_m: 0.5,
            },
            CrtpSetpoint::Hover {
                vx_body_mps: 0.0,
                vy_body_mps: 0.0,
                yaw_rate_deg_s: bad,
                z_distance_m: 0.5,
            },
            CrtpSetpoint::Hover {
                vx_body_mps: 0.0,
                vy_body_mps: 0.0,
                yaw_rate_deg_s: 0.0,
                z_distance_m: bad,
            },
        ];
        for setpoint in packets {
            send(&mut fw, 2000, Uplink::Setpoint(setpoint));
        }
        assert_eq!(fw.counters().rejected, 5);
        assert_eq!(fw.counters().handled, 1, "only the take-off");
        fw.handle_timeout(Duration::from_millis(5000));
        assert_finite(&fw);
        assert_eq!(fw.drone().state(), FlightState::Flying);
    }
    // A good setpoint after bad ones is flown as usual.
    let mut fw = hovering();
    let bad = CrtpSetpoint::Position { position_m: [f32::NAN, 0.0, 0.5], yaw_deg: 0.0 };
    send(&mut fw, 2000, Uplink::Setpoint(bad));
    for t in (2000..5000).step_by(100) {
        send(
            &mut fw,
            t,
            Uplink::Setpoint(CrtpSetpoint::Position { position_m: [0.3, 0.0, 0.5], yaw_deg: 0.0 }),
        );
    }
    assert!((fw.drone().position().x - 0.3).abs() < 0.02, "{:?}", fw.drone().position());
}

#[test]
fn non_finite_external_positions_and_poses_never_reach_the_estimate() {
    use rpf_link::codec::PackedPosition;
    for bad in BAD {
        let mut fw = firmware();
        send(&mut fw, 0, Uplink::ExternalPosition { position_m: [0.2, 0.0, 0.0] });
        let estimate = fw.drone().estimate();
        send(&mut fw, 10, Uplink::ExternalPosition { position_m: [0.0, bad, 0.0] });
        send(
            &mut fw,
            20,
            Uplink::ExternalPose { position_m: [bad, 0.0, 0.0], quat_xyzw: [0.0, 0.0, 0.0, 1.0] },
        );
        send(
            &mut fw,
            30,
            Uplink::ExternalPose { position_m: [0.2, 0.0, 0.0], quat_xyzw: [0.0, bad, 0.0, 1.0] },
        );
        assert_eq!(fw.counters().rejected, 3);
        assert_eq!(fw.drone().estimate(), estimate, "unchanged");
        assert_finite(&fw);
        // The next good pose is used as before: nothing stuck.
        send(
            &mut fw,
            40,
            Uplink::ExternalPose { position_m: [0.2, 0.0, 0.0], quat_xyzw: [0.0, 0.0, 0.0, 1.0] },
        );
        assert!((fw.drone().estimate().x - 0.15).abs() < 1e-6, "{:?}", fw.drone().estimate());
        // Packed items carry millimetres in i16: always finite, always used.
        let items = [PackedPosition { id: 1, position_m: [0.2, 0.0, 0.0] }];
        send(&mut fw, 50, Uplink::PackedPositions(heapless::Vec::from_slice(&items).unwrap()));
        assert_eq!(fw.counters().rejected, 3);
    }
}

#[test]
fn high_level_commands_with_bad_numbers_are_refused_with_einval() {
    let takeoff = |height_m, yaw_rad, use_current_yaw, duration_s| {
        Uplink::HighLevel(HighLevel::Takeoff {
            group_mask: 0,
            height_m,
            yaw_rad,
            use_current_yaw,
            duration_s,
        })
    };
    let refused = [Downlink::HighLevelAck { command: 7, ret: EINVAL }];
    for bad in BAD {
        let mut fw = firmware();
        assert_eq!(send(&mut fw, 0, takeoff(bad, 0.0, true, 1.0)), refused);
        assert_eq!(send(&mut fw, 0, takeoff(0.5, bad, false, 1.0)), refused);
        assert_eq!(send(&mut fw, 0, takeoff(0.5, 0.0, true, bad)), refused);
        assert_eq!(fw.counters().rejected, 3);
        assert_eq!(fw.drone().state(), FlightState::Armed, "still on the ground");
        // The yaw is not used when the current one is kept: the take-off flies.
        let ok = send(&mut fw, 0, takeoff(0.5, bad, true, 1.0));
        assert_eq!(ok, [Downlink::HighLevelAck { command: 7, ret: 0 }]);
        fw.handle_timeout(Duration::from_millis(2000));
        let land = |height_m, duration_s| {
            Uplink::HighLevel(HighLevel::Land {
                group_mask: 0,
                height_m,
                yaw_rad: 0.0,
                use_current_yaw: true,
                duration_s,
            })
        };
        let go_to = |position_m, yaw_rad, duration_s| {
            Uplink::HighLevel(HighLevel::GoTo {
                group_mask: 0,
                relative: true,
                linear: false,
                position_m,
                yaw_rad,
                duration_s,
            })
        };
        for packet in [
            land(bad, 1.0),
            land(0.0, bad),
            go_to([bad, 0.0, 0.0], 0.0, 1.0),
            go_to([0.0, 0.0, 0.0], bad, 1.0),
            go_to([0.0, 0.0, 0.0], 0.0, bad),
        ] {
            let [Downlink::HighLevelAck { ret, .. }] = send(&mut fw, 2000, packet)[..] else { panic!() };
            assert_eq!(ret, EINVAL);
        }
        assert_eq!(fw.counters().rejected, 8);
        fw.handle_timeout(Duration::from_millis(4000));
        assert_eq!(fw.drone().state(), FlightState::Flying);
        assert!((fw.drone().position().z - 0.5).abs() < 0.01);
        assert_finite(&fw);
    }
}

#[test]
fn negative_high_level_durations_are_refused_and_zero_jumps() {
    let mut fw = firmware();
    let takeoff = |duration_s| {
        Uplink::HighLevel(HighLevel::Takeoff {
            group_mask: 0,
            height_m: 0.5,
            yaw_rad: 0.0,
            use_current_yaw: true,
            duration_s,
        })
    };
    assert_eq!(send(&mut fw, 0, takeoff(-1.0)), [Downlink::HighLevelAck { command: 7, ret: EINVAL }]);
    assert_eq!(send(&mut fw, 0, takeoff(0.0)), [Downlink::HighLevelAck { command: 7, ret: 0 }]);
    fw.handle_timeout(Duration::from_millis(3000));
    assert!((fw.drone().position().z - 0.5).abs() < 0.01, "the body still climbs at its own pace");
    // Huge but finite values are flown within the body's limits and stay finite.
    let far = HighLevel::GoTo {
        group_mask: 0,
        relative: true,
        linear: true,
        position_m: [f32::MAX, -f32::MAX, 0.0],
        yaw_rad: f32::MAX,
        duration_s: f32::MAX,
    };
    for t in [3000, 3010, 3020] {
        send(&mut fw, t, Uplink::HighLevel(far));
    }
    fw.handle_timeout(Duration::from_millis(4000));
    assert_finite(&fw);
}

#[test]
fn non_finite_float_params_keep_their_value() {
    let mut fw = firmware();
    for bad in BAD {
        let write =
            Uplink::ParamWrite { id: 4, value: heapless::Vec::from_slice(&bad.to_le_bytes()).unwrap() };
        let [Downlink::ParamWritten { id: 4, ref value }] = send(&mut fw, 0, write)[..] else { panic!() };
        assert_eq!(value[..], 0.01f32.to_le_bytes(), "the stored value echoed");
    }
    assert_eq!(fw.param("locSrv.extPosStdDev"), Some(0.01));
    assert_eq!(fw.counters().rejected, 3);
    assert_finite(&fw);
}

/// Packet bytes biased towards what the model turns into arithmetic: a header of a port
/// the firmware acts on, a type byte, then 4-byte words that are often NaN, ±∞, huge or
/// tiny floats.
fn uplink_bytes() -> impl proptest::strategy::Strategy<Value = Vec<u8>> {
    use proptest::prelude::*;
    let header = prop_oneof![
        prop::sample::select(vec![0x7Cu8, 0x7D, 0x6C, 0x6D, 0x6E, 0x8C, 0x9C, 0x9D, 0x2E, 0x2D, 0x5D, 0xFF]),
        any::<u8>(),
    ];
    let kind = prop_oneof![prop::sample::select(vec![0u8, 3, 7, 8, 9, 10, 12]), any::<u8>()];
    let special = prop::sample::select(vec![
        f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::MAX,
        -f32::MAX,
        f32::MIN_POSITIVE,
        1e-45,
        0.0,
        -0.0,
        0.5,
        -1.0,
        3.0,
    ]);
    let word = prop_oneof![special.prop_map(f32::to_le_bytes), any::<[u8; 4]>()];
    (header, kind, any::<u8>(), prop::collection::vec(word, 0..8), 0usize..=31).prop_map(
        |(header, kind, flags, words, len)| {
            let mut bytes = vec![header, kind];
            // Go-to has two flag bytes before its floats; take-off/land a bool among them.
            if kind == 12 {
                bytes.extend([flags & 1, flags >> 7]);
            }
            bytes.extend(words.into_iter().flatten());
            bytes.truncate(len.max(1));
            bytes
        },
    )
}

proptest::proptest! {
    #[test]
    fn random_uplink_packets_never_panic_or_poison_the_state(
        packets in proptest::collection::vec((0u64..400, uplink_bytes()), 1..40),
    ) {
        let mut fw = hovering();
        let mut now = 2000;
        for (dt, bytes) in packets {
            now += dt;
            fw.handle_packet(Duration::from_millis(now), &bytes);
            while fw.poll_transmit().is_some() {}
            assert_finite(&fw);
        }
        fw.handle_timeout(Duration::from_millis(now + 3000));
        assert_finite(&fw);
    }
}

#[test]
fn a_stream_of_bad_setpoints_trips_the_watchdog_as_silence_would() {
    let mut fw = hovering();
    let good = CrtpSetpoint::Position { position_m: [0.0, 0.0, 0.5], yaw_deg: 0.0 };
    send(&mut fw, 2000, Uplink::Setpoint(good));
    let bad = CrtpSetpoint::Position { position_m: [0.0, 0.0, f32::NAN], yaw_deg: 0.0 };
    for t in (2100..4500).step_by(100) {
        send(&mut fw, t, Uplink::Setpoint(bad));
    }
    assert_eq!(fw.drone().state(), FlightState::Locked, "2 s after the last good setpoint");
    assert_finite(&fw);
}
