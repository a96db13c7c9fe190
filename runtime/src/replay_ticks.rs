//! A recording's timeline, checked before a replay waits on it.

use std::collections::VecDeque;
use std::time::Duration;

use rpf_mocap::PoseFrame;
use rpf_record::RecordedTick;
use rpf_station::duration::MAX_SECONDS;

/// How long after a recording's last mocap frame, beyond `land_timeout_s`, its recorded
/// ticks are still followed, s. When the frames end the replay lands every drone itself and
/// is over within `land_timeout_s` (docs/failsafes.md, Ctrl-C); a recorded tick much later
/// would only be waited for. A minute covers the ticks a station records after Motive went
/// quiet (drones holding, then landing, as their poses go stale and lost).
pub const TICKS_AFTER_LAST_FRAME_S: f64 = 60.0;

/// A recording whose frames cannot be replayed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("its mocap frames span {span_s:.0} s, more than a day ({MAX_SECONDS} s): a corrupt receive time?")]
pub struct SpanError {
    /// From the first frame's receive time to the last's, s.
    pub span_s: f64,
}

/// The recorded ticks a replay follows.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayTicks {
    /// The ticks kept.
    pub ticks: Vec<RecordedTick>,
    /// How many were dropped, being later than `limit_s`.
    pub dropped: usize,
    /// The last tick time followed, s.
    pub limit_s: f64,
    /// The last frame's station time, s.
    pub last_frame_s: f64,
}

/// Checks the recording's timeline: the frames span at most a day (a corrupt receive time
/// would otherwise be slept towards), and recorded ticks past the last frame by more than
/// `land_timeout_s` + [`TICKS_AFTER_LAST_FRAME_S`] are dropped (and counted). The ticks
/// themselves were range-checked when the file was read.
pub fn replay_ticks(
    frames: &VecDeque<PoseFrame>,
    origin: Option<Duration>,
    mut ticks: Vec<RecordedTick>,
    recorded_speed: f64,
    land_timeout_s: f64,
) -> Result<ReplayTicks, SpanError> {
    let received = || frames.iter().map(|f| f.received);
    let (Some(first), Some(last)) = (received().min(), received().max()) else {
        return Ok(ReplayTicks { ticks, dropped: 0, limit_s: f64::INFINITY, last_frame_s: 0.0 });
    };
    let span_s = last.saturating_sub(first).as_secs_f64();
    if span_s > MAX_SECONDS {
        return Err(SpanError { span_s });
    }
    let origin = origin.unwrap_or(first);
    let last_frame_s = last.saturating_sub(origin).as_secs_f64() * recorded_speed;
    let limit_s = last_frame_s + land_timeout_s.max(0.0) + TICKS_AFTER_LAST_FRAME_S;
    let before = ticks.len();
    ticks.retain(|k| k.t <= limit_s);
    Ok(ReplayTicks { dropped: before - ticks.len(), ticks, limit_s, last_frame_s })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames(received_s: &[u64]) -> VecDeque<PoseFrame> {
        let frame = |&s: &u64| PoseFrame {
            frame_number: 0,
            timestamp: 0.0,
            mid_exposure: None,
            server_latency: None,
            received: Duration::from_secs(s),
            models_changed: false,
            bodies: Vec::new(),
        };
        received_s.iter().map(frame).collect()
    }

    #[test]
    fn regression_16_ticks_long_after_the_last_frame_are_dropped_and_a_span_beyond_a_day_refused() {
        let origin = Some(Duration::from_secs(100));
        // Frames from 100 to 120 s: station time 0 to 20 s; with land_timeout_s 10, ticks up
        // to 90 s are kept.
        let ticks = |ts: &[f64]| ts.iter().map(|&t| RecordedTick { t, frames_before: None }).collect();
        let kept =
            replay_ticks(&frames(&[100, 110, 120]), origin, ticks(&[0.1, 20.0, 89.0, 91.0, 8e4]), 1.0, 10.0);
        let kept = kept.unwrap();
        assert_eq!(
            (kept.ticks, kept.dropped, kept.limit_s, kept.last_frame_s),
            (ticks(&[0.1, 20.0, 89.0]), 2, 90.0, 20.0)
        );
        let err = replay_ticks(&frames(&[100, 100 + 86_401]), origin, vec![], 1.0, 10.0).unwrap_err();
        assert_eq!(
            err.to_string(),
            "its mocap frames span 86401 s, more than a day (86400 s): a corrupt receive time?"
        );
    }
}
