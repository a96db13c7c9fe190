//! Fuzzing as a standing practice (docs/fuzzing.md): property-based generators over the
//! entry points the cargo-fuzz targets in `mocap/fuzz/` drive, run by every `cargo test`.
//!
//! - the NatNet [`Session`], active (multicast and unicast, datagrams from the server's
//!   command port, its data port, another port and another host, on either socket) and
//!   passive, fed sequences of real Motive datagrams, mutations of them, datagrams built
//!   from the documented layout with random versions, counts, ids, numbers, clocks and
//!   floats, and random bytes, at random times with the timers run in between;
//! - each replay source, through its public entry point on a file: [`Recording::from_mcap`]
//!   (recordings written by [`Recorder`], mutated, and MCAP files with attachments, metadata
//!   and foreign channels built with the mcap writer), [`Recording::from_capture`] (the real
//!   pcapng capture mutated, and small pcap and pcapng files built by hand with random
//!   timestamp resolutions, tick counts, link types and interfaces) and
//!   [`Recording::from_motive_csv`] (the CSV export mutated field by field and byte by byte).
//!
//! Nothing may panic; the session's counters must account for every datagram, its
//! transmits go to the server only, and every pose called valid is finite with a unit
//! quaternion. Cases per property: a few dozen by default (the whole file runs in a few
//! seconds in debug); `PROPTEST_CASES=N` sets them all (CI's release step, `.ci/run`).

use std::collections::BTreeMap;
use std::io::Cursor;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;

use proptest::prelude::*;
use proptest::sample::Index;
use rpf_mocap::natnet::{
    ConnectionInfo, DataSet, FrameOfData, FrameTiming, ModelDef, RawSection, RigidBody, RigidBodyDef,
    ServerInfo, Version,
};
use rpf_mocap::{
    Counters, DATAGRAM_TOPIC, DropReason, Event, Inbound, Mode, PoseFrame, Recorder, Recording, Session,
    SessionConfig, Transmit, UpAxis, Verdict,
};
use rpf_testkit::proptest_config as config;

// ---------------------------------------------------------------------------------------
// Seeds and mutations

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures")
}

fn natnet_fixture(name: &str) -> Vec<u8> {
    std::fs::read(fixtures().join("natnet-motive21").join(name)).unwrap()
}

/// The real Motive 2.1 datagrams (NatNet 3.0).
const DATAGRAMS: [&str; 9] = [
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

/// 32-bit words that break parsers: counts and lengths at their limits, floats that are not
/// numbers or are far beyond any arena.
const WORDS: [[u8; 4]; 14] = [
    (-1i32).to_le_bytes(),
    0i32.to_le_bytes(),
    1i32.to_le_bytes(),
    i32::MAX.to_le_bytes(),
    i32::MIN.to_le_bytes(),
    (1i32 << 24).to_le_bytes(),
    0xffffu32.to_le_bytes(),
    f32::NAN.to_le_bytes(),
    f32::INFINITY.to_le_bytes(),
    f32::NEG_INFINITY.to_le_bytes(),
    f32::MAX.to_le_bytes(),
    1e25f32.to_le_bytes(),
    (-0.0f32).to_le_bytes(),
    f32::MIN_POSITIVE.to_le_bytes(),
];

/// One edit of a seed (libFuzzer's mutations, in miniature).
#[derive(Debug, Clone)]
enum Edit {
    Set(Index, u8),
    Flip(Index, u8),
    Word(Index, usize),
    Truncate(Index),
    Insert(Index, Vec<u8>),
    Remove(Index, u8),
    /// Copies a run of the other seed over this one.
    Splice(Index, Index, u8),
    /// Repeats a run of this seed in place.
    Repeat(Index, u8, u8),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        3 => (any::<Index>(), any::<u8>()).prop_map(|(i, b)| Edit::Set(i, b)),
        2 => (any::<Index>(), 0u8..8).prop_map(|(i, b)| Edit::Flip(i, b)),
        4 => (any::<Index>(), 0..WORDS.len()).prop_map(|(i, w)| Edit::Word(i, w)),
        1 => any::<Index>().prop_map(Edit::Truncate),
        1 => (any::<Index>(), proptest::collection::vec(any::<u8>(), 1..16)).prop_map(|(i, b)| Edit::Insert(i, b)),
        1 => (any::<Index>(), any::<u8>()).prop_map(|(i, n)| Edit::Remove(i, n)),
        1 => (any::<Index>(), any::<Index>(), any::<u8>()).prop_map(|(a, b, n)| Edit::Splice(a, b, n)),
        1 => (any::<Index>(), 1u8..32, 1u8..4).prop_map(|(i, n, k)| Edit::Repeat(i, n, k)),
    ]
}

fn edits(max: usize) -> impl Strategy<Value = Vec<Edit>> {
    proptest::collection::vec(edit(), 0..=max)
}

fn apply(bytes: &mut Vec<u8>, other: &[u8], edits: &[Edit]) {
    for e in edits {
        let len = bytes.len();
        match e {
            Edit::Set(i, b) if len > 0 => bytes[i.index(len)] = *b,
            Edit::Flip(i, bit) if len > 0 => bytes[i.index(len)] ^= 1 << bit,
            Edit::Word(i, w) if len >= 4 => {
                let at = i.index(len - 3);
                bytes[at..at + 4].copy_from_slice(&WORDS[*w]);
            }
            Edit::Truncate(i) => bytes.truncate(i.index(len + 1)),
            Edit::Insert(i, b) => {
                let at = i.index(len + 1);
                bytes.splice(at..at, b.iter().copied());
            }
            Edit::Remove(i, n) if len > 0 => {
                let at = i.index(len);
                bytes.drain(at..(at + usize::from(*n)).min(len));
            }
            Edit::Splice(i, j, n) if len > 0 && !other.is_empty() => {
                let at = i.index(len);
                let from = j.index(other.len());
                let n = usize::from(*n).min(len - at).min(other.len() - from);
                bytes[at..at + n].copy_from_slice(&other[from..from + n]);
            }
            Edit::Repeat(i, n, k) if len > 0 => {
                let at = i.index(len);
                let run = bytes[at..(at + usize::from(*n)).min(len)].to_vec();
                for _ in 0..*k {
                    bytes.splice(at..at, run.iter().copied());
                }
            }
            _ => {}
        }
    }
}

// ---------------------------------------------------------------------------------------
// NatNet datagrams from the documented layout

fn float() -> impl Strategy<Value = f32> {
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

fn version() -> impl Strategy<Value = Version> {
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
fn layout() -> impl Strategy<Value = Version> {
    prop::sample::select(vec![
        Version::new(3, 0, 0, 0),
        Version::new(3, 1, 0, 0),
        Version::new(4, 0, 0, 0),
        Version::V4_1,
    ])
}

fn server_info() -> impl Strategy<Value = Vec<u8>> {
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

fn model_def() -> impl Strategy<Value = Vec<u8>> {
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

fn rigid_body() -> impl Strategy<Value = RigidBody> {
    (-3i32..8, [float(), float(), float()], [float(), float(), float(), float()], float(), any::<u16>())
        .prop_map(|(id, position, orientation, mean_marker_error, params)| RigidBody {
            id,
            position,
            orientation,
            mean_marker_error,
            params,
        })
}

fn ticks() -> impl Strategy<Value = u64> {
    prop_oneof![Just(0u64), Just(u64::MAX), 0u64..1 << 40, any::<u64>()]
}

fn raw_section() -> impl Strategy<Value = RawSection> {
    (prop_oneof![Just(0i32), -2i32..4, any::<i32>()], proptest::collection::vec(any::<u8>(), 0..24))
        .prop_map(|(count, payload)| RawSection { count, payload })
}

fn frame() -> impl Strategy<Value = Vec<u8>> {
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
fn datagram() -> impl Strategy<Value = Vec<u8>> {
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

// ---------------------------------------------------------------------------------------
// The session

const SERVER: &str = "10.0.0.1:1510";

/// Who sends a datagram, and how long after the one before.
#[derive(Debug, Clone)]
struct Step {
    from: u8,
    via: Inbound,
    wait: Duration,
    timeout: bool,
    datagram: Vec<u8>,
}

fn wait() -> impl Strategy<Value = Duration> {
    prop_oneof![
        8 => (0u64..20).prop_map(Duration::from_millis),
        2 => (0u64..3_000).prop_map(Duration::from_millis),
        1 => Just(Duration::from_secs(u64::MAX / 2)),
        1 => Just(Duration::MAX),
    ]
}

fn steps(max: usize) -> impl Strategy<Value = Vec<Step>> {
    let step =
        (0u8..4, prop_oneof![Just(Inbound::Command), Just(Inbound::Data)], wait(), any::<bool>(), datagram())
            .prop_map(|(from, via, wait, timeout, datagram)| Step { from, via, wait, timeout, datagram });
    proptest::collection::vec(step, 1..max)
}

fn sender(from: u8) -> SocketAddr {
    match from {
        0 => SERVER,
        1 => "10.0.0.1:1511",
        2 => "10.0.0.1:40000",
        _ => "10.0.0.2:1510",
    }
    .parse()
    .unwrap()
}

/// What every frame out of a session must satisfy.
fn check_frame(f: &PoseFrame) -> Result<(), TestCaseError> {
    for b in &f.bodies {
        if b.valid {
            prop_assert!(b.position.iter().all(|c| c.is_finite()), "valid body {} at {:?}", b.id, b.position);
            let norm = b.orientation.iter().map(|c| f64::from(*c).powi(2)).sum::<f64>().sqrt();
            prop_assert!((norm - 1.0).abs() < 1e-3, "valid body {} with |q| = {norm}", b.id);
        }
    }
    for t in [f.mid_exposure, f.server_latency].into_iter().flatten() {
        prop_assert!(t.is_finite() && t >= 0.0, "frame time {t}");
    }
    let _ = f.to_json().to_string();
    Ok(())
}

fn drain(s: &mut Session, server: SocketAddr, passive: bool) -> Result<(), TestCaseError> {
    while let Some(Transmit { destination, payload }) = s.poll_transmit() {
        prop_assert!(!passive, "a passive session sent {payload:?}");
        prop_assert_eq!(destination, server);
    }
    while let Some(event) = s.poll_event() {
        if let Event::Frame(f) = event {
            check_frame(&f)?;
        }
    }
    let stats = s.stats();
    let _ = (stats.receive_rate(), stats.loss_ratio(), stats.server_latency(), stats.receive_delay());
    Ok(())
}

/// The counter that `verdict` must have moved by one.
fn counted(c: &Counters, verdict: &Result<Verdict, rpf_mocap::Error>) -> u64 {
    match verdict {
        Err(_) => c.decode_errors,
        Ok(Verdict::Dropped(DropReason::Foreign)) => c.foreign,
        Ok(Verdict::Dropped(DropReason::Untrusted)) => c.untrusted,
        Ok(Verdict::Dropped(DropReason::Duplicate)) => c.duplicates,
        Ok(Verdict::Dropped(DropReason::Older)) => c.older,
        Ok(Verdict::Dropped(DropReason::Early)) => c.early_frames,
        Ok(_) => c.datagrams,
    }
}

/// Feeds `steps` to an active session in `mode`; the entry point of `mocap/fuzz`'s
/// `session` target.
fn run_active(mode: Mode, steps: &[Step]) -> Result<(), TestCaseError> {
    let server: SocketAddr = SERVER.parse().unwrap();
    let mut s = Session::new(SessionConfig::new(server, mode));
    let mut now = Duration::ZERO;
    s.handle_timeout(now);
    for (n, step) in steps.iter().enumerate() {
        now = now.saturating_add(step.wait);
        if step.timeout
            && let Some(at) = s.poll_timeout()
        {
            s.handle_timeout(at.max(now));
        }
        let before = s.counters().clone();
        let verdict = s.handle_datagram_on(now, step.via, sender(step.from), &step.datagram);
        let after = s.counters();
        prop_assert_eq!(after.datagrams, n as u64 + 1, "every datagram counted");
        if !matches!(verdict, Ok(Verdict::Accepted | Verdict::Resynced)) {
            prop_assert_eq!(counted(after, &verdict), counted(&before, &verdict) + 1, "{:?}", verdict);
        }
        drain(&mut s, server, false)?;
    }
    Ok(())
}

fn run_passive(steps: &[Step]) -> Result<(), TestCaseError> {
    let mut s = Session::passive(UpAxis::Y, None).unwrap();
    let mut now = Duration::ZERO;
    for step in steps {
        now = now.saturating_add(step.wait);
        let _ = s.handle_datagram(now, sender(step.from), &step.datagram);
        s.handle_timeout(now);
        drain(&mut s, sender(0), true)?;
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(48))]

    /// The NatNet client, multicast and unicast, never panics and accounts for every datagram.
    #[test]
    fn session_never_panics(unicast in any::<bool>(), steps in steps(24)) {
        let mode = if unicast { Mode::Unicast } else { Mode::Multicast };
        run_active(mode, &steps)?;
    }

    /// The replaying listener, fed the same, never panics and never sends.
    #[test]
    fn passive_session_never_panics(steps in steps(24)) {
        run_passive(&steps)?;
    }
}

// ---------------------------------------------------------------------------------------
// Replay sources, each on a file as `rpf replay` opens it

/// Reads `bytes` as `open` would from a file and consumes every frame.
fn replay(
    bytes: &[u8],
    name: &str,
    open: fn(&Path, UpAxis) -> Result<Recording, rpf_mocap::Error>,
) -> Result<(), TestCaseError> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, bytes).unwrap();
    for up in [UpAxis::Y, UpAxis::Z] {
        if let Ok(rec) = open(&path, up) {
            let _ = (rec.duration(), rec.truncated().map(str::len), rec.counters().frames);
            for f in rec {
                check_frame(&f)?;
            }
        }
    }
    Ok(())
}

/// An MCAP recording of ours: the real datagrams at 120 Hz, and their decoded poses.
fn recorded_mcap() -> Vec<u8> {
    let mut rec = Recorder::new(Cursor::new(Vec::new()), &BTreeMap::new()).unwrap();
    let mut s = Session::passive(UpAxis::Y, None).unwrap();
    let from = SERVER.parse().unwrap();
    let frame = natnet_fixture("mocapframe_packet_v3.bin");
    let mut datagrams =
        vec![natnet_fixture("serverinfo_packet_v3.bin"), natnet_fixture("modeldef_packet_v3.bin")];
    for n in 0..6i32 {
        let mut f = frame.clone();
        f[4..8].copy_from_slice(&(1000 + n).to_le_bytes());
        datagrams.push(f);
    }
    datagrams.push(natnet_fixture("mocapframe_packet_occluded_v3.bin"));
    for (i, d) in datagrams.iter().enumerate() {
        let t = Duration::from_secs(1_700_000_000) + Duration::from_micros(8_333 * i as u64);
        rec.record_datagram(t, d).unwrap();
        let _ = s.handle_datagram(t, from, d);
        while let Some(e) = s.poll_event() {
            if let Event::Frame(f) = e {
                rec.record_frame(&f).unwrap();
            }
        }
    }
    rec.finish().unwrap().into_inner()
}

/// An MCAP file with what our recorder never writes: attachments, metadata, a foreign
/// channel, datagram messages at random log times.
fn mcap_bytes(
    attachments: &[(u64, Vec<u8>)],
    messages: &[(bool, u64, Vec<u8>)],
    chunk: Option<u64>,
) -> Vec<u8> {
    let options = mcap::WriteOptions::new().compression(None).profile("").chunk_size(chunk);
    let mut cursor = Cursor::new(Vec::new());
    {
        let mut w = options.create(&mut cursor).unwrap();
        let datagrams = w.add_channel(0, DATAGRAM_TOPIC, "natnet", &BTreeMap::new()).unwrap();
        let other = w.add_channel(0, "/elsewhere", "json", &BTreeMap::new()).unwrap();
        let meta = mcap::records::Metadata {
            name: "fleet".into(),
            metadata: BTreeMap::from([("k".into(), "v".into())]),
        };
        w.write_metadata(&meta).unwrap();
        for (i, (on_datagrams, log_time, data)) in messages.iter().enumerate() {
            let header = mcap::records::MessageHeader {
                channel_id: if *on_datagrams { datagrams } else { other },
                sequence: i as u32,
                log_time: *log_time,
                publish_time: *log_time,
            };
            w.write_to_known_channel(&header, data).unwrap();
        }
        for (log_time, data) in attachments {
            let a = mcap::Attachment {
                log_time: *log_time,
                create_time: 0,
                name: "note".into(),
                media_type: "text/plain".into(),
                data: data.as_slice().into(),
            };
            w.attach(&a).unwrap();
        }
        w.finish().unwrap();
    }
    cursor.into_inner()
}

/// The real capture (518 frames of one body, Y-up, Motive 2.1).
fn pcapng_fixture() -> Vec<u8> {
    std::fs::read(fixtures().join("natnet-motive21/raw/traffic.pcapng")).unwrap()
}

/// `payload` from Motive's address and `port`, in Ethernet, IPv4 and UDP headers.
fn udp_frame(port: u16, payload: &[u8]) -> Vec<u8> {
    let builder = etherparse::PacketBuilder::ethernet2([1; 6], [2; 6])
        .ipv4([10, 0, 0, 1], [239, 255, 42, 99], 8)
        .udp(port, port);
    let mut out = Vec::with_capacity(builder.size(payload.len()));
    builder.write(&mut out, payload).unwrap();
    out
}

fn pad4(v: &mut Vec<u8>) {
    while !v.len().is_multiple_of(4) {
        v.push(0);
    }
}

fn block(out: &mut Vec<u8>, kind: u32, body: &[u8]) {
    let len = (12 + body.len()) as u32;
    out.extend_from_slice(&kind.to_le_bytes());
    out.extend_from_slice(&len.to_le_bytes());
    out.extend_from_slice(body);
    out.extend_from_slice(&len.to_le_bytes());
}

/// A pcapng file by hand (not with pcap-file's writer, so that every field can be odd):
/// one section, interfaces with `if_tsresol` set as given, packets of `(interface, ticks,
/// frame)`.
fn pcapng(interfaces: &[(u16, Option<u8>)], packets: &[(u32, u64, Vec<u8>)]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut shb = Vec::new();
    shb.extend_from_slice(&0x1A2B_3C4Du32.to_le_bytes());
    shb.extend_from_slice(&1u16.to_le_bytes());
    shb.extend_from_slice(&0u16.to_le_bytes());
    shb.extend_from_slice(&(-1i64).to_le_bytes());
    block(&mut out, 0x0A0D_0D0A, &shb);
    for (link, resolution) in interfaces {
        let mut idb = Vec::new();
        idb.extend_from_slice(&link.to_le_bytes());
        idb.extend_from_slice(&0u16.to_le_bytes());
        idb.extend_from_slice(&65_535u32.to_le_bytes());
        if let Some(r) = resolution {
            idb.extend_from_slice(&9u16.to_le_bytes());
            idb.extend_from_slice(&1u16.to_le_bytes());
            idb.push(*r);
            pad4(&mut idb);
        }
        idb.extend_from_slice(&[0; 4]);
        block(&mut out, 1, &idb);
    }
    for (interface, ticks, data) in packets {
        let mut epb = Vec::new();
        epb.extend_from_slice(&interface.to_le_bytes());
        epb.extend_from_slice(&((ticks >> 32) as u32).to_le_bytes());
        epb.extend_from_slice(&(*ticks as u32).to_le_bytes());
        epb.extend_from_slice(&(data.len() as u32).to_le_bytes());
        epb.extend_from_slice(&(data.len() as u32).to_le_bytes());
        epb.extend_from_slice(data);
        pad4(&mut epb);
        block(&mut out, 6, &epb);
    }
    out
}

/// A classic pcap file: microsecond or nanosecond magic, Ethernet, packets of
/// `(seconds, fraction, frame)`.
fn pcap(nanos: bool, packets: &[(u32, u32, Vec<u8>)]) -> Vec<u8> {
    let magic: u32 = if nanos { 0xa1b2_3c4d } else { 0xa1b2_c3d4 };
    let mut out = magic.to_le_bytes().to_vec();
    for word in [2u16, 4] {
        out.extend_from_slice(&word.to_le_bytes());
    }
    for word in [0u32, 0, 65_535, 1] {
        out.extend_from_slice(&word.to_le_bytes());
    }
    for (secs, frac, data) in packets {
        for word in [*secs, *frac, data.len() as u32, data.len() as u32] {
            out.extend_from_slice(&word.to_le_bytes());
        }
        out.extend_from_slice(data);
    }
    out
}

fn natnet_payloads() -> impl Strategy<Value = Vec<(u16, Vec<u8>)>> {
    let port = prop_oneof![Just(1510u16), Just(1511u16), any::<u16>()];
    proptest::collection::vec((port, datagram()), 1..10)
}

fn csv_fixture() -> String {
    std::fs::read_to_string(fixtures().join("motive-csv/take.csv")).unwrap()
}

/// Field values a Motive export never holds.
const CSV_VALUES: [&str; 16] = [
    "",
    "NaN",
    "nan",
    "inf",
    "-inf",
    "1e20",
    "-1e20",
    "1e300",
    "1e400",
    "-0",
    "99999999999999999999",
    "0x10",
    "1,5",
    "\"",
    "Rigid Body",
    "\u{feff}",
];

/// One edit of the CSV at the level of its lines and fields.
#[derive(Debug, Clone)]
enum CsvEdit {
    Field(Index, Index, usize),
    /// A value in the time column of a data row.
    Time(Index, usize),
    DropLine(Index),
    CopyLine(Index, Index),
    AddColumn(Index),
}

fn csv_edit() -> impl Strategy<Value = CsvEdit> {
    prop_oneof![
        6 => (any::<Index>(), any::<Index>(), 0..CSV_VALUES.len()).prop_map(|(l, f, v)| CsvEdit::Field(l, f, v)),
        2 => (any::<Index>(), 0..CSV_VALUES.len()).prop_map(|(l, v)| CsvEdit::Time(l, v)),
        1 => any::<Index>().prop_map(CsvEdit::DropLine),
        1 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| CsvEdit::CopyLine(a, b)),
        1 => any::<Index>().prop_map(CsvEdit::AddColumn),
    ]
}

fn apply_csv(text: &str, edits: &[CsvEdit]) -> String {
    let mut lines: Vec<Vec<String>> =
        text.lines().map(|l| l.split(',').map(str::to_owned).collect()).collect();
    for e in edits {
        if lines.is_empty() {
            break;
        }
        let n = lines.len();
        match e {
            CsvEdit::Field(l, f, v) => {
                let line = &mut lines[l.index(n)];
                if !line.is_empty() {
                    let i = f.index(line.len());
                    line[i] = CSV_VALUES[*v].to_owned();
                }
            }
            CsvEdit::Time(l, v) => {
                let header = lines.iter().position(|l| l.first().is_some_and(|c| c == "Frame"));
                let first = header.map_or(0, |h| h + 1);
                if first < n {
                    let line = &mut lines[first + l.index(n - first)];
                    if line.len() > 1 {
                        line[1] = CSV_VALUES[*v].to_owned();
                    }
                }
            }
            CsvEdit::DropLine(l) => {
                lines.remove(l.index(n));
            }
            CsvEdit::CopyLine(a, b) => {
                let line = lines[a.index(n)].clone();
                lines.insert(b.index(n + 1), line);
            }
            CsvEdit::AddColumn(l) => lines[l.index(n)].push("1".into()),
        }
    }
    lines.iter().map(|l| l.join(",") + "\n").collect()
}

proptest! {
    #![proptest_config(config(24))]

    /// Our MCAP recordings, mutated: the entry point of `mocap/fuzz`'s `mcap` target.
    #[test]
    fn mutated_mcap_never_panics(e in edits(8)) {
        let seed = recorded_mcap();
        let mut bytes = seed.clone();
        apply(&mut bytes, &seed, &e);
        replay(&bytes, "r.mcap", Recording::from_mcap)?;
    }

    /// MCAP files with attachments, metadata and odd log times, whole or cut and edited.
    #[test]
    fn built_mcap_never_panics(
        attachments in proptest::collection::vec((any::<u64>(), proptest::collection::vec(any::<u8>(), 0..40)), 0..3),
        messages in proptest::collection::vec(
            (any::<bool>(), prop_oneof![Just(u64::MAX), any::<u64>(), 0u64..1 << 40], datagram()),
            0..8,
        ),
        chunk in prop_oneof![Just(None), (16u64..4096).prop_map(Some)],
        e in edits(3),
    ) {
        let seed = mcap_bytes(&attachments, &messages, chunk);
        let mut bytes = seed.clone();
        replay(&bytes, "b.mcap", Recording::from_mcap)?;
        apply(&mut bytes, &seed, &e);
        replay(&bytes, "b.mcap", Recording::from_mcap)?;
    }

    /// The real pcapng capture, mutated: the entry point of `mocap/fuzz`'s `capture` target.
    #[test]
    fn mutated_pcapng_never_panics(e in edits(8)) {
        let seed = pcapng_fixture();
        let mut bytes = seed.clone();
        apply(&mut bytes, &seed, &e);
        replay(&bytes, "t.pcapng", Recording::from_capture)?;
    }

    /// pcapng files by hand: any timestamp resolution (base 10 and base 2), tick counts up
    /// to u64::MAX, link types the reader does and does not know, undeclared interfaces.
    #[test]
    fn built_pcapng_never_panics(
        interfaces in proptest::collection::vec(
            (prop_oneof![Just(1u16), Just(101u16), Just(113u16), any::<u16>()], proptest::option::of(any::<u8>())),
            0..3,
        ),
        payloads in natnet_payloads(),
        times in proptest::collection::vec((0u32..3, ticks()), 10),
        e in edits(2),
    ) {
        let packets: Vec<_> = payloads
            .iter()
            .zip(times.iter().cycle())
            .map(|((port, p), (interface, t))| (*interface, *t, udp_frame(*port, p)))
            .collect();
        let seed = pcapng(&interfaces, &packets);
        let mut bytes = seed.clone();
        replay(&bytes, "b.pcapng", Recording::from_capture)?;
        apply(&mut bytes, &seed, &e);
        replay(&bytes, "b.pcapng", Recording::from_capture)?;
    }

    /// Classic pcap files by hand, with any seconds and fractions.
    #[test]
    fn built_pcap_never_panics(
        nanos in any::<bool>(),
        payloads in natnet_payloads(),
        times in proptest::collection::vec((any::<u32>(), any::<u32>()), 10),
        e in edits(2),
    ) {
        let packets: Vec<_> = payloads
            .iter()
            .zip(times.iter().cycle())
            .map(|((port, p), (s, f))| (*s, *f, udp_frame(*port, p)))
            .collect();
        let seed = pcap(nanos, &packets);
        let mut bytes = seed.clone();
        replay(&bytes, "b.pcap", Recording::from_capture)?;
        apply(&mut bytes, &seed, &e);
        replay(&bytes, "b.pcap", Recording::from_capture)?;
    }

    /// The Motive CSV export, its fields replaced by values Motive never writes, lines
    /// dropped and repeated, then bytes edited: the entry point of `mocap/fuzz`'s `csv` target.
    #[test]
    fn mutated_csv_never_panics(fields in proptest::collection::vec(csv_edit(), 0..8), e in edits(2)) {
        let seed = csv_fixture();
        let mut bytes = apply_csv(&seed, &fields).into_bytes();
        replay(&bytes, "take.csv", Recording::from_motive_csv)?;
        apply(&mut bytes, seed.as_bytes(), &e);
        replay(&bytes, "take.csv", Recording::from_motive_csv)?;
    }
}

/// The seeds themselves read back: a generator whose seed does not parse explores nothing.
#[test]
fn the_seeds_parse() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, bytes: &[u8]| {
        let p = dir.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        p
    };
    let rec = Recording::from_mcap(&write("r.mcap", &recorded_mcap()), UpAxis::Y).unwrap();
    assert_eq!((rec.len(), rec.truncated()), (7, None));
    let frame = natnet_fixture("mocapframe_packet_v3.bin");
    let messages = vec![
        (true, 1, natnet_fixture("serverinfo_packet_v3.bin")),
        (false, 2, b"{}".to_vec()),
        (true, 3, frame.clone()),
    ];
    let built = mcap_bytes(&[(5, b"hi".to_vec())], &messages, None);
    assert_eq!(Recording::from_mcap(&write("b.mcap", &built), UpAxis::Y).unwrap().len(), 1);
    let serverinfo = udp_frame(1510, &natnet_fixture("serverinfo_packet_v3.bin"));
    let packets = vec![(0, 1_000, serverinfo.clone()), (0, 2_000, udp_frame(1511, &frame))];
    let rec =
        Recording::from_capture(&write("b.pcapng", &pcapng(&[(1, Some(6))], &packets)), UpAxis::Y).unwrap();
    assert_eq!(rec.len(), 1);
    let packets = vec![(1, 0, serverinfo), (1, 500, udp_frame(1511, &frame))];
    assert_eq!(
        Recording::from_capture(&write("b.pcap", &pcap(false, &packets)), UpAxis::Y).unwrap().len(),
        1
    );
    let csv = apply_csv(&csv_fixture(), &[]);
    assert_eq!(Recording::from_motive_csv(&write("t.csv", csv.as_bytes()), UpAxis::Y).unwrap().len(), 4);
}
