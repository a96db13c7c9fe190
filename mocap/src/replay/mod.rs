//! Pose sources: the live client and recorded streams behind one trait.
//!
//! A [`Recording`] holds the frames of an MCAP recording of ours, a pcap/pcapng capture of
//! NatNet traffic, or a Motive CSV take export, decoded up front. The first two are
//! re-decoded from their raw datagrams through a passive [`Session`], the same code the live
//! client runs. [`Replay`] plays a recording at its recorded pace (scaled by a speed
//! factor) or as fast as possible, on tokio's clock, so tests can run it in virtual time.
//!
//! Recordings are loaded whole: about 100 MB per hour of a 10-body stream at 120 Hz. Fine
//! for lab sessions; a streaming reader is the way for day-long files.

mod capture;
mod csv;
mod mcap;
mod mcap_guard;

use std::collections::VecDeque;
use std::future::Future;
use std::time::Duration;

use tokio::time::Instant;

use crate::{Counters, Error, Event, LiveClient, PoseFrame, Session};

pub use mcap_guard::{UnsafeMcapRecord, find_unsafe_mcap_record};

/// Anything that yields [`PoseFrame`]s: the live client, a replay, a simulated Motive seen
/// through a live client. The station takes one of these and cannot tell which it has.
pub trait PoseSource {
    /// The next frame; `Ok(None)` when a replay has ended (a live source never ends).
    fn next_frame(&mut self) -> impl Future<Output = Result<Option<PoseFrame>, Error>> + Send;
}

impl PoseSource for LiveClient {
    async fn next_frame(&mut self) -> Result<Option<PoseFrame>, Error> {
        LiveClient::next_frame(self).await.map(Some)
    }
}

/// A live client or a replay, chosen at run time (`rpf fly` / `rpf sim` vs `rpf replay`):
/// [`PoseSource`] is not object-safe, so the station holds this instead of a `dyn`.
#[derive(Debug)]
pub enum AnySource {
    /// Motive or a simulated Motive.
    Live(Box<LiveClient>),
    /// A recording.
    Replay(Replay),
}

impl PoseSource for AnySource {
    async fn next_frame(&mut self) -> Result<Option<PoseFrame>, Error> {
        match self {
            Self::Live(client) => PoseSource::next_frame(client.as_mut()).await,
            Self::Replay(replay) => replay.next_frame().await,
        }
    }
}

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

    fn from_session(session: &mut Session, frames: &mut VecDeque<PoseFrame>) {
        while let Some(event) = session.poll_event() {
            if let Event::Frame(f) = event {
                frames.push_back(f);
            }
        }
    }
}

impl Iterator for Recording {
    type Item = PoseFrame;

    fn next(&mut self) -> Option<PoseFrame> {
        self.frames.pop_front()
    }
}

/// How fast a [`Replay`] plays.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pacing {
    /// Each frame as soon as it is asked for.
    AsFastAsPossible,
    /// At the recorded receive times, sped up by this factor (1.0 = real time).
    Speed(f64),
}

/// The longest a paced [`Replay`] waits for one frame, s: a day. Recorded times come from
/// the file (a pcapng timestamp may lie centuries after the one before it), and neither a
/// `Duration` division nor an `Instant` addition may overflow on them.
pub const MAX_PACED_WAIT_S: f64 = 86_400.0;

/// When a frame recorded `offset` after the first is due, at `speed`, counted from `start`:
/// at most [`MAX_PACED_WAIT_S`] later, and never an overflow.
fn paced(start: Instant, offset: Duration, speed: f64) -> Instant {
    let secs = (offset.as_secs_f64() / speed).clamp(0.0, MAX_PACED_WAIT_S);
    let wait = Duration::try_from_secs_f64(secs).unwrap_or(Duration::ZERO);
    start.checked_add(wait).unwrap_or(start)
}

/// A [`Recording`] played as a [`PoseSource`]. Frames keep their recorded receive times.
#[derive(Debug)]
pub struct Replay {
    recording: Recording,
    pacing: Pacing,
    origin: Option<(Instant, Duration)>,
}

impl Replay {
    /// Plays `recording` at `pacing`; a speed must be finite and positive.
    pub fn new(recording: Recording, pacing: Pacing) -> Result<Self, Error> {
        if let Pacing::Speed(s) = pacing
            && !(s.is_finite() && s > 0.0)
        {
            return Err(Error::Config(format!("replay speed {s} must be a positive number")));
        }
        Ok(Self { recording, pacing, origin: None })
    }

    /// The recording still to play.
    pub fn recording(&self) -> &Recording {
        &self.recording
    }
}

impl PoseSource for Replay {
    async fn next_frame(&mut self) -> Result<Option<PoseFrame>, Error> {
        let Some(frame) = self.recording.next() else { return Ok(None) };
        if let Pacing::Speed(speed) = self.pacing {
            let (start, first) = *self.origin.get_or_insert((Instant::now(), frame.received));
            tokio::time::sleep_until(paced(start, frame.received.saturating_sub(first), speed)).await;
        }
        Ok(Some(frame))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test(start_paused = true)]
    async fn paced_waits_never_overflow_and_stay_within_a_day() {
        let start = Instant::now();
        // `Duration::div_f64` panicked on these, and `Instant + Duration` could overflow.
        assert_eq!(paced(start, Duration::MAX, 1e-300), start + Duration::from_secs(86_400));
        assert_eq!(
            paced(start, Duration::from_secs(u64::MAX / 2), 0.01),
            start + Duration::from_secs(86_400)
        );
        assert_eq!(paced(start, Duration::from_secs(3), 2.0), start + Duration::from_millis(1_500));
        assert_eq!(paced(start, Duration::ZERO, 1.0), start);
    }
}
