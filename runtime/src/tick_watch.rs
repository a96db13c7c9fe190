//! The station loop's watch over its own ticks: how long since the last one, against the
//! planner's period and the firmware's setpoint watchdog.
//!
//! A drone task sends a setpoint only when the loop hands it a new one, so a loop that
//! stalls (a write that blocks, a machine that freezes, a tick that computes too long) is a
//! drone without setpoints. The firmware levels out after 0.5 s without one and cuts its
//! motors at 2 s (docs/failsafes.md, "The station process dies"). Sans-IO: the loop passes
//! each tick's station time in, so the rules run in virtual time in tests and replays.

/// A gap between two ticks, s, past which the drones the station streamed to have been
/// without a setpoint for as long as the firmware's watchdog allows (500 ms): they levelled
/// out and drifted uncommanded, so the fleet lands (on board, through the high-level
/// commander, which needs no stream) before anything else goes wrong.
pub const STALL_S: f64 = 0.5;

/// Late ticks in a row (each a whole period late or more) after which the fleet lands: a
/// station that has run at half its rate or less for this long plans from older poses than
/// the safety filter's one-tick look-ahead assumes, and is likely to stall past [`STALL_S`]
/// next. Ten, not fewer: a loaded machine misses a tick now and then (a sped-up dry run
/// shares two cores with the tests), which is no reason to end a flight.
pub const SLOW_TICKS: u32 = 10;

/// What the watch made of a tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TickVerdict {
    /// Within half a period of its time.
    OnTime,
    /// Late (counted): `gap` s since the previous tick; `tell` when the operator should
    /// hear of it (the first, then at most once a second).
    Late {
        /// Seconds since the previous tick.
        gap: f64,
        /// Log it.
        tell: bool,
    },
    /// A gap of [`STALL_S`] or more while drones were streamed setpoints: land all.
    Stalled {
        /// Seconds since the previous tick.
        gap: f64,
    },
    /// [`SLOW_TICKS`] late ticks in a row while drones were streamed setpoints: land all.
    Slow {
        /// The last gap, s.
        gap: f64,
    },
}

/// The loop's tick record.
#[derive(Debug)]
pub struct TickWatch {
    period: f64,
    last: Option<f64>,
    late_in_a_row: u32,
    told: f64,
    landed: bool,
    /// Ticks later than half a period, counted over the run.
    pub late: u64,
    /// The longest gap between two ticks, s.
    pub longest_gap_s: f64,
}

impl TickWatch {
    /// A watch for ticks every `period` s.
    pub fn new(period: f64) -> Self {
        TickWatch {
            period,
            last: None,
            late_in_a_row: 0,
            told: f64::NEG_INFINITY,
            landed: false,
            late: 0,
            longest_gap_s: 0.0,
        }
    }

    /// A tick at station time `t`; `streaming`: some drone was being streamed setpoints
    /// (flying or holding) since the previous tick. A stall or a slow run lands the fleet
    /// once; later ones are only counted.
    pub fn tick(&mut self, t: f64, streaming: bool) -> TickVerdict {
        let Some(last) = self.last.replace(t) else { return TickVerdict::OnTime };
        let gap = t - last;
        if !gap.is_finite() || gap <= self.period * 1.5 {
            self.late_in_a_row = 0;
            return TickVerdict::OnTime;
        }
        self.late += 1;
        self.longest_gap_s = self.longest_gap_s.max(gap);
        if gap >= self.period * 2.0 {
            self.late_in_a_row += 1;
        } else {
            self.late_in_a_row = 0;
        }
        if streaming && !self.landed {
            if gap >= STALL_S {
                self.landed = true;
                return TickVerdict::Stalled { gap };
            }
            if self.late_in_a_row >= SLOW_TICKS {
                self.landed = true;
                return TickVerdict::Slow { gap };
            }
        }
        let tell = t - self.told >= 1.0;
        if tell {
            self.told = t;
        }
        TickVerdict::Late { gap, tell }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Ticks at `times` (station seconds), every one with drones streamed `streaming`.
    fn run(times: &[f64], streaming: bool) -> (TickWatch, Vec<TickVerdict>) {
        let mut w = TickWatch::new(0.1);
        let verdicts = times.iter().map(|&t| w.tick(t, streaming)).collect();
        (w, verdicts)
    }

    #[test]
    fn ticks_on_their_period_are_on_time_and_jitter_within_half_a_period_is_too() {
        let (w, v) = run(&[0.0, 0.1, 0.2, 0.34, 0.4, 0.5], true);
        assert!(v.iter().all(|v| *v == TickVerdict::OnTime), "{v:?}");
        assert_eq!(w.late, 0);
    }

    #[test]
    fn a_late_tick_is_counted_and_told_once_a_second() {
        let (w, v) = run(&[0.0, 0.3, 0.4, 0.7, 0.8, 1.1, 1.2, 1.55], true);
        assert_eq!(v[1], TickVerdict::Late { gap: 0.3, tell: true });
        assert!(matches!(v[3], TickVerdict::Late { tell: false, .. }), "{v:?}");
        assert!(matches!(v[5], TickVerdict::Late { tell: false, .. }), "{v:?}");
        assert!(matches!(v[7], TickVerdict::Late { tell: true, .. }), "{v:?}");
        assert_eq!(w.late, 4);
        assert!((w.longest_gap_s - 0.35).abs() < 1e-9);
    }

    #[test]
    fn a_gap_as_long_as_the_firmware_watchdog_lands_the_fleet_once() {
        let (w, v) = run(&[0.0, 0.1, 0.65, 0.75, 1.4], true);
        assert!(matches!(v[2], TickVerdict::Stalled { gap } if (gap - 0.55).abs() < 1e-9), "{v:?}");
        // Once landing, a second stall is only counted.
        assert!(matches!(v[4], TickVerdict::Late { .. }), "{v:?}");
        assert_eq!(w.late, 2);
    }

    #[test]
    fn a_gap_just_under_the_watchdog_is_only_late() {
        let (_, v) = run(&[0.0, 0.1, 0.59], true);
        assert!(matches!(v[2], TickVerdict::Late { .. }), "{v:?}");
    }

    #[test]
    fn ten_ticks_in_a_row_a_period_late_land_the_fleet() {
        let times: Vec<f64> = (0..=10).map(|k| f64::from(k) * 0.25).collect();
        let (_, v) = run(&times, true);
        assert!(v[1..10].iter().all(|v| matches!(v, TickVerdict::Late { .. })), "{v:?}");
        assert!(matches!(v[10], TickVerdict::Slow { .. }), "{v:?}");
        // An on-time tick among late ones starts the count again.
        let mut times: Vec<f64> = (0..=9).map(|k| f64::from(k) * 0.25).collect();
        times.push(2.35);
        times.extend((1..=5).map(|k| 2.35 + f64::from(k) * 0.25));
        let (_, v) = run(&times, true);
        assert!(v.iter().all(|v| !matches!(v, TickVerdict::Slow { .. })), "{v:?}");
    }

    #[test]
    fn with_nothing_streamed_a_stall_is_only_late() {
        // On the ground or in a high-level takeoff or landing nothing needs the stream.
        let mut times = vec![0.0, 2.0];
        times.extend((1..=12).map(|k| 2.0 + f64::from(k) * 0.25));
        let (w, v) = run(&times, false);
        assert!(v.iter().all(|v| matches!(v, TickVerdict::OnTime | TickVerdict::Late { .. })), "{v:?}");
        assert_eq!(w.late, 13);
    }
}
