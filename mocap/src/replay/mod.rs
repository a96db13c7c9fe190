//! Recorded pose streams.
//!
//! A [`Recording`] holds the frames of an MCAP recording of ours, a pcap/pcapng capture of
//! NatNet traffic, or a Motive CSV take export, decoded up front. The first two are
//! re-decoded from their raw datagrams through a passive [`NatNetSession`], the same code the live
//! client runs, on one path ([`Recording::from_datagrams`]): the capture reader here feeds
//! it, and so does rpf-record's MCAP reader (`rpf_record::read_mocap`; the MCAP format is
//! rpf-record's). Playing one is the station's business (rpf-runtime's recorded timeline,
//! which follows the recorded ticks as well as the frames).
//!
//! Recordings are loaded whole: about 100 MB per hour of a 10-body stream at 120 Hz. Fine
//! for lab sessions; a streaming reader is the way for day-long files.

mod capture;
mod csv;

use std::collections::VecDeque;
use std::net::SocketAddr;
use std::path::Path;
use std::time::Duration;

use crate::{Counters, Event, MocapError, NatNetSession, PoseFrame, UpAxis};

/// Recorded frames, decoded and in recorded order.
#[derive(Debug, Clone, Default)]
pub struct Recording {
    frames: VecDeque<PoseFrame>,
    counters: Counters,
    truncated: Option<String>,
}

impl Recording {
    /// Frames left.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// No frames left.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// What the re-decoding session counted (decode errors, other messages, …); zero for CSV.
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// Why reading stopped before the end of the file, if it did (a recording cut off by a
    /// crash ends at its last complete chunk; the reason is kept here).
    pub fn truncated(&self) -> Option<&str> {
        self.truncated.as_deref()
    }

    /// Recorded span from the first to the last frame's receive time.
    pub fn duration(&self) -> Duration {
        match (self.frames.front(), self.frames.back()) {
            (Some(a), Some(b)) => b.received.saturating_sub(a.received),
            _ => Duration::ZERO,
        }
    }

    /// Re-decodes recorded NatNet datagrams through a passive [`NatNetSession`], as
    /// [`Self::from_capture`] does. Each item is a datagram's receive time and bytes, in
    /// recorded order, or why the file ends early: that ends the recording there and is kept
    /// in [`Self::truncated`]. `file` names the recording in the debug log of datagrams that
    /// do not decode (the session counts them). rpf-record's MCAP reader feeds the messages
    /// of `/natnet/datagram` through here.
    pub fn from_datagrams<D: AsRef<[u8]>>(
        file: &Path,
        up_axis: UpAxis,
        datagrams: impl IntoIterator<Item = Result<(Duration, D), String>>,
    ) -> Result<Self, MocapError> {
        let mut decoder = Redecoder::new(file, up_axis)?;
        // A recording of ours keeps no source address; a passive session trusts any.
        let from = SocketAddr::from(([0, 0, 0, 0], 0));
        for datagram in datagrams {
            match datagram {
                Ok((received, bytes)) => decoder.feed(received, from, bytes.as_ref()),
                Err(why) => return Ok(decoder.finish(Some(why))),
            }
        }
        Ok(decoder.finish(None))
    }
}

/// Recorded datagrams re-decoded as they are fed, through a passive [`NatNetSession`]: the one
/// path of MCAP recordings ([`Recording::from_datagrams`]) and pcap/pcapng captures.
struct Redecoder<'a> {
    file: &'a Path,
    session: NatNetSession,
    frames: VecDeque<PoseFrame>,
}

impl<'a> Redecoder<'a> {
    fn new(file: &'a Path, up_axis: UpAxis) -> Result<Self, MocapError> {
        Ok(Self { file, session: NatNetSession::passive(up_axis, None)?, frames: VecDeque::new() })
    }

    /// Decodes the datagram `received` at that time from `from` and keeps the frames it
    /// completes; one that does not decode is logged at debug level.
    fn feed(&mut self, received: Duration, from: SocketAddr, datagram: &[u8]) {
        if let Err(e) = self.session.handle_datagram(received, from, datagram) {
            tracing::debug!("{}: datagram at {received:?}: {e}", self.file.display());
        }
        while let Some(event) = self.session.poll_event() {
            if let Event::Frame(f) = event {
                self.frames.push_back(f);
            }
        }
    }

    /// The frames so far, what the session counted, and why reading stopped early if it did.
    fn finish(self, truncated: Option<String>) -> Recording {
        Recording { frames: self.frames, counters: self.session.counters().clone(), truncated }
    }
}

impl Iterator for Recording {
    type Item = PoseFrame;

    fn next(&mut self) -> Option<PoseFrame> {
        self.frames.pop_front()
    }
}
