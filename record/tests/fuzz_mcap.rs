//! Fuzzing as a standing practice (docs/fuzzing.md) for the MCAP reader: property-based
//! generators over [`read_mocap`], the entry point `record/fuzz`'s `mcap` target drives, run
//! by every `cargo test`. Moved from `mocap/tests/fuzz_session.rs` with the reader; the seeds
//! and the NatNet datagram generators are copied from there (a test crate of rpf-mocap cannot
//! use rpf-record, which depends on it), so keep the two in step.
//!
//! Fed: recordings written by [`Recorder`], mutated, and MCAP files with attachments,
//! metadata and foreign channels built with the mcap writer, whose datagrams are real,
//! mutated, built from the documented layout with random versions, counts, ids, numbers,
//! clocks and floats, or random bytes. Nothing may panic, and every pose called valid is
//! finite with a unit quaternion. Cases per property: a few dozen by default;
//! `PROPTEST_CASES=N` sets them all.

use std::collections::BTreeMap;
use std::io::Cursor;
use std::time::Duration;

use proptest::prelude::*;
use rpf_mocap::{Event, NatNetSession, UpAxis};
use rpf_record::channels::DATAGRAMS;
use rpf_record::{Recorder, read_mocap};
use rpf_testkit::mutate::{apply, edits};
use rpf_testkit::natnet_gen::{datagram, natnet_fixture};
use rpf_testkit::proptest_config as config;

#[path = "../../mocap/tests/frame_checks/mod.rs"]
mod frame_checks;
use frame_checks::replay;

// ---------------------------------------------------------------------------------------
// The MCAP reader, on a file as `rpf replay` opens it

/// Motive's address in the recorded seed (the session fuzzing's server).
const SERVER: &str = "10.0.0.1:1510";

/// An MCAP recording of ours: the real datagrams at 120 Hz, and their decoded poses.
fn recorded_mcap() -> Vec<u8> {
    let mut rec = Recorder::new(Cursor::new(Vec::new()), &BTreeMap::new()).unwrap();
    let mut s = NatNetSession::passive(UpAxis::Y, None).unwrap();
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
        let datagrams =
            w.add_channel(0, DATAGRAMS.topic, DATAGRAMS.message_encoding(), &BTreeMap::new()).unwrap();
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

proptest! {
    #![proptest_config(config(24))]

    /// Our MCAP recordings, mutated: the entry point of `record/fuzz`'s `mcap` target.
    #[test]
    fn mutated_mcap_never_panics(e in edits(8)) {
        let seed = recorded_mcap();
        let mut bytes = seed.clone();
        apply(&mut bytes, &seed, &e);
        replay(&bytes, "r.mcap", read_mocap)?;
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
        replay(&bytes, "b.mcap", read_mocap)?;
        apply(&mut bytes, &seed, &e);
        replay(&bytes, "b.mcap", read_mocap)?;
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
    let rec = read_mocap(&write("r.mcap", &recorded_mcap()), UpAxis::Y).unwrap();
    assert_eq!((rec.len(), rec.truncated()), (7, None));
    let frame = natnet_fixture("mocapframe_packet_v3.bin");
    let messages = vec![
        (true, 1, natnet_fixture("serverinfo_packet_v3.bin")),
        (false, 2, b"{}".to_vec()),
        (true, 3, frame.clone()),
    ];
    let built = mcap_bytes(&[(5, b"hi".to_vec())], &messages, None);
    assert_eq!(read_mocap(&write("b.mcap", &built), UpAxis::Y).unwrap().len(), 1);
}
