//! Recorded against replayed setpoints: does `rpf replay` reproduce the flight?

use std::collections::BTreeMap;
use std::f64::consts::{PI, TAU};
use std::fmt;

use super::RecordedSetpoint;

/// How far a replay's setpoints are from a recording's.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SetpointComparison {
    /// Pairs of setpoints compared (same drone, times within the tolerance).
    pub compared: usize,
    /// Recorded setpoints the replay has no partner for.
    pub only_recorded: usize,
    /// Replayed setpoints the recording has no partner for.
    pub only_replayed: usize,
    /// Largest distance between the positions of a pair, m (infinite if one is NaN).
    pub max_position_diff_m: f64,
    /// Largest yaw difference of a pair, rad, in [0, π].
    pub max_yaw_diff_rad: f64,
    /// Pairs where one holds and the other flies.
    pub hold_differs: usize,
    /// The drone and recorded time of the pair with the largest position difference.
    pub worst: Option<(String, f64)>,
}

/// Pairs `recorded` and `replayed` setpoints by drone name and time, and measures how far
/// apart each pair is.
///
/// The station streams one setpoint per drone per tick, so with `tolerance_s` under half a
/// tick at most one replayed setpoint lies within it of a recorded one; the pairing walks
/// both lists in time order and pairs setpoints whose times differ by at most `tolerance_s`.
/// A replayed tick that starts late or a drone that lands early shows in the `only_*` counts.
pub fn compare_setpoints(
    recorded: &[RecordedSetpoint],
    replayed: &[RecordedSetpoint],
    tolerance_s: f64,
) -> SetpointComparison {
    let mut by_drone: BTreeMap<&str, (Vec<&RecordedSetpoint>, Vec<&RecordedSetpoint>)> = BTreeMap::new();
    for s in recorded {
        by_drone.entry(&s.name).or_default().0.push(s);
    }
    for s in replayed {
        by_drone.entry(&s.name).or_default().1.push(s);
    }
    let mut c = SetpointComparison::default();
    for (name, (mut a, mut b)) in by_drone {
        a.sort_by(|x, y| x.t.total_cmp(&y.t));
        b.sort_by(|x, y| x.t.total_cmp(&y.t));
        let (mut i, mut j) = (0, 0);
        while i < a.len() && j < b.len() {
            let (r, p) = (a[i], b[j]);
            if (r.t - p.t).abs() <= tolerance_s {
                c.pair(name, r, p);
                (i, j) = (i + 1, j + 1);
            } else if r.t < p.t {
                c.only_recorded += 1;
                i += 1;
            } else {
                c.only_replayed += 1;
                j += 1;
            }
        }
        c.only_recorded += a.len() - i;
        c.only_replayed += b.len() - j;
    }
    c
}

impl SetpointComparison {
    fn pair(&mut self, name: &str, recorded: &RecordedSetpoint, replayed: &RecordedSetpoint) {
        self.compared += 1;
        let d2: f64 = (0..3).map(|k| (recorded.position[k] - replayed.position[k]).powi(2)).sum();
        let d = if d2.is_nan() { f64::INFINITY } else { d2.sqrt() };
        if self.worst.is_none() || d > self.max_position_diff_m {
            self.max_position_diff_m = d;
            self.worst = Some((name.to_owned(), recorded.t));
        }
        let yaw = (recorded.yaw - replayed.yaw).rem_euclid(TAU);
        let yaw = if yaw.is_nan() { PI } else { yaw.min(TAU - yaw) };
        self.max_yaw_diff_rad = self.max_yaw_diff_rad.max(yaw);
        self.hold_differs += usize::from(recorded.hold != replayed.hold);
    }
}

impl fmt::Display for SetpointComparison {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} setpoints compared", self.compared)?;
        if let Some((name, t)) = &self.worst {
            write!(
                f,
                ", largest difference {:.4} m ({name} at t = {t:.2} s), yaw {:.4} rad",
                self.max_position_diff_m, self.max_yaw_diff_rad
            )?;
        }
        write!(f, "; {} only recorded, {} only replayed", self.only_recorded, self.only_replayed)?;
        if self.hold_differs > 0 {
            write!(f, "; {} hold where the other flies", self.hold_differs)?;
        }
        Ok(())
    }
}
