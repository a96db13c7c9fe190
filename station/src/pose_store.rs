//! The latest mocap pose of every drone, its age and a velocity estimate: what the planner
//! snapshot and the failsafes read. Latest value wins; nothing is queued.
//!
//! Time is the station's monotonic clock in seconds, passed in; the store never reads a
//! clock, so replay and tests run it in virtual time.

use nalgebra::{UnitQuaternion, Vector3};
use rpf_fleet::{Arena, Safety};

/// A position in metres, Z-up world frame.
pub type Vec3 = Vector3<f64>;

/// Time constant of the velocity filter, s. Motive's position noise (sub-millimetre) turns
/// into centimetres per second in a raw 120 Hz difference; 50 ms of smoothing brings that
/// under a few millimetres per second while lagging a 0.5 m/s flight by only 2.5 cm.
pub const VELOCITY_TIME_CONSTANT_S: f64 = 0.05;

/// How far outside the arena a mocap position may lie and still be believed, m.
///
/// The arena is netted and the geofence lands a drone 0.2 m inside it, so a real drone is
/// never more than a few decimetres past the border (a drone pressed into a sagging net,
/// its markers, Motive's calibration error at the edge of the volume). A metre past it, or
/// below the floor, is a glitch, a stray reflection or a spoofed datagram: flying on it
/// would land the drone at the geofence from a height of 1e25 m. Such a pose is refused
/// like a lost one instead (docs/failsafes.md).
pub const PLAUSIBLE_MARGIN_M: f64 = 1.0;

/// How often refused poses of one drone are reported, s: the first at once, then at most
/// one report per interval with the count since the last (Motive streams up to 360 Hz).
pub const REJECTION_REPORT_S: f64 = 1.0;

/// The box a believable mocap position lies in: the arena and its ceiling grown by
/// [`PLAUSIBLE_MARGIN_M`], from that far below the floor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseBounds {
    /// Lowest corner, m.
    pub min: Vec3,
    /// Highest corner, m.
    pub max: Vec3,
}

impl PoseBounds {
    /// The bounds of `arena`, grown by [`PLAUSIBLE_MARGIN_M`].
    pub fn around(arena: &Arena) -> Self {
        let m = PLAUSIBLE_MARGIN_M;
        PoseBounds {
            min: Vec3::new(arena.min.x - m, arena.min.y - m, -m),
            max: Vec3::new(arena.max.x + m, arena.max.y + m, arena.ceiling + m),
        }
    }

    /// Whether `p` lies within (a NaN coordinate does not).
    pub fn contains(&self, p: &Vec3) -> bool {
        (0..3).all(|i| p[i] >= self.min[i] && p[i] <= self.max[i])
    }
}

/// Refused poses of one drone since the last report ([`PoseStore::poll_rejections`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rejections {
    /// The drone.
    pub drone: usize,
    /// How many were refused since the last report.
    pub count: u64,
    /// The latest of them.
    pub latest: PoseRejected,
}

/// One pose of one drone.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// When it was valid (mid-exposure when the source knows it), station clock, s.
    pub time: f64,
    /// Position, m.
    pub position: Vec3,
    /// Orientation, when the source has one.
    pub orientation: Option<UnitQuaternion<f64>>,
}

/// How usable a drone's latest pose is at some instant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Freshness {
    /// Younger than `pose_stale_s`: fly on it.
    Fresh,
    /// Older than `pose_stale_s`: hold.
    Stale,
    /// Older than `pose_lost_s`: land in place.
    Lost,
    /// No pose has arrived yet.
    Never,
}

/// Why a pose was not stored.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PoseRejected {
    /// The drone index is not in the fleet.
    #[error("no drone {0} in the fleet")]
    UnknownDrone(usize),
    /// A coordinate or the time is NaN or infinite.
    #[error("drone {0}: pose with a non-finite value")]
    NonFinite(usize),
    /// The position lies outside the arena by more than [`PLAUSIBLE_MARGIN_M`].
    #[error(
        "drone {drone}: position ({:.3}, {:.3}, {:.3e}) m lies beyond the arena by more than {} m",
        .position[0], .position[1], .position[2], PLAUSIBLE_MARGIN_M
    )]
    Implausible {
        /// The drone.
        drone: usize,
        /// The position refused, m.
        position: [f64; 3],
    },
    /// Not newer than the pose already stored (a reordered or repeated frame).
    #[error("drone {drone}: pose at {time} s is not newer than the one at {latest} s")]
    Old {
        /// The drone.
        drone: usize,
        /// The pose's time.
        time: f64,
        /// The stored pose's time.
        latest: f64,
    },
}

#[derive(Clone, Debug, Default)]
struct Slot {
    latest: Option<Pose>,
    velocity: Vec3,
    /// Poses refused as non-finite or implausible, in all.
    rejected: u64,
    /// Of those, not reported yet, and the latest.
    unreported: u64,
    last_rejection: Option<PoseRejected>,
    last_report: Option<f64>,
}

/// The latest pose per drone (index = position in [`crate::Fleet::drones`]).
#[derive(Clone, Debug)]
pub struct PoseStore {
    slots: Vec<Slot>,
    stale_s: f64,
    lost_s: f64,
    bounds: Option<PoseBounds>,
}

impl PoseStore {
    /// A store for `drones` drones with the thresholds of `safety`.
    pub fn new(drones: usize, safety: &Safety) -> Self {
        PoseStore {
            slots: vec![Slot::default(); drones],
            stale_s: safety.pose_stale_s,
            lost_s: safety.pose_lost_s,
            bounds: None,
        }
    }

    /// Refuses positions outside `bounds` from now on (the station passes
    /// [`PoseBounds::around`] its arena; without, only non-finite ones are refused).
    pub fn with_bounds(mut self, bounds: PoseBounds) -> Self {
        self.bounds = Some(bounds);
        self
    }

    /// Stores a pose if it is finite, within the bounds and newer than the stored one, and
    /// updates the velocity estimate (first-order low-pass of the finite difference). A
    /// non-finite or implausible pose is counted and kept for [`Self::poll_rejections`]; the
    /// stored pose ages as if the sample were lost, so the stale and lost failsafes follow.
    pub fn handle_pose(&mut self, drone: usize, pose: Pose) -> Result<(), PoseRejected> {
        let bounds = self.bounds;
        let slot = self.slots.get_mut(drone).ok_or(PoseRejected::UnknownDrone(drone))?;
        let finite = pose.time.is_finite()
            && pose.position.iter().all(|v| v.is_finite())
            && pose.orientation.is_none_or(|q| q.coords.iter().all(|v| v.is_finite()));
        let refused = if !finite {
            Some(PoseRejected::NonFinite(drone))
        } else if bounds.is_some_and(|b| !b.contains(&pose.position)) {
            let p = pose.position;
            Some(PoseRejected::Implausible { drone, position: [p.x, p.y, p.z] })
        } else {
            None
        };
        if let Some(why) = refused {
            slot.rejected += 1;
            slot.unreported += 1;
            slot.last_rejection = Some(why);
            return Err(why);
        }
        if let Some(prev) = slot.latest {
            let dt = pose.time - prev.time;
            if dt <= 0.0 {
                return Err(PoseRejected::Old { drone, time: pose.time, latest: prev.time });
            }
            let raw = (pose.position - prev.position) / dt;
            let alpha = 1.0 - (-dt / VELOCITY_TIME_CONSTANT_S).exp();
            // A subnormal dt makes `raw` infinite and `alpha` zero: their product, NaN,
            // would reach the planner. Skip that update; the next one is sound.
            if raw.iter().all(|v| v.is_finite()) {
                slot.velocity += (raw - slot.velocity) * alpha;
            }
        }
        slot.latest = Some(pose);
        Ok(())
    }

    /// How many of `drone`'s poses were refused as non-finite or implausible, in all.
    pub fn rejected(&self, drone: usize) -> u64 {
        self.slots.get(drone).map_or(0, |s| s.rejected)
    }

    /// The next drone whose refused poses are due to be reported at `now`: the first refusal
    /// at once, then at most one report per [`REJECTION_REPORT_S`] with the count since the
    /// last one. Call until `None`.
    pub fn poll_rejections(&mut self, now: f64) -> Option<Rejections> {
        let (drone, slot) = self.slots.iter_mut().enumerate().find(|(_, s)| {
            s.unreported > 0 && s.last_report.is_none_or(|at| now - at >= REJECTION_REPORT_S || now.is_nan())
        })?;
        let report = Rejections { drone, count: slot.unreported, latest: slot.last_rejection? };
        slot.unreported = 0;
        slot.last_report = Some(now);
        Some(report)
    }

    /// The latest pose of `drone`.
    pub fn latest(&self, drone: usize) -> Option<&Pose> {
        self.slots.get(drone)?.latest.as_ref()
    }

    /// How old the latest pose of `drone` is at `now`, s.
    pub fn age(&self, drone: usize, now: f64) -> Option<f64> {
        self.latest(drone).map(|p| now - p.time)
    }

    /// The velocity estimate of `drone`, m/s (zero until two poses arrived).
    pub fn velocity(&self, drone: usize) -> Vec3 {
        self.slots.get(drone).map_or_else(Vec3::zeros, |s| s.velocity)
    }

    /// Whether `drone`'s pose can be flown on at `now`.
    pub fn freshness(&self, drone: usize, now: f64) -> Freshness {
        match self.age(drone, now) {
            None => Freshness::Never,
            Some(a) if a > self.lost_s => Freshness::Lost,
            Some(a) if a > self.stale_s => Freshness::Stale,
            Some(_) => Freshness::Fresh,
        }
    }

    /// The number of drones.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// Whether the store holds no drone.
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn store() -> PoseStore {
        let safety = crate::check_str(crate::testkit::BASE, "t.toml").fleet.unwrap().safety;
        PoseStore::new(2, &safety)
    }

    fn at(time: f64, x: f64) -> Pose {
        Pose { time, position: Vec3::new(x, 0.0, 1.0), orientation: None }
    }

    #[test]
    fn ages_go_fresh_stale_lost() {
        let mut s = store();
        assert_eq!(s.freshness(0, 0.0), Freshness::Never);
        s.handle_pose(0, at(1.0, 0.0)).unwrap();
        assert!(s.age(0, 1.05).is_some_and(|a| (a - 0.05).abs() < 1e-12));
        assert_eq!(s.freshness(0, 1.05), Freshness::Fresh);
        assert_eq!(s.freshness(0, 1.2), Freshness::Stale);
        assert_eq!(s.freshness(0, 2.5), Freshness::Lost);
        assert_eq!(s.freshness(1, 2.5), Freshness::Never);
    }

    #[test]
    fn velocity_converges_to_a_constant_speed() {
        let mut s = store();
        for k in 0..120 {
            let t = k as f64 / 120.0;
            s.handle_pose(0, at(t, 0.5 * t)).unwrap();
        }
        assert!((s.velocity(0) - Vec3::new(0.5, 0.0, 0.0)).norm() < 1e-6, "{}", s.velocity(0));
        assert_eq!(s.velocity(1), Vec3::zeros());
    }

    #[test]
    fn bad_poses_are_refused_and_keep_the_last_good_one() {
        let mut s = store();
        s.handle_pose(0, at(1.0, 0.3)).unwrap();
        assert_eq!(
            s.handle_pose(0, at(1.0, 0.4)),
            Err(PoseRejected::Old { drone: 0, time: 1.0, latest: 1.0 })
        );
        assert_eq!(
            s.handle_pose(0, at(0.5, 0.4)),
            Err(PoseRejected::Old { drone: 0, time: 0.5, latest: 1.0 })
        );
        assert_eq!(s.handle_pose(0, at(1.1, f64::NAN)), Err(PoseRejected::NonFinite(0)));
        assert_eq!(s.handle_pose(5, at(1.1, 0.0)), Err(PoseRejected::UnknownDrone(5)));
        assert_eq!(s.latest(0).map(|p| p.position.x), Some(0.3));
    }

    fn bounded_store() -> PoseStore {
        let fleet = crate::check_str(crate::testkit::BASE, "t.toml").fleet.unwrap();
        PoseStore::new(2, &fleet.safety).with_bounds(PoseBounds::around(&fleet.arena))
    }

    fn pose(time: f64, [x, y, z]: [f64; 3]) -> Pose {
        Pose { time, position: Vec3::new(x, y, z), orientation: None }
    }

    #[test]
    fn regression_16_a_position_far_outside_the_arena_is_refused_counted_and_ages_into_lost() {
        let mut s = bounded_store();
        let b = s.bounds.unwrap();
        s.handle_pose(0, pose(1.0, [0.0, 0.0, 1.0])).unwrap();
        // Just past the fence is believed (the geofence's to act on); 1e25 m up is not.
        let edge = b.max - Vec3::repeat(0.01);
        s.handle_pose(0, pose(1.01, [edge.x, edge.y, edge.z])).unwrap();
        let mut t = 1.02;
        for p in [[0.0, 0.0, 1e25], [b.max.x + 0.01, 0.0, 1.0], [0.0, b.min.y - 0.01, 1.0], [0.0, 0.0, -1.5]]
        {
            assert!(
                matches!(s.handle_pose(0, pose(t, p)), Err(PoseRejected::Implausible { drone: 0, .. })),
                "{p:?}"
            );
            t += 0.01;
        }
        assert_eq!(s.handle_pose(0, pose(t, [f64::INFINITY, 0.0, 1.0])), Err(PoseRejected::NonFinite(0)));
        // Nothing refused reached the store: the last good pose ages, stale then lost.
        assert_eq!(s.latest(0).map(|p| p.time), Some(1.01));
        assert_eq!((s.rejected(0), s.rejected(1)), (5, 0));
        assert_eq!(s.freshness(0, 1.2), Freshness::Stale);
        assert_eq!(s.freshness(0, 2.1), Freshness::Lost);
        // Reported at once, then at most once a second with the count since.
        let first = s.poll_rejections(1.06).unwrap();
        assert_eq!((first.drone, first.count), (0, 5));
        assert!(first.latest.to_string().contains("non-finite"), "{}", first.latest);
        assert_eq!(s.poll_rejections(1.06), None);
        for k in 0..100 {
            let _ = s.handle_pose(0, pose(1.1 + f64::from(k) * 0.008, [0.0, 0.0, 1e25]));
            assert_eq!(s.poll_rejections(1.1 + f64::from(k) * 0.008), None);
        }
        let next = s.poll_rejections(2.06).unwrap();
        assert_eq!(next.count, 100);
        assert!(
            next.latest.to_string().contains("1.000e25) m lies beyond the arena by more than 1 m"),
            "{}",
            next.latest
        );
        // An unbounded store (tests of the planner) refuses only non-finite poses.
        let mut free = store();
        free.handle_pose(0, pose(1.0, [0.0, 0.0, 1e25])).unwrap();
        // Two poses a subnormal time apart leave the velocity finite.
        let mut s = bounded_store();
        s.handle_pose(1, pose(0.0, [0.0, 0.0, 1.0])).unwrap();
        s.handle_pose(1, pose(f64::from_bits(1), [0.5, 0.0, 1.0])).unwrap();
        s.handle_pose(1, pose(1.0, [0.5, 0.0, 1.0])).unwrap();
        assert!(s.velocity(1).iter().all(|v| v.is_finite()), "{}", s.velocity(1));
    }
}
