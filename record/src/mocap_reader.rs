//! Reading the mocap side of an MCAP recording back: the raw datagrams, re-decoded.

use std::path::Path;
use std::time::Duration;

use rpf_mocap::{Recording, UpAxis};

use crate::RecordError;
use crate::channels::DATAGRAMS;
use crate::mcap_guard::find_unsafe_mcap_record;

/// Reads the mocap frames of an MCAP file written by [`Recorder`](crate::Recorder) (or a
/// [`FlightRecorder`](crate::FlightRecorder)), re-decoding the datagrams on
/// `/natnet/datagram` in file order through [`Recording::from_datagrams`], the path pcap and
/// pcapng captures take. A file cut off mid-write yields the frames of its complete chunks
/// and says where it stopped in [`Recording::truncated`].
pub fn read_mocap(path: &Path, up_axis: UpAxis) -> Result<Recording, RecordError> {
    let bytes = rpf_files::read(path, u64::MAX, "a recording")
        .map_err(|source| RecordError::Read { path: path.to_path_buf(), source })?;
    // mcap 0.26 panics on some malformed records: refuse those before it reads them.
    if let Some(bad) = find_unsafe_mcap_record(&bytes) {
        return Err(RecordError::Malformed {
            path: path.to_path_buf(),
            offset: bad.offset,
            reason: bad.reason,
        });
    }
    let stream = mcap::MessageStream::new_with_options(&bytes, mcap::read::Options::IgnoreEndMagic.into())
        .map_err(|source| RecordError::Open { path: path.to_path_buf(), source })?;
    let datagrams = stream.filter_map(|message| match message {
        Ok(m) if m.channel.topic == DATAGRAMS.topic => Some(Ok((Duration::from_nanos(m.log_time), m.data))),
        Ok(_) => None,
        Err(e) => Some(Err(format!("{}: {e}", path.display()))),
    });
    Recording::from_datagrams(path, up_axis, datagrams)
        .map_err(|source| RecordError::Mocap { path: path.to_path_buf(), source })
}
