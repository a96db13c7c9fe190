//! Frame decode throughput at 10 and 100 rigid bodies: the natnet decoder alone, and the
//! whole client path (decode, names, Z-up, statistics) through a passive `NatNetSession`.

use std::net::SocketAddr;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use rpf_mocap::natnet::{
    DataSet, Decoder, FrameOfData, FrameTiming, ModelDef, RawSection, RigidBody, RigidBodyDef, Version,
};
use rpf_mocap::{NatNetSession, UpAxis};

/// A frame of `bodies` tracked rigid bodies and the MODELDEF naming them, encoded as
/// Motive (and rpf-sim's simulated Motive) sends them.
fn frame_with(bodies: i32, version: Version) -> (Vec<u8>, Vec<u8>) {
    let rigid_bodies = (1..=bodies)
        .map(|id| RigidBody {
            id,
            position: [id as f32 * 0.1, 0.0, 1.0],
            orientation: [0.0, 0.0, 0.0, 1.0],
            mean_marker_error: 0.0002,
            params: 0x01,
        })
        .collect();
    let empty = || RawSection { count: 0, payload: Vec::new() };
    let frame = FrameOfData {
        frame_number: 1,
        marker_sets: Vec::new(),
        other_markers: Vec::new(),
        rigid_bodies,
        skeletons: empty(),
        assets: empty(),
        labeled_markers: Vec::new(),
        force_plates: empty(),
        devices: empty(),
        timing: FrameTiming {
            timecode: 0,
            timecode_subframe: 0,
            timestamp: 0.0,
            camera_mid_exposure: 0,
            camera_data_received: 0,
            transmit: 0,
            precision_timestamp_secs: 0,
            precision_timestamp_fractional_secs: 0,
        },
        params: 0,
    };
    let datasets = (1..=bodies)
        .map(|id| {
            // No markers after the offset: nMarkers = 0.
            let tail = 0i32.to_le_bytes().to_vec();
            DataSet::RigidBody(RigidBodyDef {
                name: format!("cf{id}"),
                id,
                parent_id: -1,
                offset: [0.0; 3],
                tail,
            })
        })
        .collect();
    let model = ModelDef { datasets };
    (frame.to_datagram(version).unwrap(), model.to_datagram(version).unwrap())
}

fn decode(c: &mut Criterion) {
    let mut group = c.benchmark_group("frame_decode");
    for version in [Version::new(3, 0, 0, 0), Version::V4_1] {
        for bodies in [10, 100] {
            let (frame, model) = frame_with(bodies, version);
            group.throughput(Throughput::Elements(1));
            let id = format!("natnet {version} {bodies} bodies");
            let decoder = Decoder::new(version).unwrap();
            group.bench_function(BenchmarkId::from_parameter(&id), |b| {
                b.iter(|| decoder.parse(&frame).unwrap())
            });
            let mut session = NatNetSession::passive(UpAxis::Y, Some(version)).unwrap();
            let from = SocketAddr::from(([127, 0, 0, 1], 1511));
            session.handle_datagram(Duration::ZERO, from, &model).unwrap();
            let id = format!("session {version} {bodies} bodies");
            group.bench_function(BenchmarkId::from_parameter(&id), |b| {
                b.iter(|| {
                    session.handle_datagram(Duration::ZERO, from, &frame).unwrap();
                    while session.poll_event().is_some() {}
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, decode);
criterion_main!(benches);
