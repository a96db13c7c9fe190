//! A sans-IO limiter for repeated warnings: one line per cause per period, with the count
//! of the ones held back.

use std::collections::HashMap;
use std::time::Duration;

/// Lets at most one warning per cause through each `period` (one second by default) and
/// counts the rest. Time is an argument, so it is tested without a clock.
///
/// ```
/// # use std::time::Duration;
/// # use rpf_mocap::WarnLimiter;
/// let mut w = WarnLimiter::default();
/// let s = Duration::from_secs;
/// assert_eq!(w.allow("decode", s(10)), Some(0)); // printed
/// assert_eq!(w.allow("decode", s(10)), None); // held back
/// assert_eq!(w.allow("decode", s(11)), Some(1)); // printed, "1 more suppressed"
/// ```
#[derive(Debug, Clone)]
pub struct WarnLimiter {
    period: Duration,
    causes: HashMap<&'static str, Slot>,
}

#[derive(Debug, Clone, Copy)]
struct Slot {
    last: Duration,
    suppressed: u64,
}

impl Default for WarnLimiter {
    fn default() -> Self {
        Self::new(Duration::from_secs(1))
    }
}

impl WarnLimiter {
    /// A limiter letting one warning per cause through every `period`.
    pub fn new(period: Duration) -> Self {
        Self { period, causes: HashMap::new() }
    }

    /// Whether a warning of `cause` at `now` should be printed: `Some(n)` with the number of
    /// warnings of that cause held back since the last printed one, `None` to hold this one
    /// back (it is counted). A clock that went backwards counts as no time passed.
    pub fn allow(&mut self, cause: &'static str, now: Duration) -> Option<u64> {
        match self.causes.get_mut(cause) {
            None => {
                self.causes.insert(cause, Slot { last: now, suppressed: 0 });
                Some(0)
            }
            Some(slot) if now.saturating_sub(slot.last) >= self.period => {
                let held = slot.suppressed;
                *slot = Slot { last: now, suppressed: 0 };
                Some(held)
            }
            Some(slot) => {
                slot.suppressed = slot.suppressed.saturating_add(1);
                None
            }
        }
    }

    /// Warnings of `cause` held back since its last printed one.
    pub fn suppressed(&self, cause: &str) -> u64 {
        self.causes.get(cause).map_or(0, |s| s.suppressed)
    }
}

/// The suffix a printed warning gets when others of its cause were held back.
pub(crate) fn suppressed_note(held: u64) -> String {
    if held == 0 { String::new() } else { format!(" ({held} more like this in the last second suppressed)") }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ms(n: u64) -> Duration {
        Duration::from_millis(n)
    }

    #[test]
    fn one_line_per_cause_per_second_with_the_count() {
        let mut w = WarnLimiter::default();
        assert_eq!(w.allow("a", ms(0)), Some(0));
        for t in 1..=99 {
            assert_eq!(w.allow("a", ms(t * 10)), None);
        }
        assert_eq!(w.suppressed("a"), 99);
        // Another cause has its own budget.
        assert_eq!(w.allow("b", ms(500)), Some(0));
        assert_eq!(w.allow("b", ms(600)), None);
        // A second after the last printed line: printed, with what was held back.
        assert_eq!(w.allow("a", ms(1000)), Some(99));
        assert_eq!(w.suppressed("a"), 0);
        assert_eq!(w.allow("a", ms(1999)), None);
        assert_eq!(w.allow("b", ms(1500)), Some(1));
        assert_eq!(w.allow("a", ms(2000)), Some(1));
        // Quiet for a long time: the next one prints with nothing held back.
        assert_eq!(w.allow("a", ms(60_000)), Some(0));
    }

    #[test]
    fn a_clock_going_backwards_holds_back_without_panicking() {
        let mut w = WarnLimiter::new(ms(1000));
        assert_eq!(w.allow("a", ms(5000)), Some(0));
        assert_eq!(w.allow("a", ms(0)), None);
        assert_eq!(w.allow("a", Duration::MAX), Some(1));
        assert_eq!(suppressed_note(0), "");
        assert!(suppressed_note(3).contains("3 more"));
    }
}
