//! How a dry run in simulated time keeps to the wall clock.
//!
//! The dry run's clock is simulated (`rpf_sim::dryrun::DryRunClock::simulated`: tokio's
//! paused clock), so the flight itself never depends on how fast the machine is. Pacing only
//! decides how much wall time a simulated second takes: at `--speed X`, the station loop
//! holds its thread before each frame and tick until the wall clock has caught up with
//! `t / X`; at `--speed max` it never holds. Holding blocks the thread every task of the
//! dry run runs on, so the whole world stands still meanwhile: no timer fires, no packet
//! moves, and the order of what happens at each instant is the same at every speed.

use std::time::{Duration, Instant};

/// The longest a single hold lasts, s of wall time: a station time far ahead (a recording's
/// corrupt stamp) never freezes the process for long.
const MAX_HOLD_S: f64 = 1.0;

/// How fast a dry run in simulated time goes, in simulated seconds per wall second.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DryRunSpeed {
    /// This many simulated seconds per wall second (positive and finite).
    Times(f64),
    /// As fast as the machine computes it.
    Max,
}

impl std::fmt::Display for DryRunSpeed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DryRunSpeed::Times(x) => write!(f, "{x}×"),
            DryRunSpeed::Max => write!(f, "max"),
        }
    }
}

/// The station loop's pacing of simulated time against the wall clock.
#[derive(Debug)]
pub(crate) struct Pacer {
    pace: DryRunSpeed,
    /// The wall instant and station time of the first hold.
    start: Option<(Instant, f64)>,
}

impl Pacer {
    pub(crate) fn new(pace: DryRunSpeed) -> Self {
        Pacer { pace, start: None }
    }

    /// Blocks the thread until station time `t` is due on the wall clock.
    pub(crate) fn hold(&mut self, t: f64) {
        let DryRunSpeed::Times(speed) = self.pace else { return };
        let (wall, t0) = *self.start.get_or_insert_with(|| (Instant::now(), t));
        let ahead = ((t - t0) / speed).max(0.0);
        let due = wall + Duration::try_from_secs_f64(ahead).unwrap_or(Duration::MAX / 4);
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait.min(Duration::from_secs_f64(MAX_HOLD_S)));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_paced_run_holds_until_its_station_time_is_due_and_max_never_holds() {
        let mut max = Pacer::new(DryRunSpeed::Max);
        max.hold(0.0);
        max.hold(1e6);
        assert_eq!(max.start, None, "max keeps no wall clock");
        let mut paced = Pacer::new(DryRunSpeed::Times(10.0));
        let started = Instant::now();
        paced.hold(5.0);
        paced.hold(5.3);
        // 0.3 s of station time at 10×: at least 30 ms of wall time.
        assert!(started.elapsed() >= Duration::from_millis(30));
    }
}
