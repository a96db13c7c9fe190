//! Fuzzing as a standing practice (docs/fuzzing.md): a property-based generator over the
//! entry point of `link/fuzz`'s `decode` target, stronger than the random bytes of the
//! codec's unit proptests: packets laid out as docs/link.md's table lays them (every port
//! and channel, every documented length, the kind byte of every command, both header
//! forms), their words set to the floats and integers that break decoders (NaN, ±∞,
//! `f32::MAX`, −1, `u32::MAX`, …), then mutated (bytes set, cut, lengthened past 31).
//!
//! Both directions must answer without a panic; whatever decodes re-encodes within
//! [`MAX_PACKET`] bytes to bytes that decode and re-encode to the same bytes. Cases: a few
//! hundred by default; `PROPTEST_CASES=N` sets them (CI's release step, `.ci/run`).

use proptest::prelude::*;
use proptest::sample::Index;
use rpf_link::codec::{Downlink, MAX_PACKET, Uplink};
use rpf_testkit::proptest_config as config;

/// Packet lengths of docs/link.md's table (header included), and the CRTP limit around.
const LENGTHS: [usize; 14] = [1, 2, 3, 4, 6, 8, 11, 13, 16, 18, 24, 25, 30, 31];

/// First payload bytes the codec dispatches on (setpoint types, HL, supervisor, log and
/// TOC commands).
const KINDS: [u8; 16] =
    [0x00, 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08, 0x09, 0x0a, 0x0c, 0x81, 0x82, 0x8c, 0xff];

const WORDS: [u32; 12] = [
    0x7fc0_0000, // NaN
    0x7f80_0000, // +∞
    0xff80_0000, // −∞
    0x7f7f_ffff, // f32::MAX
    0x0000_0001, // the smallest subnormal
    0x8000_0000, // −0
    0x3f80_0000, // 1.0
    0xffff_ffff,
    0xc000_0000, // the identity quaternion, compressed
    0x0000_ffff,
    0x0000_0000,
    0x4cbe_bc20, // 1e8
];

/// A packet built from the documented layout, then edited.
#[derive(Debug, Clone)]
struct Packet {
    port: u8,
    channel: u8,
    legacy_bits: bool,
    kind: usize,
    len: usize,
    words: Vec<(Index, usize)>,
    bytes: Vec<(Index, u8)>,
    extra: Vec<u8>,
}

fn packet() -> impl Strategy<Value = Packet> {
    (
        0u8..16,
        0u8..4,
        any::<bool>(),
        0..KINDS.len(),
        0..LENGTHS.len(),
        proptest::collection::vec((any::<Index>(), 0..WORDS.len()), 0..6),
        proptest::collection::vec((any::<Index>(), any::<u8>()), 0..3),
        prop_oneof![8 => Just(Vec::new()), 1 => proptest::collection::vec(any::<u8>(), 1..8)],
    )
        .prop_map(|(port, channel, legacy_bits, kind, len, words, bytes, extra)| Packet {
            port,
            channel,
            legacy_bits,
            kind,
            len: LENGTHS[len],
            words,
            bytes,
            extra,
        })
}

fn build(p: &Packet) -> Vec<u8> {
    let header = (p.port << 4) | p.channel | if p.legacy_bits { 0x0c } else { 0 };
    let mut out = vec![0u8; p.len];
    out[0] = header;
    if p.len > 1 {
        out[1] = KINDS[p.kind];
    }
    for (at, w) in &p.words {
        if p.len >= 6 {
            // Words at any offset past the header and kind byte: floats need not be aligned.
            let i = 2 + at.index(p.len - 5);
            out[i..i + 4].copy_from_slice(&WORDS[*w].to_le_bytes());
        }
    }
    for (at, b) in &p.bytes {
        let i = at.index(out.len());
        out[i] = *b;
    }
    out.extend_from_slice(&p.extra);
    out
}

/// The entry point, with its invariants.
fn decode(bytes: &[u8]) -> Result<(), TestCaseError> {
    if let Ok(packet) = Uplink::decode(bytes) {
        let mut out = Vec::new();
        packet.encode(&mut out);
        prop_assert!(out.len() <= MAX_PACKET, "{:?} re-encodes to {} bytes", packet, out.len());
        let again = Uplink::decode(&out);
        prop_assert!(again.is_ok(), "{:?} → {:02x?} → {:?}", packet, out, again);
        let mut twice = Vec::new();
        again.unwrap().encode(&mut twice);
        prop_assert_eq!(&out, &twice);
    }
    if let Ok(packet) = Downlink::decode(bytes) {
        let mut out = Vec::new();
        packet.encode(&mut out);
        prop_assert!(out.len() <= MAX_PACKET, "{:?} re-encodes to {} bytes", packet, out.len());
        let again = Downlink::decode(&out);
        prop_assert!(again.is_ok(), "{:?} → {:02x?} → {:?}", packet, out, again);
        let mut twice = Vec::new();
        again.unwrap().encode(&mut twice);
        prop_assert_eq!(&out, &twice);
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(512))]

    /// Packets of the documented shapes with hostile words and a few edits.
    #[test]
    fn structured_packets_decode_or_fail_cleanly(p in packet()) {
        decode(&build(&p))?;
    }
}

/// Every documented port, channel, kind and length once, with every word: the generator's
/// space, exhaustively at its coarsest.
#[test]
fn every_shape_with_every_word() {
    for port in 0..16u8 {
        for channel in 0..4u8 {
            for kind in KINDS {
                for len in LENGTHS {
                    for word in WORDS {
                        let mut bytes = vec![0u8; len];
                        bytes[0] = (port << 4) | channel | if port % 2 == 0 { 0x0c } else { 0 };
                        if len > 1 {
                            bytes[1] = kind;
                        }
                        // The word everywhere past the kind byte, at every alignment.
                        for (i, b) in bytes.iter_mut().enumerate().skip(2) {
                            *b = word.to_le_bytes()[(i - 2) % 4];
                        }
                        decode(&bytes).unwrap();
                    }
                }
            }
        }
    }
}
