//! Property tests over every replay source's entry point (issue 16): arbitrary bytes and
//! mutated copies of the fixtures never panic, and the fixtures themselves still replay. Our
//! MCAP recordings are rpf-record's format and reader: their properties are in
//! `record/tests/mocap_reader_fuzz.rs`.
//!
//! Each property runs a few dozen cases so `cargo test` stays quick; set `PROPTEST_CASES`
//! for a longer run (docs/mocap.md, "Fuzzing the replay sources"), e.g.
//! `PROPTEST_CASES=5000 cargo test --release -p rpf-mocap --test replay_fuzz`.

use std::path::{Path, PathBuf};

use proptest::prelude::*;
use rpf_mocap::{Recording, UpAxis};
use rpf_testkit::mutate::{mutate, mutation};
use rpf_testkit::proptest_config as config;

mod replay_support;

fn fixture(path: &str) -> Vec<u8> {
    std::fs::read(replay_support::fixtures().join(path)).unwrap()
}

/// Writes `bytes` to a fresh file named `name` and reads it with `read`, which must not
/// panic (an error or a prefix of frames is fine).
fn read_back(name: &str, bytes: &[u8], read: fn(&Path) -> Result<Recording, rpf_mocap::MocapError>) -> usize {
    let dir = tempfile::tempdir().unwrap();
    let path: PathBuf = dir.path().join(name);
    std::fs::write(&path, bytes).unwrap();
    read(&path).map_or(0, |r| r.len())
}

fn csv(path: &Path) -> Result<Recording, rpf_mocap::MocapError> {
    Recording::from_motive_csv(path, UpAxis::Y)
}

fn capture(path: &Path) -> Result<Recording, rpf_mocap::MocapError> {
    Recording::from_capture(path, UpAxis::Y)
}

#[test]
fn the_unmutated_fixtures_replay() {
    assert_eq!(read_back("take.csv", &fixture("motive-csv/take.csv"), csv), 4);
    assert_eq!(read_back("t.pcapng", &fixture("natnet-motive21/raw/traffic.pcapng"), capture), 518);
}

proptest! {
    #![proptest_config(config(32))]

    #[test]
    fn arbitrary_bytes_never_panic_any_source(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        read_back("a.csv", &bytes, csv);
        read_back("a.pcapng", &bytes, capture);
        // With each format's magic in front, the parsers get past their first check.
        let pcapng = [&[0x0a, 0x0d, 0x0d, 0x0a][..], &bytes].concat();
        read_back("b.pcapng", &pcapng, capture);
        let pcap = [&[0xd4, 0xc3, 0xb2, 0xa1][..], &bytes].concat();
        read_back("b.pcap", &pcap, capture);
    }

    #[test]
    fn a_mutated_motive_csv_never_panics(m in proptest::collection::vec(mutation(), 1..6)) {
        read_back("m.csv", &mutate(fixture("motive-csv/take.csv"), &m), csv);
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
