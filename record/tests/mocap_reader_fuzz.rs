//! Property tests over the MCAP reader's entry point, [`read_mocap`] (issue 16): arbitrary
//! bytes and mutated copies of a recording never panic, and the recording itself still
//! replays. The other replay sources (CSV, pcap, pcapng) are rpf-mocap's, in
//! `mocap/tests/replay_fuzz.rs`; these are its MCAP half, moved here with the reader.
//!
//! Each property runs a few dozen cases so `cargo test` stays quick; set `PROPTEST_CASES`
//! for a longer run (docs/mocap.md, "Fuzzing the replay sources"), e.g.
//! `PROPTEST_CASES=5000 cargo test --release -p rpf-record --test mocap_reader_fuzz`.

use std::path::{Path, PathBuf};

use proptest::prelude::*;
use rpf_mocap::{Recording, UpAxis};
use rpf_record::{RecordError, read_mocap};
use rpf_testkit::mutate::{mutate, mutation};
use rpf_testkit::proptest_config as config;

mod mocap_support;

/// Writes `bytes` to a fresh file named `name` and reads it with `read`, which must not
/// panic (an error or a prefix of frames is fine).
fn read_back(name: &str, bytes: &[u8], read: fn(&Path) -> Result<Recording, RecordError>) -> usize {
    let dir = tempfile::tempdir().unwrap();
    let path: PathBuf = dir.path().join(name);
    std::fs::write(&path, bytes).unwrap();
    read(&path).map_or(0, |r| r.len())
}

fn mcap(path: &Path) -> Result<Recording, RecordError> {
    read_mocap(path, UpAxis::Y)
}

#[test]
fn the_unmutated_fixture_replays() {
    assert_eq!(read_back("t.mcap", &mocap_support::mcap_fixture(), mcap), 1);
}

proptest! {
    #![proptest_config(config(32))]

    #[test]
    fn arbitrary_bytes_never_panic_the_mcap_reader(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        read_back("a.mcap", &bytes, mcap);
        // With the MCAP magic in front, the reader gets past its first check.
        let mcap_file = [mcap::MAGIC, &bytes].concat();
        read_back("b.mcap", &mcap_file, mcap);
        prop_assert!(rpf_record::find_unsafe_mcap_record(&mcap_file).is_none_or(|r| r.offset < mcap_file.len()));
    }

    #[test]
    fn a_mutated_mcap_recording_never_panics(m in proptest::collection::vec(mutation(), 1..6)) {
        read_back("m.mcap", &mutate(mocap_support::mcap_fixture(), &m), mcap);
    }
}
