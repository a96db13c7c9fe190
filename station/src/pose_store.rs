//! The latest mocap pose of every drone, its age and a velocity estimate: what the planner
//! snapshot and the failsafes read. Latest value wins; nothing is queued.
//!
//! Time is the station's monotonic clock in seconds, passed in; the store never reads a
//! clock, so replay and tests run it in virtual time.

use nalgebra::{UnitQuaternion, Vector3};

use crate::fleet::Safety;

/// A position in metres, Z-up world frame.
pub type Vec3 = Vector3<f64>;

/// Time constant of the velocity filter, s. Motive's position noise (sub-millimetre) turns
/// into centimetres per second in a raw 120 Hz difference; 50 ms of smoothing brings that
/// under a few millimetres per second while lagging a 0.5 m/s flight by only 2.5 cm.
pub const VELOCITY_TIME_CONSTANT_S: f64 = 0.05;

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
}

/// The latest pose per drone (index = position in [`crate::Fleet::drones`]).
#[derive(Clone, Debug)]
pub struct PoseStore {
    slots: Vec<Slot>,
    stale_s: f64,
    lost_s: f64,
}

impl PoseStore {
    /// A store for `drones` drones with the thresholds of `safety`.
    pub fn new(drones: usize, safety: &Safety) -> Self {
        PoseStore {
            slots: vec![Slot::default(); drones],
            stale_s: safety.pose_stale_s,
            lost_s: safety.pose_lost_s,
        }
    }

    /// Stores a pose if it is finite and newer than the stored one, and updates the
    /// velocity estimate (first-order low-pass of the finite difference).
    pub fn handle_pose(&mut self, drone: usize, pose: Pose) -> Result<(), PoseRejected> {
        let slot = self.slots.get_mut(drone).ok_or(PoseRejected::UnknownDrone(drone))?;
        let finite = pose.time.is_finite()
            && pose.position.iter().all(|v| v.is_finite())
            && pose.orientation.is_none_or(|q| q.coords.iter().all(|v| v.is_finite()));
        if !finite {
            return Err(PoseRejected::NonFinite(drone));
        }
        if let Some(prev) = slot.latest {
            let dt = pose.time - prev.time;
            if dt <= 0.0 {
                return Err(PoseRejected::Old { drone, time: pose.time, latest: prev.time });
            }
            let raw = (pose.position - prev.position) / dt;
            let alpha = 1.0 - (-dt / VELOCITY_TIME_CONSTANT_S).exp();
            slot.velocity += (raw - slot.velocity) * alpha;
        }
        slot.latest = Some(pose);
        Ok(())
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
}
