//! A guard in front of the mcap 0.26 reader: the records it panics on instead of failing.
//!
//! mcap 0.26's readers (`MessageStream`, `ChunkFlattener`, everything over its
//! `LinearReader` and `parse_record`) trust three lengths that come from the file:
//!
//! - an attachment record shorter than its header plus the 4-byte CRC: `parse_record`
//!   slices `body[header_len..body.len() - 4]` before any check, and panics ("slice index
//!   starts at 37 but ends at 33");
//! - a record inside an uncompressed chunk that is longer than what is left of the chunk:
//!   `compressed_remaining -= 9 + len` underflows (a panic with overflow checks, as in debug
//!   builds and tests; in release it wraps and the chunk swallows the rest of the file);
//! - a record length within 9 of `u64::MAX`: `9 + len` overflows the same way.
//!
//! [`find_unsafe_mcap_record`] walks the records (top level, inside uncompressed chunks
//! without allocating, and inside zstd chunks decompressed as the reader will) and says
//! where the first such record starts, so callers refuse the file with that byte
//! offset instead of handing it to the crate. docs/recording.md ("Upstream bugs") has the
//! reproduction.

const MAGIC_LEN: usize = 8;
/// Opcode (1 byte) and record length (8 bytes).
const RECORD_HEADER: usize = 9;
const OP_CHUNK: u8 = 0x06;
const OP_ATTACHMENT: u8 = 0x09;

/// A record the mcap 0.26 reader would panic on, found before it is read.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnsafeMcapRecord {
    /// Byte offset of the record (its opcode) in the file.
    pub offset: usize,
    /// What is wrong with it.
    pub reason: String,
}

impl std::fmt::Display for UnsafeMcapRecord {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "record at byte {}: {}", self.offset, self.reason)
    }
}

/// The first record of the MCAP file `bytes` that mcap 0.26 would panic on, if any. A file
/// that is merely cut off, or not MCAP at all, gives `None`: the reader reports those itself.
pub fn find_unsafe_mcap_record(bytes: &[u8]) -> Option<UnsafeMcapRecord> {
    let records = bytes.get(MAGIC_LEN..)?;
    scan(records, usize::MAX, true).map(|(at, reason)| UnsafeMcapRecord { offset: MAGIC_LEN + at, reason })
}

/// Walks the records in `region`; `limit` is how many bytes the enclosing chunk declares
/// (`usize::MAX` at the top level, where running out of bytes is only a cut-off file).
/// Returns the offset in `region` of the first unsafe record and why.
fn scan(region: &[u8], limit: usize, top_level: bool) -> Option<(usize, String)> {
    let mut pos = 0usize;
    loop {
        let left = limit.saturating_sub(pos);
        if left == 0 {
            return None;
        }
        if !top_level && left < RECORD_HEADER {
            // The reader reads the header past the chunk's end and underflows its count.
            return Some((pos, format!("a record header runs past its chunk ({left} bytes left)")));
        }
        // Out of bytes: a cut-off file, which the reader reports.
        let header = region.get(pos..pos.checked_add(RECORD_HEADER)?)?;
        let op = header[0];
        let len = u64::from_le_bytes(header[1..].try_into().ok()?);
        let fits_usize = usize::try_from(len).ok().filter(|l| l.checked_add(RECORD_HEADER).is_some());
        let Some(len) = fits_usize else {
            return Some((pos, format!("record length {len} overflows the reader's arithmetic")));
        };
        if !top_level && RECORD_HEADER + len > left {
            return Some((
                pos,
                format!("a record of {} bytes in a chunk with {left} left", RECORD_HEADER + len),
            ));
        }
        let body_start = pos + RECORD_HEADER;
        let body_end = body_start.saturating_add(len);
        let body = &region[body_start.min(region.len())..body_end.min(region.len())];
        let complete = body.len() == len;
        match op {
            OP_ATTACHMENT if complete => {
                if let Some(reason) = short_attachment(body) {
                    return Some((pos, reason));
                }
            }
            OP_CHUNK if top_level => {
                if let Some((at, reason)) = chunk_records(body, len) {
                    return Some((pos, format!("in the chunk, at its byte {at}: {reason}")));
                }
            }
            _ => {}
        }
        if !complete {
            return None;
        }
        pos = body_end;
    }
}

/// Why the reader would panic on this attachment body: too short for its header, data
/// length field and CRC together. A header that does not parse is an error, not a panic.
fn short_attachment(body: &[u8]) -> Option<String> {
    let mut at = 16usize; // log_time, create_time
    for _field in ["name", "media_type"] {
        let len = u32::from_le_bytes(body.get(at..at + 4)?.try_into().ok()?) as usize;
        let text = body.get(at + 4..(at + 4).checked_add(len)?)?;
        std::str::from_utf8(text).ok()?;
        at += 4 + len;
    }
    body.get(at..at + 8)?; // data_len
    let header_len = at + 8;
    (body.len() < header_len + 4).then(|| {
        format!(
            "attachment of {} bytes, too short for its {header_len}-byte header and 4-byte CRC",
            body.len()
        )
    })
}

/// The most a compressed chunk may declare it holds, uncompressed: rpf's chunks hold a
/// second of a flight (megabytes for a thousand drones); a larger one is refused rather
/// than inflated.
const MAX_UNCOMPRESSED: u64 = 256 * 1024 * 1024;

/// The records of a chunk body (`len` bytes declared, `body` the ones present), scanned:
/// an uncompressed chunk's in place, a zstd chunk's (rpf's recordings since issue 33)
/// decompressed up to its declared size, as the reader will. Another compression, or a
/// malformed chunk header, is the reader's own error.
fn chunk_records(body: &[u8], len: usize) -> Option<(usize, String)> {
    let compression_len = u32::from_le_bytes(body.get(28..32)?.try_into().ok()?) as usize;
    if compression_len != 0 {
        return zstd_chunk_records(body, compression_len);
    }
    let compressed_size = u64::from_le_bytes(body.get(32..40)?.try_into().ok()?);
    let compressed_size = usize::try_from(compressed_size).ok().filter(|&c| c <= len.saturating_sub(40))?;
    let records = &body[40..];
    scan(records, compressed_size, false).map(|(at, reason)| (40 + at, reason))
}

fn zstd_chunk_records(body: &[u8], compression_len: usize) -> Option<(usize, String)> {
    use std::io::Read as _;
    let name_end = 32usize.checked_add(compression_len)?;
    if body.get(32..name_end)? != b"zstd" {
        return None;
    }
    let uncompressed = u64::from_le_bytes(body.get(16..24)?.try_into().ok()?);
    if uncompressed > MAX_UNCOMPRESSED {
        return Some((
            16,
            format!("a chunk declaring {uncompressed} bytes uncompressed, more than rpf reads"),
        ));
    }
    let size = u64::from_le_bytes(body.get(name_end..name_end + 8)?.try_into().ok()?);
    let start = name_end + 8;
    let end = usize::try_from(size).ok().and_then(|s| start.checked_add(s))?.min(body.len());
    let mut records = Vec::new();
    let decoder = zstd::stream::read::Decoder::new(body.get(start..end)?).ok()?;
    // A stream that does not decode is the reader's error to report; what did decode is
    // scanned against the size the chunk declares.
    let _ = decoder.take(uncompressed).read_to_end(&mut records);
    if (records.len() as u64) < uncompressed {
        return None;
    }
    scan(&records, records.len(), false)
        .map(|(at, reason)| (start, format!("at byte {at} of its decompressed records: {reason}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(op: u8, body: &[u8]) -> Vec<u8> {
        let mut r = vec![op];
        r.extend_from_slice(&(body.len() as u64).to_le_bytes());
        r.extend_from_slice(body);
        r
    }

    fn attachment(extra: &[u8]) -> Vec<u8> {
        let mut body = vec![0u8; 16];
        for text in [&b"a"[..], b"b"] {
            body.extend_from_slice(&(text.len() as u32).to_le_bytes());
            body.extend_from_slice(text);
        }
        body.extend_from_slice(&0u64.to_le_bytes());
        body.extend_from_slice(extra);
        record(OP_ATTACHMENT, &body)
    }

    fn file(records: &[Vec<u8>]) -> Vec<u8> {
        let mut f = mcap::MAGIC.to_vec();
        records.iter().for_each(|r| f.extend_from_slice(r));
        f
    }

    #[test]
    fn finds_a_short_attachment_and_passes_a_whole_one() {
        assert_eq!(find_unsafe_mcap_record(&file(&[attachment(&[0; 4])])), None);
        let bad = find_unsafe_mcap_record(&file(&[attachment(&[0; 4]), attachment(&[0; 3])])).unwrap();
        assert_eq!(bad.offset, 8 + 47);
        assert!(bad.reason.contains("too short"), "{bad}");
    }

    #[test]
    fn finds_a_chunk_record_longer_than_its_chunk() {
        let inner = record(0x05, &[0; 20]);
        let mut chunk = vec![0u8; 40];
        chunk[32..40].copy_from_slice(&10u64.to_le_bytes());
        chunk.extend_from_slice(&inner);
        let bad = find_unsafe_mcap_record(&file(&[record(OP_CHUNK, &chunk)])).unwrap();
        assert!(bad.reason.contains("in a chunk with 10 left"), "{bad}");
        chunk[32..40].copy_from_slice(&(inner.len() as u64).to_le_bytes());
        assert_eq!(find_unsafe_mcap_record(&file(&[record(OP_CHUNK, &chunk)])), None);
    }

    #[test]
    fn finds_a_record_longer_than_its_zstd_chunk() {
        let zstd_chunk = |records: &[u8], declared: u64| {
            let packed = zstd::encode_all(records, 0).unwrap();
            let mut chunk = vec![0u8; 16];
            chunk.extend_from_slice(&declared.to_le_bytes());
            chunk.extend_from_slice(&0u32.to_le_bytes());
            chunk.extend_from_slice(&4u32.to_le_bytes());
            chunk.extend_from_slice(b"zstd");
            chunk.extend_from_slice(&(packed.len() as u64).to_le_bytes());
            chunk.extend_from_slice(&packed);
            file(&[record(OP_CHUNK, &chunk)])
        };
        let inner = record(0x05, &[0; 20]);
        assert_eq!(find_unsafe_mcap_record(&zstd_chunk(&inner, inner.len() as u64)), None);
        let mut cut = inner.clone();
        cut.truncate(15);
        let bad = find_unsafe_mcap_record(&zstd_chunk(&cut, cut.len() as u64)).unwrap();
        assert!(bad.reason.contains("decompressed records") && bad.reason.contains("with 15 left"), "{bad}");
        let bomb = find_unsafe_mcap_record(&zstd_chunk(&inner, u64::MAX)).unwrap();
        assert!(bomb.reason.contains("more than rpf reads"), "{bomb}");
    }

    #[test]
    fn a_cut_file_or_no_file_is_not_flagged() {
        let whole = file(&[attachment(&[0; 4])]);
        for cut in 0..whole.len() {
            assert_eq!(find_unsafe_mcap_record(&whole[..cut]), None, "cut at {cut}");
        }
    }
}
