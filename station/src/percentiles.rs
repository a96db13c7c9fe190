//! The latency figures of the bench (`rpf sim --bench`): the median, the 99th percentile
//! and the worst of a run's samples, the figures a real-time path is judged by.

use std::time::Duration;

/// The median, 99th percentile and largest of a set of durations.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Percentiles {
    /// The 50th percentile.
    pub p50: Duration,
    /// The 99th percentile.
    pub p99: Duration,
    /// The largest sample.
    pub max: Duration,
    /// How many samples there were.
    pub count: usize,
}

impl Percentiles {
    /// The figures of `samples` (in any order), or `None` without samples.
    pub fn of(mut samples: Vec<Duration>) -> Option<Self> {
        samples.sort_unstable();
        Some(Percentiles {
            p50: quantile(&samples, 0.5)?,
            p99: quantile(&samples, 0.99)?,
            max: *samples.last()?,
            count: samples.len(),
        })
    }
}

/// The sample at quantile `q` (clamped to `[0, 1]`) of `sorted`, ascending: the one at the
/// index nearest `q × (len − 1)`, a sample that occurred rather than an interpolation.
pub fn quantile(sorted: &[Duration], q: f64) -> Option<Duration> {
    let last = sorted.len().checked_sub(1)?;
    // In [0, last] and finite, so the cast neither saturates nor truncates a fraction.
    let at = (last as f64 * q.clamp(0.0, 1.0)).round() as usize;
    sorted.get(at.min(last)).copied()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_median_the_99th_and_the_worst() {
        let us = |v: u64| Duration::from_micros(v);
        let p = Percentiles::of((1..=200).rev().map(us).collect()).unwrap();
        // Indices round(199 × 0.5) = 100 and round(199 × 0.99) = 197.
        assert_eq!(p, Percentiles { p50: us(101), p99: us(198), max: us(200), count: 200 });
        assert_eq!(Percentiles::of(vec![us(7)]).unwrap().p99, us(7));
        assert_eq!(Percentiles::of(Vec::new()), None);
        assert_eq!(quantile(&[us(1), us(2)], f64::NAN), Some(us(1)));
        assert_eq!(quantile(&[us(1), us(2)], 7.0), Some(us(2)));
    }
}
