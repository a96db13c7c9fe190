//! Replaying our MCAP recordings: the raw datagrams, re-decoded.

use std::collections::VecDeque;
use std::net::SocketAddr;
use std::path::Path;
use std::time::Duration;

use super::Recording;
use super::mcap_guard::find_unsafe_mcap_record;
use crate::record::DATAGRAM_TOPIC;
use crate::{Error, Session, UpAxis};

impl Recording {
    /// Reads an MCAP file written by [`Recorder`](crate::Recorder), re-decoding the
    /// datagrams on `/natnet/datagram` in file order. A file cut off mid-write yields the
    /// frames of its complete chunks and says where it stopped in [`Self::truncated`].
    pub fn from_mcap(path: &Path, up_axis: UpAxis) -> Result<Self, Error> {
        let bytes = std::fs::read(path).map_err(|source| Error::File { path: path.to_path_buf(), source })?;
        // mcap 0.26 panics on some malformed records: refuse those before it reads them.
        if let Some(bad) = find_unsafe_mcap_record(&bytes) {
            return Err(Error::Malformed {
                path: path.to_path_buf(),
                offset: bad.offset,
                reason: bad.reason,
            });
        }
        let mut session = Session::passive(up_axis, None)?;
        let mut frames = VecDeque::new();
        let mut truncated = None;
        let stream =
            mcap::MessageStream::new_with_options(&bytes, mcap::read::Options::IgnoreEndMagic.into())
                .map_err(|source| Error::Mcap { what: format!("open {}", path.display()), source })?;
        for message in stream {
            let message = match message {
                Ok(m) => m,
                Err(e) => {
                    truncated = Some(format!("{}: {e}", path.display()));
                    break;
                }
            };
            if message.channel.topic != DATAGRAM_TOPIC {
                continue;
            }
            let received = Duration::from_nanos(message.log_time);
            if let Err(e) =
                session.handle_datagram(received, SocketAddr::from(([0, 0, 0, 0], 0)), &message.data)
            {
                tracing::debug!("{}: datagram at {received:?}: {e}", path.display());
            }
            Self::from_session(&mut session, &mut frames);
        }
        Ok(Self { frames, counters: session.counters().clone(), truncated })
    }
}
