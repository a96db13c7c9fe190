//! MCAP inputs that panicked the mcap 0.26 reader (issue 16): each is now a typed error
//! naming the file and the byte offset, and the good fixture still replays (moved from
//! `mocap/tests/integration/replay_inputs.rs` with the reader).

use rpf_mocap::UpAxis;
use rpf_record::{RecordError, read_mocap};

use crate::mocap_support;
use mocap_support::mcap_fixture;

/// `file` with an attachment record 3 bytes short of its CRC inserted after the header
/// record, and where it went.
fn with_short_attachment(file: &[u8]) -> (Vec<u8>, usize) {
    let header_len = u64::from_le_bytes(file[9..17].try_into().unwrap()) as usize;
    let at = 8 + 9 + header_len;
    // log_time, create_time, name "", media_type "", data_len 0, then 1 byte of 4 of CRC.
    let mut body = vec![0u8; 16 + 4 + 4 + 8];
    body.push(0);
    let mut record = vec![0x09];
    record.extend_from_slice(&(body.len() as u64).to_le_bytes());
    record.extend_from_slice(&body);
    let mut out = file[..at].to_vec();
    out.extend_from_slice(&record);
    out.extend_from_slice(&file[at..]);
    (out, at)
}

#[test]
fn regression_16_an_mcap_attachment_too_short_for_its_crc_is_an_error_not_a_panic_in_mcap() {
    let good = mcap_fixture();
    let (bad, at) = with_short_attachment(&good);
    // The upstream bug, as docs/recording.md reports it: mcap 0.26 panics on these bytes.
    let upstream = std::panic::catch_unwind(|| {
        let stream = mcap::MessageStream::new_with_options(&bad, mcap::read::Options::IgnoreEndMagic.into());
        stream.map(|s| s.count())
    });
    assert!(upstream.is_err(), "mcap 0.26 no longer panics on a short attachment: drop the guard?");
    assert_eq!(rpf_record::find_unsafe_mcap_record(&good), None);
    assert_eq!(rpf_record::find_unsafe_mcap_record(&bad).map(|r| r.offset), Some(at));

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("short.mcap");
    std::fs::write(&path, &bad).unwrap();
    let err = read_mocap(&path, UpAxis::Y).unwrap_err();
    assert!(matches!(err, RecordError::Malformed { offset, .. } if offset == at), "{err}");
    assert!(err.to_string().contains("too short for its") && err.to_string().contains("CRC"), "{err}");
    std::fs::write(&path, &good).unwrap();
    assert_eq!(read_mocap(&path, UpAxis::Y).unwrap().len(), 1);
}

/// `MAGIC`, then one uncompressed chunk declaring 10 bytes of records and holding a
/// 29-byte schema record (opcode 0x03).
fn chunk_with_an_overlong_record() -> Vec<u8> {
    let mut chunk = vec![0u8; 40];
    chunk[32..40].copy_from_slice(&10u64.to_le_bytes());
    chunk.push(0x03);
    chunk.extend_from_slice(&20u64.to_le_bytes());
    chunk.extend_from_slice(&[0; 20]);
    let mut file = mcap::MAGIC.to_vec();
    file.push(0x06);
    file.extend_from_slice(&(chunk.len() as u64).to_le_bytes());
    file.extend_from_slice(&chunk);
    file
}

#[test]
fn regression_16_an_mcap_chunk_record_longer_than_its_chunk_is_an_error() {
    let bad = chunk_with_an_overlong_record();
    // Upstream (with overflow checks, as in tests): `compressed_remaining -= 9 + len` underflows.
    let upstream = std::panic::catch_unwind(|| {
        let stream = mcap::MessageStream::new_with_options(&bad, mcap::read::Options::IgnoreEndMagic.into());
        stream.map(|s| s.count())
    });
    assert!(upstream.is_err(), "mcap 0.26 no longer panics on an overlong chunk record");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("chunk.mcap");
    std::fs::write(&path, &bad).unwrap();
    let err = read_mocap(&path, UpAxis::Y).unwrap_err().to_string();
    assert!(err.contains("chunk.mcap: byte 8: in the chunk, at its byte 40: a record of 29 bytes"), "{err}");
}
