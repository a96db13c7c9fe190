//! Pacing a stream down to a rate: which mocap frames a radio forwards so that it sends
//! external poses at its `pose_rate_hz`, the rate the radio budget ([`rpf_fleet::budget`])
//! counted, and no more.
//!
//! Frames arrive at the mocap rate with jitter; the pace keeps the long-run rate exact (each
//! slot is one period after the last, not after the frame that filled it) without bursting
//! after a gap (a slot missed by more than a period is dropped, not made up).

/// Decides which events of a faster stream go through at `rate_hz`.
#[derive(Clone, Debug, PartialEq)]
pub struct RatePacer {
    period: f64,
    next: Option<f64>,
}

impl RatePacer {
    /// A pace of `rate_hz` events per second (a non-positive or non-finite rate lets
    /// everything through).
    pub fn new(rate_hz: f64) -> Self {
        let period = if rate_hz.is_finite() && rate_hz > 0.0 { 1.0 / rate_hz } else { 0.0 };
        RatePacer { period, next: None }
    }

    /// Whether the event at `now` (s) goes through; the first one always does.
    pub fn admit(&mut self, now: f64) -> bool {
        // Half a millisecond of slack: a 120 Hz stream paced to 60 Hz must not drop every
        // other frame's partner because of timestamp jitter.
        const SLACK_S: f64 = 5e-4;
        match self.next {
            Some(next) if now + SLACK_S < next => false,
            Some(next) => {
                // On time: the next slot follows this one; late by more than a period: restart.
                self.next =
                    Some(if now - next < self.period { next + self.period } else { now + self.period });
                true
            }
            None => {
                self.next = Some(now + self.period);
                true
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn admitted(rate: f64, times: impl Iterator<Item = f64>) -> usize {
        let mut p = RatePacer::new(rate);
        times.filter(|t| p.admit(*t)).count()
    }

    #[test]
    fn halves_a_jittery_120_hz_stream_to_60() {
        // Ten seconds of 120 Hz frames with ±0.3 ms of deterministic jitter.
        let frames = (0..1200).map(|k| k as f64 / 120.0 + 3e-4 * ((k * 7 % 5) as f64 - 2.0) / 2.0);
        assert_eq!(admitted(60.0, frames), 600);
    }

    #[test]
    fn keeps_the_long_run_rate_of_an_uneven_ratio() {
        let frames = (0..1200).map(|k| k as f64 / 120.0);
        let n = admitted(50.0, frames);
        assert!((499..=501).contains(&n), "{n}");
    }

    #[test]
    fn does_not_burst_after_a_gap() {
        let mut p = RatePacer::new(10.0);
        assert!(p.admit(0.0));
        assert!(!p.admit(0.05));
        // A two-second gap: one frame through, then the rate again.
        assert!(p.admit(2.0));
        assert!(!p.admit(2.01));
        assert!(!p.admit(2.05));
        assert!(p.admit(2.1));
    }

    #[test]
    fn a_rate_of_zero_admits_everything() {
        assert_eq!(admitted(0.0, (0..10).map(f64::from)), 10);
    }
}
