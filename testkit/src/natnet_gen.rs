//! NatNet datagrams for the generators that fuzz the mocap client and the recordings'
//! reader: Motive's real datagrams (the fixtures rpf-mocap keeps), and datagrams built from
//! the documented layout with the natnet crate's encoder, with random versions, counts, ids,
//! numbers, clocks and floats, perhaps mutated (docs/fuzzing.md).

use std::path::{Path, PathBuf};

use natnet::{
    ConnectionInfo, DataSet, FrameOfData, FrameTiming, ModelDef, RawSection, RigidBody, RigidBodyDef,
    ServerInfo, Version,
};
use proptest::prelude::*;

use crate::mutate::{apply, edits};

/// `mocap/tests/fixtures`, where the real Motive traffic lives.
pub fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../mocap/tests/fixtures")
}

/// A real Motive 2.1 datagram of `natnet-motive21/`.
pub fn natnet_fixture(name: &str) -> Vec<u8> {
    std::fs::read(fixtures().join("natnet-motive21").join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The real Motive 2.1 datagrams (NatNet 3.0).
pub const DATAGRAMS: [&str; 9] = [
    "serverinfo_packet_v3.bin",
    "modeldef_packet_v3.bin",
    "mocapframe_packet_v3.bin",
    "mocapframe_packet_occluded_v3.bin",
    "connect_packet_v3.bin",
    "discovery_packet_v3.bin",
    "echorequest_packet_v3.bin",
    "echoresponse_packet_v3.bin",
    "requestmodeldef_packet_v3.bin",
];

pub fn float() -> impl Strategy<Value = f32> {
    prop_oneof![
        4 => -10.0f32..10.0,
        1 => Just(f32::NAN),
        1 => Just(f32::INFINITY),
        1 => Just(f32::NEG_INFINITY),
        1 => Just(f32::MAX),
        1 => Just(1e25f32),
        1 => Just(0.0f32),
        1 => any::<f32>(),
    ]
}

pub fn version() -> impl Strategy<Value = Version> {
    prop_oneof![
        4 => prop::sample::select(vec![
            Version::new(3, 0, 0, 0),
            Version::new(3, 1, 0, 0),
            Version::new(4, 0, 0, 0),
            Version::V4_1,
            Version::new(4, 2, 0, 0),
        ]),
        1 => (any::<u8>(), any::<u8>(), any::<u8>(), any::<u8>()).prop_map(|(a, b, c, d)| Version::new(a, b, c, d)),
    ]
}

/// Versions the encoder writes frames and MODELDEFs in.
pub fn layout() -> impl Strategy<Value = Version> {
    prop::sample::select(vec![
        Version::new(3, 0, 0, 0),
        Version::new(3, 1, 0, 0),
        Version::new(4, 0, 0, 0),
        Version::V4_1,
    ])
}

pub fn server_info() -> impl Strategy<Value = Vec<u8>> {
    (
        version(),
        prop_oneof![Just(0u64), Just(1u64), Just(10_000_000u64), Just(u64::MAX), any::<u64>()],
        any::<u16>(),
    )
        .prop_map(|(protocol, clock, port)| {
            ServerInfo {
                application_name: "Motive".into(),
                server_version: Version::new(2, 1, 0, 0),
                protocol_version: protocol,
                high_res_clock_frequency: clock,
                connection: ConnectionInfo {
                    data_port: port,
                    multicast: true,
                    multicast_group: [239, 255, 42, 99],
                },
            }
            .to_datagram_lossy()
        })
}

pub fn model_def() -> impl Strategy<Value = Vec<u8>> {
    let body = (-3i32..8, "[a-z0-9]{0,12}", float(), proptest::collection::vec(any::<u8>(), 0..12));
    (layout(), proptest::collection::vec(body, 0..6)).prop_map(|(v, bodies)| {
        let datasets = bodies
            .into_iter()
            .map(|(id, name, x, mut tail)| {
                // nMarkers = 0 first, as Motive writes a body without markers, then noise.
                let mut t = 0i32.to_le_bytes().to_vec();
                t.append(&mut tail);
                DataSet::RigidBody(RigidBodyDef { name, id, parent_id: -1, offset: [x, 0.0, 0.0], tail: t })
            })
            .collect();
        ModelDef { datasets }.to_datagram_lossy(v).unwrap_or_default()
    })
}

pub fn rigid_body() -> impl Strategy<Value = RigidBody> {
    (-3i32..8, [float(), float(), float()], [float(), float(), float(), float()], float(), any::<u16>())
        .prop_map(|(id, position, orientation, mean_marker_error, params)| RigidBody {
            id,
            position,
            orientation,
            mean_marker_error,
            params,
        })
}

pub fn ticks() -> impl Strategy<Value = u64> {
    prop_oneof![Just(0u64), Just(u64::MAX), 0u64..1 << 40, any::<u64>()]
}

pub fn raw_section() -> impl Strategy<Value = RawSection> {
    (prop_oneof![Just(0i32), -2i32..4, any::<i32>()], proptest::collection::vec(any::<u8>(), 0..24))
        .prop_map(|(count, payload)| RawSection { count, payload })
}

pub fn frame() -> impl Strategy<Value = Vec<u8>> {
    (
        layout(),
        prop_oneof![0i32..64, any::<i32>()],
        proptest::collection::vec(rigid_body(), 0..6),
        proptest::collection::vec([float(), float(), float()], 0..3),
        (raw_section(), raw_section(), raw_section(), raw_section()),
        (ticks(), ticks(), ticks(), prop_oneof![float().prop_map(f64::from), any::<f64>()]),
        any::<u16>(),
    )
        .prop_map(
            |(v, number, rigid_bodies, other_markers, raw, (mid, received, transmit, timestamp), params)| {
                let empty = || RawSection { count: 0, payload: Vec::new() };
                let (skeletons, assets, force_plates, devices) = raw;
                let frame = FrameOfData {
                    frame_number: number,
                    marker_sets: Vec::new(),
                    other_markers,
                    rigid_bodies,
                    skeletons: if v.at_least(3, 0) { skeletons } else { empty() },
                    assets: if v.at_least(4, 1) { assets } else { empty() },
                    labeled_markers: Vec::new(),
                    force_plates,
                    devices,
                    timing: FrameTiming {
                        timecode: 0,
                        timecode_subframe: 0,
                        timestamp,
                        camera_mid_exposure: mid,
                        camera_data_received: received,
                        transmit,
                        precision_timestamp_secs: 0,
                        precision_timestamp_fractional_secs: 0,
                    },
                    params,
                };
                frame.to_datagram_lossy(v).unwrap_or_default()
            },
        )
}

/// One datagram: real, mutated, structured (and perhaps mutated), or noise.
pub fn datagram() -> impl Strategy<Value = Vec<u8>> {
    let real = prop::sample::select(DATAGRAMS.to_vec()).prop_map(natnet_fixture);
    let structured = prop_oneof![2 => frame(), 1 => server_info(), 1 => model_def()];
    prop_oneof![
        3 => real.clone(),
        3 => (real.clone(), real, edits(6)).prop_map(|(mut a, b, e)| {
            apply(&mut a, &b, &e);
            a
        }),
        4 => (structured, edits(2)).prop_map(|(mut a, e)| {
            let b = a.clone();
            apply(&mut a, &b, &e);
            a
        }),
        1 => (prop_oneof![Just(1u16), Just(5u16), Just(7u16), any::<u16>()], proptest::collection::vec(any::<u8>(), 0..300))
            .prop_map(|(id, body)| {
                let mut b = id.to_le_bytes().to_vec();
                b.extend_from_slice(&(body.len() as u16).to_le_bytes());
                b.extend(body);
                b
            }),
    ]
}
