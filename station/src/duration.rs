//! Durations from arithmetic, through one checked conversion.
//!
//! The station computes times in `f64` seconds (a landing's duration from a height, a tick
//! from a rate, a wait from a recorded time). `Duration::from_secs_f64` panics on a negative,
//! non-finite or too large value, and a spoofed Motive height or an odd recording can make
//! one; so every such value goes through [`bounded`], which clamps it to the caller's own
//! limits (a landing to `land_timeout_s`, a log period to what crazyflie-lib takes) and to
//! [`MAX_SECONDS`], and cannot panic.

use std::time::Duration;

/// The longest duration the station ever makes, s: a day, longer than any limit of a fleet
/// file (docs/fleet.md) and far from `Duration`'s and `Instant`'s overflow.
pub const MAX_SECONDS: f64 = 86_400.0;

/// `secs` as a [`Duration`] within `[min_s, max_s]`, and within `[0, MAX_SECONDS]`.
///
/// The upper limit wins: if `min_s > max_s` the result is `max_s` (a landing never takes
/// longer than its timeout, even when the shortest landing would). A NaN `secs` gives the
/// lower limit; a NaN limit is ignored (it becomes 0 below and [`MAX_SECONDS`] above).
pub fn bounded(secs: f64, min_s: f64, max_s: f64) -> Duration {
    // Finite and in [0, MAX_SECONDS]: the conversion cannot fail.
    Duration::try_from_secs_f64(bounded_secs(secs, min_s, max_s)).unwrap_or(Duration::ZERO)
}

/// The seconds [`bounded`] converts: `secs` clamped as it says, always finite and in
/// `[0, MAX_SECONDS]`, for the state machines that keep time in `f64` seconds.
pub fn bounded_secs(secs: f64, min_s: f64, max_s: f64) -> f64 {
    let max_s = if max_s.is_nan() { MAX_SECONDS } else { max_s.clamp(0.0, MAX_SECONDS) };
    let min_s = if min_s.is_nan() { 0.0 } else { min_s.clamp(0.0, max_s) };
    if secs.is_nan() { min_s } else { secs.clamp(min_s, max_s) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clamps_to_the_limits_the_upper_first() {
        assert_eq!(bounded(2.5, 1.0, 10.0), Duration::from_millis(2500));
        assert_eq!(bounded(0.2, 1.0, 10.0), Duration::from_secs(1));
        assert_eq!(bounded(1e25, 1.0, 10.0), Duration::from_secs(10));
        assert_eq!(bounded(f64::INFINITY, 1.0, 10.0), Duration::from_secs(10));
        assert_eq!(bounded(f64::NEG_INFINITY, 1.0, 10.0), Duration::from_secs(1));
        assert_eq!(bounded(f64::NAN, 1.0, 10.0), Duration::from_secs(1));
        // Inverted limits: the upper one wins.
        assert_eq!(bounded(5.0, 3.0, 2.0), Duration::from_secs(2));
        // Limits beyond what a Duration holds, or not numbers, stay safe.
        assert_eq!(bounded(1e300, 0.0, f64::INFINITY), Duration::from_secs(86_400));
        assert_eq!(bounded(1e300, f64::NAN, f64::NAN), Duration::from_secs(86_400));
        assert_eq!(bounded(-1.0, -5.0, -2.0), Duration::ZERO);
    }

    proptest::proptest! {
        #[test]
        fn never_panics_and_stays_within(secs: f64, min_s: f64, max_s: f64) {
            let d = bounded(secs, min_s, max_s);
            proptest::prop_assert!(d.as_secs_f64() <= MAX_SECONDS);
            if max_s.is_finite() && max_s >= 0.0 {
                // Within the nanosecond a Duration rounds to.
                proptest::prop_assert!(d.as_secs_f64() <= max_s + 1e-9);
            }
        }
    }
}
