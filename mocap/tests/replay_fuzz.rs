//! Property tests over every replay source's entry point (issue 16): arbitrary bytes and
//! mutated copies of the fixtures never panic, and the fixtures themselves still replay.
//!
//! Each property runs a few dozen cases so `cargo test` stays quick; set `PROPTEST_CASES`
//! for a longer run (docs/mocap.md, "Fuzzing the replay sources"), e.g.
//! `PROPTEST_CASES=5000 cargo test --release -p rpf-mocap --test replay_fuzz`.

use std::path::{Path, PathBuf};

use proptest::prelude::*;
use rpf_mocap::{Recording, UpAxis};

mod replay_support;

fn cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(default)
}

fn config(default: u32) -> ProptestConfig {
    ProptestConfig { cases: cases(default), failure_persistence: None, ..ProptestConfig::default() }
}

fn fixture(path: &str) -> Vec<u8> {
    std::fs::read(replay_support::fixtures().join(path)).unwrap()
}

/// One change to a file: overwrite a byte, overwrite a little-endian length field with an
/// arbitrary value (the fields these formats trust), insert bytes, or cut the file.
#[derive(Clone, Debug)]
enum Mutation {
    Byte(usize, u8),
    Word(usize, u64, usize),
    Insert(usize, Vec<u8>),
    Cut(usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        4 => (any::<usize>(), any::<u8>()).prop_map(|(at, b)| Mutation::Byte(at, b)),
        3 => (any::<usize>(), any::<u64>(), prop_oneof![Just(2usize), Just(4), Just(8)])
            .prop_map(|(at, v, n)| Mutation::Word(at, v, n)),
        1 => (any::<usize>(), proptest::collection::vec(any::<u8>(), 1..16))
            .prop_map(|(at, bytes)| Mutation::Insert(at, bytes)),
        1 => any::<usize>().prop_map(Mutation::Cut),
    ]
}

fn mutate(mut bytes: Vec<u8>, mutations: &[Mutation]) -> Vec<u8> {
    for m in mutations {
        let len = bytes.len().max(1);
        match m {
            Mutation::Byte(at, b) => {
                if let Some(x) = bytes.get_mut(at % len) {
                    *x = *b;
                }
            }
            Mutation::Word(at, v, n) => {
                let at = at % len;
                for (k, b) in v.to_le_bytes().iter().take(*n).enumerate() {
                    if let Some(x) = bytes.get_mut(at + k) {
                        *x = *b;
                    }
                }
            }
            Mutation::Insert(at, more) => {
                let at = at % (bytes.len() + 1);
                bytes.splice(at..at, more.iter().copied());
            }
            Mutation::Cut(at) => bytes.truncate(at % len),
        }
    }
    bytes
}

/// Writes `bytes` to a fresh file named `name` and reads it with `read`, which must not
/// panic (an error or a prefix of frames is fine).
fn read_back(name: &str, bytes: &[u8], read: fn(&Path) -> Result<Recording, rpf_mocap::Error>) -> usize {
    let dir = tempfile::tempdir().unwrap();
    let path: PathBuf = dir.path().join(name);
    std::fs::write(&path, bytes).unwrap();
    read(&path).map_or(0, |r| r.len())
}

fn csv(path: &Path) -> Result<Recording, rpf_mocap::Error> {
    Recording::from_motive_csv(path, UpAxis::Y)
}

fn capture(path: &Path) -> Result<Recording, rpf_mocap::Error> {
    Recording::from_capture(path, UpAxis::Y)
}

fn mcap(path: &Path) -> Result<Recording, rpf_mocap::Error> {
    Recording::from_mcap(path, UpAxis::Y)
}

#[test]
fn the_unmutated_fixtures_replay() {
    assert_eq!(read_back("take.csv", &fixture("motive-csv/take.csv"), csv), 4);
    assert_eq!(read_back("t.pcapng", &fixture("natnet-motive21/raw/traffic.pcapng"), capture), 518);
    assert_eq!(read_back("t.mcap", &replay_support::mcap_fixture(), mcap), 1);
}

proptest! {
    #![proptest_config(config(32))]

    #[test]
    fn arbitrary_bytes_never_panic_any_source(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        read_back("a.csv", &bytes, csv);
        read_back("a.pcapng", &bytes, capture);
        read_back("a.mcap", &bytes, mcap);
        // With each format's magic in front, the parsers get past their first check.
        let pcapng = [&[0x0a, 0x0d, 0x0d, 0x0a][..], &bytes].concat();
        read_back("b.pcapng", &pcapng, capture);
        let pcap = [&[0xd4, 0xc3, 0xb2, 0xa1][..], &bytes].concat();
        read_back("b.pcap", &pcap, capture);
        let mcap_file = [mcap::MAGIC, &bytes].concat();
        read_back("b.mcap", &mcap_file, mcap);
        prop_assert!(rpf_mocap::find_unsafe_mcap_record(&mcap_file).is_none_or(|r| r.offset < mcap_file.len()));
    }

    #[test]
    fn a_mutated_motive_csv_never_panics(m in proptest::collection::vec(mutation(), 1..6)) {
        read_back("m.csv", &mutate(fixture("motive-csv/take.csv"), &m), csv);
    }

    #[test]
    fn a_mutated_mcap_recording_never_panics(m in proptest::collection::vec(mutation(), 1..6)) {
        read_back("m.mcap", &mutate(replay_support::mcap_fixture(), &m), mcap);
    }
}

proptest! {
    // The capture is 218 kB of 518 frames: fewer cases, each decodes the whole stream.
    #![proptest_config(config(12))]

    #[test]
    fn a_mutated_pcapng_capture_never_panics(m in proptest::collection::vec(mutation(), 1..6)) {
        read_back("m.pcapng", &mutate(fixture("natnet-motive21/raw/traffic.pcapng"), &m), capture);
    }
}
