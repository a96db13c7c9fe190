//! Fuzzing as a standing practice (docs/fuzzing.md): property-based generators over the
//! entry points the cargo-fuzz targets in `mocap/fuzz/` drive, run by every `cargo test`.
//!
//! - the NatNet [`NatNetSession`], active (multicast and unicast, datagrams from the server's
//!   command port, its data port, another port and another host, on either socket) and
//!   passive, fed sequences of real Motive datagrams, mutations of them, datagrams built
//!   from the documented layout with random versions, counts, ids, numbers, clocks and
//!   floats, and random bytes, at random times with the timers run in between;
//! - each replay source of this crate, through its public entry point on a file:
//!   [`Recording::from_capture`] (the real pcapng capture mutated, and small pcap and pcapng
//!   files built by hand with random timestamp resolutions, tick counts, link types and
//!   interfaces) and [`Recording::from_motive_csv`] (the CSV export mutated field by field
//!   and byte by byte). Our MCAP recordings are rpf-record's format and reader: their
//!   generators are `record/tests/fuzz_mcap.rs`, over the same datagrams as here.
//!
//! Nothing may panic; the session's counters must account for every datagram, its
//! transmits go to the server only, and every pose called valid is finite with a unit
//! quaternion. Cases per property: a few dozen by default (the whole file runs in a few
//! seconds in debug); `PROPTEST_CASES=N` sets them all (CI's release step, `.ci/run`).

use std::net::SocketAddr;
use std::time::Duration;

use proptest::prelude::*;
use proptest::sample::Index;
use rpf_mocap::{
    Counters, DatagramVerdict, DropReason, Event, Inbound, Mode, NatNetConfig, NatNetSession, Recording,
    Transmit, UpAxis,
};
use rpf_testkit::mutate::{apply, edits};
use rpf_testkit::natnet_gen::{datagram, fixtures, natnet_fixture, ticks};
use rpf_testkit::proptest_config as config;

mod frame_checks;
use frame_checks::{check_frame, replay};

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

fn drain(s: &mut NatNetSession, server: SocketAddr, passive: bool) -> Result<(), TestCaseError> {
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
fn counted(c: &Counters, verdict: &Result<DatagramVerdict, rpf_mocap::MocapError>) -> u64 {
    match verdict {
        Err(_) => c.decode_errors,
        Ok(DatagramVerdict::Dropped(DropReason::Foreign)) => c.foreign,
        Ok(DatagramVerdict::Dropped(DropReason::Untrusted)) => c.untrusted,
        Ok(DatagramVerdict::Dropped(DropReason::Duplicate)) => c.duplicates,
        Ok(DatagramVerdict::Dropped(DropReason::Older)) => c.older,
        Ok(DatagramVerdict::Dropped(DropReason::Early)) => c.early_frames,
        Ok(_) => c.datagrams,
    }
}

/// Feeds `steps` to an active session in `mode`; the entry point of `mocap/fuzz`'s
/// `session` target.
fn run_active(mode: Mode, steps: &[Step]) -> Result<(), TestCaseError> {
    let server: SocketAddr = SERVER.parse().unwrap();
    let mut s = NatNetSession::new(NatNetConfig::new(server, mode));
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
        if !matches!(verdict, Ok(DatagramVerdict::Accepted | DatagramVerdict::Resynced)) {
            prop_assert_eq!(counted(after, &verdict), counted(&before, &verdict) + 1, "{:?}", verdict);
        }
        drain(&mut s, server, false)?;
    }
    Ok(())
}

fn run_passive(steps: &[Step]) -> Result<(), TestCaseError> {
    let mut s = NatNetSession::passive(UpAxis::Y, None).unwrap();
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
    let frame = natnet_fixture("mocapframe_packet_v3.bin");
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
