//! Frame decode throughput at 10 and 100 rigid bodies: the natnet decoder alone, and the
//! whole client path (decode, names, Z-up, statistics) through a passive `Session`.

use std::net::SocketAddr;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use rpf_mocap::motive::{FixedScene, MotiveConfig, MotiveCore, SceneBody};
use rpf_mocap::natnet::{Decoder, Version};
use rpf_mocap::{Mode, Session, UpAxis};

fn frame_with(bodies: i32, version: Version) -> (Vec<u8>, Vec<u8>) {
    let scene =
        (1..=bodies).map(|i| SceneBody::at(i, format!("cf{i}"), [i as f32 * 0.1, 0.0, 1.0])).collect();
    let mut core =
        MotiveCore::new(MotiveConfig::new(version, 120.0, Mode::Multicast), Box::new(FixedScene(scene)))
            .unwrap();
    core.handle_tick(Duration::ZERO).unwrap();
    let (frame, _) = core.poll_frame(Duration::ZERO).unwrap();
    (frame, core.model_def().to_datagram(version).unwrap())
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
            let mut session = Session::passive(UpAxis::Y, Some(version)).unwrap();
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
