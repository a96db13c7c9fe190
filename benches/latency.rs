//! The station's latency from a NatNet datagram's arrival to the CRTP packets it causes,
//! at 10 and 50 drones: the datagram is decoded by the NatNet session, its bodies update
//! the flight's poses, and each drone's external-pose packet is encoded, exactly the work
//! the station loop does for a frame before handing the packets to crazyflie-lib.
//!
//! criterion measures the mean and median; a second pass times 20 000 single frames and
//! prints p50, p99 and the maximum, which criterion does not report. Figures in README.md.

use std::hint::black_box;
use std::net::SocketAddr;
use std::time::{Duration, Instant};

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rpf_link::codec::Uplink;
use rpf_mocap::natnet::Version;
use rpf_mocap::{Event, Mode, NatNetConfig, NatNetSession};
use rpf_planner::Vec2;
use rpf_sim::motive::{FixedScene, MotiveConfig, MotiveCore, SceneBody};
use rpf_station::{BodySample, Fleet, Flight, FlightOutput, Planning};

const FLEET: &str = r#"
[mocap]
server = "10.0.0.1"
[[radio]]
dongle = 0
channel = 80
[arena]
min = [-10.0, -10.0]
max = [10.0, 10.0]
ceiling = 3.0
[planner]
method = "apf"
[[drone]]
name = "cf0"
uri = "radio://0/80/2M/E7E7E7E700"
start = [0.0, 0.0]
goal = [1.0, 0.0]
"#;

/// `n` drones on a 1 m grid, ten per radio, every radio forwarding every frame.
fn fleet(n: usize) -> Fleet {
    let mut fleet = Fleet::from_toml(FLEET, "bench.toml").expect("the bench fleet");
    let template = fleet.drones[0].clone();
    let radio = fleet.radios[0].clone();
    fleet.radios = (0..n.div_ceil(10)).map(|_| radio.clone()).collect();
    for r in &mut fleet.radios {
        r.pose_rate_hz = 1e6;
    }
    fleet.drones = (0..n)
        .map(|k| {
            let start = Vec2::new((k % 10) as f64 - 5.0, (k / 10) as f64 - 5.0);
            let name = format!("cf{k}");
            let rigid_body = rpf_station::RigidBody::Name(name.clone());
            rpf_station::Drone { name, rigid_body, start, radio: Some(k / 10), ..template.clone() }
        })
        .collect();
    fleet
}

/// A NatNet 4.1 session that has seen Motive's SERVERINFO and MODELDEF, and the frames
/// Motive sends for `n` bodies.
fn motive(n: usize, frames: usize) -> (NatNetSession, SocketAddr, Vec<Vec<u8>>) {
    let server: SocketAddr = "10.0.0.1:1510".parse().unwrap();
    let client: SocketAddr = "10.0.0.2:5000".parse().unwrap();
    let bodies =
        (0..n).map(|k| SceneBody::at(k as i32 + 1, format!("cf{k}"), [k as f32, 0.0, 1.0])).collect();
    let config = MotiveConfig::new(Version::V4_1, 120.0, Mode::Unicast);
    let mut motive = MotiveCore::new(config, Box::new(FixedScene(bodies))).expect("motive");
    let mut session = NatNetSession::new(NatNetConfig::new(server, Mode::Unicast));
    let t = Duration::ZERO;
    session.handle_timeout(t);
    for _ in 0..3 {
        while let Some(x) = session.poll_transmit() {
            motive.handle_datagram(t, client, &x.payload).expect("request");
        }
        while let Some(reply) = motive.poll_reply() {
            session.handle_datagram(t, server, &reply.payload).expect("reply");
        }
    }
    while session.poll_event().is_some() {}
    let mut datagrams = Vec::with_capacity(frames);
    for k in 0..frames {
        let now = Duration::from_secs_f64(k as f64 / 120.0);
        motive.handle_tick(now).expect("tick");
        let (frame, _) = motive.poll_frame(now).expect("a frame");
        datagrams.push(frame);
    }
    (session, server, datagrams)
}

/// Handles one datagram the way the station loop does; returns the CRTP bytes produced.
fn forward(
    session: &mut NatNetSession,
    server: SocketAddr,
    flight: &mut Flight,
    t: f64,
    datagram: &[u8],
    out: &mut Vec<u8>,
) -> usize {
    let now = Duration::from_secs_f64(t);
    session.handle_datagram(now, server, datagram).expect("decodes");
    let mut packets = 0;
    while let Some(event) = session.poll_event() {
        if let Event::Frame(frame) = event {
            let bodies = frame.bodies.iter().map(|b| BodySample {
                id: b.id,
                name: b.name.as_deref(),
                position: b.position,
                orientation: b.orientation,
                valid: b.valid,
            });
            flight.handle_frame(t, bodies);
            while let Some(output) = flight.poll_output() {
                let FlightOutput::Forward(f) = output else { continue };
                let q = f.orientation.cast::<f32>();
                let q = q.quaternion();
                let p = f.position.cast::<f32>();
                let packet =
                    Uplink::ExternalPose { position_m: [p.x, p.y, p.z], quat_xyzw: [q.i, q.j, q.k, q.w] };
                out.clear();
                packet.encode(out);
                packets += 1;
            }
        }
    }
    packets
}

fn latency(c: &mut Criterion) {
    let mut group = c.benchmark_group("datagram_to_crtp");
    for n in [10, 50] {
        let fleet = fleet(n);
        let mut flight = Flight::new(&fleet, Planning::new(&fleet, None).expect("apf"), 0.0);
        let (mut session, server, datagrams) = motive(n, 20_000);
        let mut out = Vec::with_capacity(64);
        let mut k = 0usize;
        let mut t = 0.0;
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                k = (k + 1) % datagrams.len();
                t += 1.0 / 120.0;
                black_box(forward(&mut session, server, &mut flight, t, &datagrams[k], &mut out))
            })
        });
        // Percentiles over single frames.
        let mut samples = Vec::with_capacity(datagrams.len());
        for d in &datagrams {
            t += 1.0 / 120.0;
            let start = Instant::now();
            let packets = forward(&mut session, server, &mut flight, t, d, &mut out);
            samples.push(start.elapsed());
            assert_eq!(packets, n, "one external pose per drone");
        }
        samples.sort();
        let at = |q: f64| samples[((samples.len() - 1) as f64 * q) as usize];
        println!(
            "datagram_to_crtp/{n}: p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs over {} frames",
            at(0.5).as_secs_f64() * 1e6,
            at(0.99).as_secs_f64() * 1e6,
            at(1.0).as_secs_f64() * 1e6,
            samples.len()
        );
    }
    group.finish();
}

criterion_group!(benches, latency);
criterion_main!(benches);
