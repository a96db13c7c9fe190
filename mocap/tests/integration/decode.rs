//! The real Motive 2.1 fixtures decode to the values their README lists; bad input gives
//! errors, never panics.
#![allow(clippy::excessive_precision, reason = "values are quoted as the fixture README prints them")]

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

use proptest::prelude::*;
use rpf_mocap::natnet::{self, DataSet, Decoder, Message, ModelDef, ServerInfo, Version};
use rpf_mocap::{Event, MocapError, Mode, NatNetConfig, NatNetSession, UpAxis};

fn fixture(name: &str) -> Vec<u8> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/natnet-motive21").join(name);
    std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

const V3: Version = Version::new(3, 0, 0, 0);

fn close(a: f32, b: f32) -> bool {
    (a - b).abs() <= 1e-6 * b.abs().max(1.0)
}

#[test]
fn serverinfo_fixture() {
    let info = ServerInfo::parse(&fixture("serverinfo_packet_v3.bin")).unwrap();
    assert_eq!(info.application_name, "Motive");
    assert_eq!((info.server_version.major, info.server_version.minor), (2, 1));
    assert_eq!(info.protocol_version, V3);
    assert_eq!(info.high_res_clock_frequency, 3_312_787);
    assert_eq!(info.connection.data_port, 1511);
    assert!(info.connection.multicast);
    assert_eq!(info.multicast_group(), std::net::Ipv4Addr::new(239, 255, 42, 99));
}

#[test]
fn modeldef_fixture() {
    let model = ModelDef::parse(&fixture("modeldef_packet_v3.bin"), V3).unwrap();
    assert_eq!(model.datasets.len(), 3);
    let DataSet::RigidBody(rb) = &model.datasets[0] else { panic!("{:?}", model.datasets[0]) };
    assert_eq!((rb.name.as_str(), rb.id, rb.parent_id, rb.offset), ("RaceQuad", 2, -1, [0.0; 3]));
    // NatNet 3.0 tail: i32 nMarkers, nMarkers × f32[3], nMarkers × i32 active labels.
    let n = i32::from_le_bytes(rb.tail[..4].try_into().unwrap());
    assert_eq!(n, 5);
    let f = |i: usize| f32::from_le_bytes(rb.tail[4 + 4 * i..8 + 4 * i].try_into().unwrap());
    let expected = [
        [0.16115899, 0.0350516, -0.0321813],
        [-0.030819, 0.0397819, -0.0219901],
        [0.18753099, -0.0333833, 0.148081],
        [-0.0748715, 6.68607e-05, 0.0329233],
        [-0.0580382, -0.0319419, -0.136807],
    ];
    for (m, e) in expected.iter().enumerate() {
        for (c, v) in e.iter().enumerate() {
            assert!(close(f(3 * m + c), *v), "marker {m} axis {c}: {} vs {v}", f(3 * m + c));
        }
    }
    let names = |d: &DataSet| match d {
        DataSet::MarkerSet(s) => (s.name.clone(), s.marker_names.clone()),
        other => panic!("{other:?}"),
    };
    let (name, markers) = names(&model.datasets[1]);
    assert_eq!(name, "RaceQuad");
    assert_eq!(markers, (1..=5).map(|i| format!("Marker{i}")).collect::<Vec<_>>());
    let (name, markers) = names(&model.datasets[2]);
    assert_eq!(name, "all");
    assert_eq!(markers, (1..=5).map(|i| format!("RaceQuad_{i}")).collect::<Vec<_>>());
}

#[test]
fn mocapframe_fixture() {
    let decoded = Decoder::new(V3).unwrap().parse(&fixture("mocapframe_packet_v3.bin")).unwrap();
    let Message::FrameOfData(f) = decoded.message() else { panic!() };
    assert_eq!(f.frame_number, 162_734);
    assert!(f.marker_sets.is_empty());
    assert_eq!(f.rigid_bodies.len(), 1);
    let rb = &f.rigid_bodies[0];
    assert_eq!(rb.id, 2);
    for (a, b) in rb.position.iter().zip([0.1744466, 1.4471314, -0.7343040]) {
        assert!(close(*a, b), "{a} {b}");
    }
    for (a, b) in rb.orientation.iter().zip([-0.05459423, 0.5099482, 0.04370357, -0.8573577]) {
        assert!(close(*a, b), "{a} {b}");
    }
    assert!(close(rb.mean_marker_error, 0.0005152203));
    assert!(rb.tracking_valid());
    assert_eq!(f.skeletons.count, 0);
    assert_eq!(f.labeled_markers.len(), 6);
    let first = &f.labeled_markers[0];
    assert_eq!(natnet::frame::decode_id(first.id), (2, 1));
    for (a, b) in first.position.iter().zip([0.1272162, 1.5050275, -0.8858284]) {
        assert!(close(*a, b));
    }
    assert!(close(first.size, 0.02143982) && first.params == 10 && close(first.residual, 0.0002074828));
    let last = &f.labeled_markers[5];
    assert_eq!(natnet::frame::decode_id(last.id), (0, 50007));
    for (a, b) in last.position.iter().zip([0.1708117, 1.5076591, -0.8402346]) {
        assert!(close(*a, b));
    }
    assert!(close(last.size, 0.02015734) && last.params == 18 && close(last.residual, 0.0005593782));
    assert_eq!((f.force_plates.count, f.devices.count), (0, 0));
    assert_eq!((f.timing.timecode, f.timing.timecode_subframe), (0, 0));
    assert!((f.timing.timestamp - 1356.1167).abs() < 1e-4);
    assert_eq!(f.timing.camera_mid_exposure, 1_416_497_730_518);
    assert_eq!(f.timing.camera_data_received, 1_416_497_745_808);
    assert_eq!(f.timing.transmit, 1_416_497_748_722);
    assert_eq!(f.params, 0);
}

#[test]
fn occluded_fixture_marks_the_first_marker_occluded() {
    let decoded = Decoder::new(V3).unwrap().parse(&fixture("mocapframe_packet_occluded_v3.bin")).unwrap();
    let Message::FrameOfData(f) = decoded.message() else { panic!() };
    assert_eq!(f.frame_number, 269_007);
    let sets: Vec<_> = f.marker_sets.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(sets, ["FakeTree", "all"]);
    assert_eq!(f.rigid_bodies.iter().map(|b| b.id).collect::<Vec<_>>(), [7]);
    assert_eq!(f.labeled_markers[0].params & 0x01, 0x01, "first labelled marker occluded");
}

#[test]
fn echo_and_request_fixtures_are_other_messages() {
    let d = Decoder::new(V3).unwrap();
    for (file, id) in [
        ("echorequest_packet_v3.bin", 12),
        ("echoresponse_packet_v3.bin", 13),
        ("requestmodeldef_packet_v3.bin", 4),
        ("connect_packet_v3.bin", 0),
        ("discovery_packet_v3.bin", 14),
    ] {
        let Message::Other { id: got, payload } = d.parse(&fixture(file)).unwrap().into_message() else {
            panic!()
        };
        assert_eq!(got, id, "{file}");
        if id == 12 {
            assert_eq!(u64::from_le_bytes(payload[..8].try_into().unwrap()), 278_554_190);
        }
        if id == 13 {
            assert_eq!(u64::from_le_bytes(payload[..8].try_into().unwrap()), 278_554_190);
            assert_eq!(u64::from_le_bytes(payload[8..16].try_into().unwrap()), 1_416_498_545_924);
        }
    }
}

/// The whole client path: SERVERINFO, MODELDEF and the frame through a [`NatNetSession`], giving a
/// named, Z-up `PoseFrame` with Motive's latency.
#[test]
fn session_turns_the_fixtures_into_a_named_z_up_pose() {
    let server: SocketAddr = "192.168.0.106:1510".parse().unwrap();
    let config = NatNetConfig { up_axis: UpAxis::Y, ..NatNetConfig::new(server, Mode::Multicast) };
    let mut s = NatNetSession::new(config);
    let t = Duration::from_secs(1_000);
    s.handle_timeout(t);
    assert_eq!(s.poll_transmit().unwrap().payload[..2], [0, 0], "NAT_CONNECT first");
    s.handle_datagram(t, server, &fixture("serverinfo_packet_v3.bin")).unwrap();
    assert!(matches!(s.poll_event(), Some(Event::Connected(_))));
    assert_eq!(s.poll_transmit().unwrap().payload, [4, 0, 0, 0], "then NAT_REQUEST_MODELDEF");
    // MODELDEF answers from the command port (as in the capture); frames stream from 1511.
    s.handle_datagram(t, server, &fixture("modeldef_packet_v3.bin")).unwrap();
    assert_eq!(s.poll_event(), Some(Event::Models(1)));
    s.handle_datagram(t, SocketAddr::new(server.ip(), 1511), &fixture("mocapframe_packet_v3.bin")).unwrap();
    let Some(Event::Frame(f)) = s.poll_event() else { panic!() };
    let body = f.body("RaceQuad").unwrap();
    assert!(body.valid && body.id == 2);
    // Y-up (0.1744466, 1.4471314, -0.7343040) is Z-up (x, -z, y): 1.447 m up on z.
    for (a, b) in body.position.iter().zip([0.1744466, 0.7343040, 1.4471314]) {
        assert!(close(*a, b), "{:?}", body.position);
    }
    let [x, y, z, w] = body.orientation;
    assert!((x * x + y * y + z * z + w * w - 1.0).abs() < 1e-5);
    let lat = f.server_latency.unwrap();
    assert!((lat - (1_416_497_748_722u64 - 1_416_497_730_518) as f64 / 3_312_787.0).abs() < 1e-12);
    assert!((lat - 0.0054950).abs() < 1e-6, "{lat}");
    assert_eq!(s.poll_transmit(), None, "a known id asks for no MODELDEF");
    assert_eq!(s.counters().frames, 1);
}

#[test]
fn foreign_sender_is_dropped_and_counted() {
    let server: SocketAddr = "192.168.0.106:1510".parse().unwrap();
    let mut s = NatNetSession::new(NatNetConfig::new(server, Mode::Multicast));
    let intruder: SocketAddr = "192.168.0.99:1510".parse().unwrap();
    s.handle_datagram(Duration::ZERO, intruder, &fixture("serverinfo_packet_v3.bin")).unwrap();
    assert!(s.server_info().is_none() && s.poll_event().is_none());
    assert_eq!(s.counters().foreign, 1);
}

#[test]
fn unknown_id_and_changed_models_re_request_modeldef_rate_limited() {
    let server: SocketAddr = "10.0.0.1:1510".parse().unwrap();
    let mut s = NatNetSession::new(NatNetConfig::new(server, Mode::Multicast));
    s.handle_datagram(Duration::ZERO, server, &fixture("serverinfo_packet_v3.bin")).unwrap();
    while s.poll_transmit().is_some() {}
    let frame = fixture("mocapframe_packet_v3.bin");
    // No MODELDEF yet: id 2 is unknown, but the connect-time request was just sent.
    s.handle_datagram(Duration::from_millis(10), server, &frame).unwrap();
    assert_eq!(s.poll_transmit(), None);
    s.handle_datagram(Duration::from_millis(1_100), server, &frame).unwrap();
    assert_eq!(s.poll_transmit().unwrap().payload, [4, 0, 0, 0]);
    // Now a MODELDEF naming id 2, then a frame flagging "models changed" (params bit 1).
    s.handle_datagram(Duration::from_millis(1_200), server, &fixture("modeldef_packet_v3.bin")).unwrap();
    let mut changed = frame.clone();
    let n = changed.len();
    changed[n - 6] = 0x02;
    s.handle_datagram(Duration::from_millis(2_300), server, &changed).unwrap();
    assert_eq!(s.poll_transmit().unwrap().payload, [4, 0, 0, 0]);
    assert_eq!(s.counters().modeldef_requests, 3);
}

#[test]
fn unicast_session_sends_keepalives_multicast_does_not() {
    let server: SocketAddr = "10.0.0.1:1510".parse().unwrap();
    for (mode, expected) in [(Mode::Unicast, 4), (Mode::Multicast, 0)] {
        let mut s = NatNetSession::new(NatNetConfig::new(server, mode));
        s.handle_timeout(Duration::ZERO);
        s.handle_datagram(Duration::ZERO, server, &fixture("serverinfo_packet_v3.bin")).unwrap();
        // Virtual time: jump to each deadline up to 2.1 s (keepalives at 0.5, 1, 1.5, 2 s).
        while let Some(t) = s.poll_timeout().filter(|t| *t <= Duration::from_millis(2_100)) {
            s.handle_timeout(t);
        }
        assert_eq!(s.counters().keepalives_sent, expected, "{mode:?}");
        assert_eq!(s.counters().connects_sent, 1, "SERVERINFO stops the connect retries");
    }
}

#[test]
fn connect_is_retried_until_serverinfo() {
    let server: SocketAddr = "10.0.0.1:1510".parse().unwrap();
    let mut s = NatNetSession::new(NatNetConfig::new(server, Mode::Unicast));
    for ms in [0, 500, 1_000, 1_999, 2_000] {
        s.handle_timeout(Duration::from_millis(ms));
    }
    assert_eq!(s.counters().connects_sent, 3);
    assert_eq!(s.poll_timeout(), Some(Duration::from_millis(3_000)));
}

/// Decoding through every entry point must fail cleanly on any prefix of a real datagram.
fn decode_all(bytes: &[u8]) {
    for v in [V3, Version::new(4, 0, 0, 0), Version::V4_1] {
        let _ = Decoder::new(v).unwrap().parse(bytes);
        let _ = ModelDef::parse(bytes, v);
    }
    let _ = ServerInfo::parse(bytes);
    let mut s = NatNetSession::passive(UpAxis::Y, Some(V3)).unwrap();
    let _ = s.handle_datagram(Duration::ZERO, "127.0.0.1:1".parse().unwrap(), bytes);
}

#[test]
fn every_truncation_of_every_fixture_is_an_error() {
    for file in [
        "serverinfo_packet_v3.bin",
        "modeldef_packet_v3.bin",
        "mocapframe_packet_v3.bin",
        "mocapframe_packet_occluded_v3.bin",
    ] {
        let bytes = fixture(file);
        let decoder = Decoder::new(V3).unwrap();
        for cut in 0..bytes.len() {
            let res = decoder.parse(&bytes[..cut]);
            assert!(res.is_err(), "{file} cut at {cut} decoded: {res:?}");
            decode_all(&bytes[..cut]);
        }
    }
}

#[test]
fn negative_and_huge_counts_are_errors() {
    let frame = fixture("mocapframe_packet_v3.bin");
    let decoder = Decoder::new(V3).unwrap();
    // Offsets of the counts in the NatNet 3.0 frame (natnet.md §3.3).
    for offset in [8, 12, 76, 118, 122, 282, 286] {
        for count in [-1, i32::MIN, i32::MAX, 1 << 24] {
            let mut bad = frame.clone();
            bad[offset..offset + 4].copy_from_slice(&count.to_le_bytes());
            let mut s = NatNetSession::passive(UpAxis::Z, Some(V3)).unwrap();
            let err = s.handle_datagram(Duration::ZERO, "127.0.0.1:1".parse().unwrap(), &bad).unwrap_err();
            assert!(
                matches!(err, MocapError::Decode { id: Some(7), .. }),
                "count {count} at {offset}: {err}"
            );
            assert!(decoder.parse(&bad).is_err());
            assert_eq!(s.counters().decode_errors, 1);
        }
    }
    let model = fixture("modeldef_packet_v3.bin");
    for count in [-1, i32::MAX] {
        let mut bad = model.clone();
        bad[4..8].copy_from_slice(&count.to_le_bytes());
        assert!(ModelDef::parse(&bad, V3).is_err());
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2_000, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        decode_all(&bytes);
    }

    #[test]
    fn random_frames_with_a_valid_header_never_panic(
        id in prop_oneof![Just(1u16), Just(5u16), Just(7u16)],
        body in proptest::collection::vec(any::<u8>(), 0..600),
    ) {
        let mut bytes = id.to_le_bytes().to_vec();
        bytes.extend_from_slice(&(body.len() as u16).to_le_bytes());
        bytes.extend_from_slice(&body);
        decode_all(&bytes);
    }

    #[test]
    fn mutated_real_frames_never_panic(at in 0usize..336, byte in any::<u8>()) {
        let mut bytes = fixture("mocapframe_packet_v3.bin");
        bytes[at] = byte;
        decode_all(&bytes);
    }
}
