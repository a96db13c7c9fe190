//! The simulated Motive's core and the client's session joined in memory, in virtual time:
//! encode → decode round trips without sockets.

use std::net::SocketAddr;
use std::time::Duration;

use rpf_mocap::natnet::{ServerInfo, Version};
use rpf_mocap::{Event, Mode, NatNetConfig, NatNetSession, PoseFrame, UpAxis};
use rpf_sim::motive::{FixedScene, MotiveConfig, MotiveCore, Occlusion, SceneBody};

const SERVER: &str = "10.0.0.1:1510";
const CLIENT: &str = "10.0.0.2:50000";

fn scene() -> FixedScene {
    let mut tilted = SceneBody::at(7, "cf7", [-1.5, 2.0, 0.3]);
    tilted.orientation = [0.0, 0.0, 0.382_683_4, 0.923_879_5];
    FixedScene(vec![SceneBody::at(3, "cf3", [0.25, 0.5, 1.25]), tilted])
}

/// Runs server and client for `ticks` frames; every datagram is delivered at once.
fn run(config: MotiveConfig, up: UpAxis, ticks: u32) -> (MotiveCore, NatNetSession, Vec<PoseFrame>) {
    let server: SocketAddr = SERVER.parse().unwrap();
    let client: SocketAddr = CLIENT.parse().unwrap();
    let mode = config.mode;
    let mut core = MotiveCore::new(config, Box::new(scene())).unwrap();
    let mut session = NatNetSession::new(NatNetConfig { up_axis: up, ..NatNetConfig::new(server, mode) });
    let period = core.period();
    let mut frames = Vec::new();
    for k in 0..ticks {
        let now = period * k;
        session.handle_timeout(now);
        while let Some(t) = session.poll_transmit() {
            assert_eq!(t.destination, server);
            core.handle_datagram(now, client, &t.payload).unwrap();
        }
        while let Some(reply) = core.poll_reply() {
            assert_eq!(reply.destination, client);
            session.handle_datagram(now, server, &reply.payload).unwrap();
        }
        core.handle_tick(now).unwrap();
        while let Some((bytes, to)) = core.poll_frame(now + Duration::from_secs(1)) {
            if mode == Mode::Unicast {
                assert_eq!(to, [client]);
            }
            session.handle_datagram(now, SocketAddr::new(server.ip(), 1511), &bytes).unwrap();
        }
        while let Some(e) = session.poll_event() {
            if let Event::Frame(f) = e {
                frames.push(f);
            }
        }
    }
    (core, session, frames)
}

#[test]
fn exact_round_trip_in_both_versions_and_up_axes() {
    for version in [Version::new(3, 0, 0, 0), Version::V4_1] {
        for up in [UpAxis::Z, UpAxis::Y] {
            let mut config = MotiveConfig::new(version, 120.0, Mode::Unicast);
            config.up_axis = up;
            config.impairments.occlusions =
                vec![Occlusion { id: 7, from: Duration::ZERO, until: Duration::from_millis(20) }];
            let (core, session, frames) = run(config, up, 12);
            assert_eq!(session.server_info().unwrap().protocol_version, version);
            assert_eq!(frames.len(), 12);
            assert_eq!(
                frames.iter().map(|f| f.frame_number).collect::<Vec<_>>(),
                (1..=12).collect::<Vec<_>>()
            );
            let last = frames.last().unwrap();
            let cf3 = last.body("cf3").unwrap();
            assert_eq!((cf3.id, cf3.position, cf3.valid), (3, [0.25, 0.5, 1.25], true), "{version} {up:?}");
            let cf7 = last.body("cf7").unwrap();
            for (a, b) in cf7.orientation.iter().zip([0.0, 0.0, 0.382_683_4, 0.923_879_5]) {
                assert!((a - b).abs() < 1e-6, "{:?}", cf7.orientation);
            }
            // Occluded for the first 20 ms: frames at 0, 8.3 and 16.7 ms.
            let valid: Vec<bool> = frames.iter().map(|f| f.bodies[1].valid).collect();
            assert_eq!(valid[..4], [false, false, false, true]);
            assert_eq!(core.counters().connects, 1);
            assert_eq!(session.counters().decode_errors, 0);
        }
    }
}

#[test]
fn unicast_clients_that_stop_keepalives_are_dropped() {
    let server: SocketAddr = SERVER.parse().unwrap();
    let client: SocketAddr = CLIENT.parse().unwrap();
    let mut core =
        MotiveCore::new(MotiveConfig::new(Version::V4_1, 100.0, Mode::Unicast), Box::new(scene())).unwrap();
    let connect = rpf_mocap::natnet::command::connect_request().unwrap();
    core.handle_datagram(Duration::ZERO, client, connect.as_bytes()).unwrap();
    let reply = core.poll_reply().unwrap();
    assert!(!ServerInfo::parse(&reply.payload).unwrap().connection.multicast);
    let keepalive = rpf_mocap::natnet::command::keepalive_datagram();
    core.handle_datagram(Duration::from_secs(2), client, &keepalive).unwrap();
    core.handle_tick(Duration::from_secs(4)).unwrap();
    assert_eq!(core.poll_frame(Duration::from_secs(4)).unwrap().1, [client], "kept alive at 2 s");
    core.handle_tick(Duration::from_millis(5_500)).unwrap();
    assert!(core.poll_frame(Duration::from_secs(6)).unwrap().1.is_empty(), "silent for 3.5 s");
    assert_eq!(core.counters().clients_timed_out, 1);
    let _ = server;
}

#[test]
fn loss_and_latency_reach_the_client_counters() {
    let mut config = MotiveConfig::new(Version::V4_1, 200.0, Mode::Multicast);
    config.impairments.loss = 0.25;
    config.impairments.seed = 3;
    config.impairments.latency = Duration::from_millis(4);
    let (core, session, frames) = run(config, UpAxis::Z, 400);
    let lost = core.counters().lost;
    assert!((60..140).contains(&lost), "{lost} of 400 lost at p = 0.25");
    assert_eq!(frames.len() as u64 + lost, 400);
    let stats = session.stats();
    // Lost frames before the first received one are not gaps; all others are.
    let first = u64::try_from(frames[0].frame_number).unwrap();
    assert_eq!(stats.gap_frames + first - 1, lost);
    let (latency, _) = stats.server_latency().unwrap();
    assert!((latency - 0.004).abs() < 1e-6);
}

#[test]
fn out_of_range_configurations_are_refused() {
    for rate in [50.0, 400.0, f64::NAN] {
        let config = MotiveConfig::new(Version::V4_1, rate, Mode::Multicast);
        assert!(MotiveCore::new(config, Box::new(scene())).is_err(), "{rate} Hz");
    }
    let config = MotiveConfig::new(Version::new(4, 0, 0, 0), 120.0, Mode::Multicast);
    assert!(MotiveCore::new(config, Box::new(scene())).is_err());
    let mut config = MotiveConfig::new(Version::V4_1, 120.0, Mode::Multicast);
    config.impairments.loss = 1.5;
    assert!(MotiveCore::new(config, Box::new(scene())).is_err());
}

/// NatNet 4.2 servers add a rigid-body rotation offset to MODELDEF and keep the 4.1 frame:
/// the session decodes their frames with the 4.1 layout and still learns the names.
#[test]
fn natnet_4_2_server_is_decoded_with_the_4_1_layout() {
    let server: SocketAddr = SERVER.parse().unwrap();
    let mut core =
        MotiveCore::new(MotiveConfig::new(Version::V4_1, 120.0, Mode::Multicast), Box::new(scene())).unwrap();
    let mut info = core.server_info();
    info.protocol_version = Version::new(4, 2, 0, 0);
    let model = core.model_def().to_datagram(Version::V4_1).unwrap();
    // 4.1 MODELDEF: i32 count, then per dataset i32 type, i32 size, body. Insert a 16-byte
    // rotation offset after each rigid body's name, id, parent and offset.
    let mut patched = model[..8].to_vec();
    let mut at = 8;
    while at < model.len() {
        let size = i32::from_le_bytes(model[at + 4..at + 8].try_into().unwrap()) as usize;
        let body = &model[at + 8..at + 8 + size];
        let name_end = body.iter().position(|b| *b == 0).unwrap() + 1;
        let split = name_end + 4 + 4 + 12;
        patched.extend_from_slice(&model[at..at + 4]);
        patched.extend_from_slice(&((size + 16) as i32).to_le_bytes());
        patched.extend_from_slice(&body[..split]);
        for q in [0.0f32, 0.0, 0.0, 1.0] {
            patched.extend_from_slice(&q.to_le_bytes());
        }
        patched.extend_from_slice(&body[split..]);
        at += 8 + size;
    }
    let len = (patched.len() - 4) as u16;
    patched[2..4].copy_from_slice(&len.to_le_bytes());
    let mut session = NatNetSession::new(NatNetConfig::new(server, Mode::Multicast));
    session.handle_datagram(Duration::ZERO, server, &info.to_datagram().unwrap()).unwrap();
    session.handle_datagram(Duration::ZERO, server, &patched).unwrap();
    core.handle_tick(Duration::ZERO).unwrap();
    let (frame, _) = core.poll_frame(Duration::ZERO).unwrap();
    session.handle_datagram(Duration::ZERO, server, &frame).unwrap();
    let frames: Vec<_> = std::iter::from_fn(|| session.poll_event())
        .filter_map(|e| if let Event::Frame(f) = e { Some(f) } else { None })
        .collect();
    assert_eq!(frames.len(), 1);
    assert_eq!(frames[0].body("cf7").unwrap().position, [-1.5, 2.0, 0.3]);
    // Version before 3.0: refused with a clear error.
    info.protocol_version = Version::new(2, 10, 0, 0);
    let mut old = NatNetSession::new(NatNetConfig::new(server, Mode::Multicast));
    let err = old.handle_datagram(Duration::ZERO, server, &info.to_datagram().unwrap()).unwrap_err();
    assert!(err.to_string().contains("2.10.0.0"), "{err}");
}

#[test]
fn frame_rate_request_is_answered_and_unknown_requests_are_refused() {
    let client: SocketAddr = CLIENT.parse().unwrap();
    let mut core =
        MotiveCore::new(MotiveConfig::new(Version::V4_1, 240.0, Mode::Multicast), Box::new(scene())).unwrap();
    core.handle_datagram(Duration::ZERO, client, b"\x02\x00\x0a\x00FrameRate\x00").unwrap();
    let reply = core.poll_reply().unwrap();
    assert_eq!(reply.payload[..4], [3, 0, 4, 0]);
    assert_eq!(f32::from_le_bytes(reply.payload[4..8].try_into().unwrap()), 240.0);
    core.handle_datagram(Duration::ZERO, client, b"\x02\x00\x0c\x00TestRequest\x00").unwrap();
    assert_eq!(core.poll_reply().unwrap().payload, [100, 0, 0, 0]);
    assert!(core.handle_datagram(Duration::ZERO, client, &[2]).is_err(), "a truncated header is an error");
}

/// A closure as the scene (how `rpf sim` will stream its simulated drones): the body moves
/// and the client sees it move.
#[test]
fn a_closure_scene_moves_bodies() {
    use rpf_sim::motive::FnScene;
    let server: SocketAddr = SERVER.parse().unwrap();
    let scene = FnScene(|t: Duration, out: &mut Vec<SceneBody>| {
        out.push(SceneBody::at(1, "cf1", [t.as_secs_f32(), 0.0, 1.0]));
    });
    let mut core =
        MotiveCore::new(MotiveConfig::new(Version::V4_1, 100.0, Mode::Multicast), Box::new(scene)).unwrap();
    let mut session = NatNetSession::passive(UpAxis::Z, Some(Version::V4_1)).unwrap();
    for k in 0..5u32 {
        let now = core.period() * k;
        core.handle_tick(now).unwrap();
        let (frame, _) = core.poll_frame(now).unwrap();
        session.handle_datagram(now, server, &frame).unwrap();
    }
    let xs: Vec<f32> = std::iter::from_fn(|| session.poll_event())
        .filter_map(|e| if let Event::Frame(f) = e { Some(f.bodies[0].position[0]) } else { None })
        .collect();
    assert_eq!(xs.len(), 5);
    for (k, x) in xs.iter().enumerate() {
        assert!((x - k as f32 * 0.01).abs() < 1e-6, "{xs:?}");
    }
}
