//! Progress: whether each flying drone is still getting closer to its goal.
//!
//! A fleet can stall without any failsafe tripping: a drone whose goal is another drone's
//! pad (one refused on the ground), two drones that keep yielding to each other, a goal
//! behind an obstacle the planner cannot find its way around. Each keeps a safe distance,
//! so the safety filter sees nothing wrong, and it hovers until its battery is critical.
//!
//! [`Progress`] watches each drone in [`crate::Phase::Flying`]: the distance to its current
//! goal is marked when it starts a leg, and each time it comes [`PROGRESS_M`] closer than
//! the mark the mark moves there. A drone whose mark has not moved for `[safety]
//! stall_after_s` has stalled; the flight lands it where it is (docs/failsafes.md, "No
//! progress"). Only a new closest distance counts: a drone circling its goal, or pushed
//! back and forth, is not making progress. A detour around an obstacle may take the drone
//! away from its goal for a while, which is why the bound is seconds, not ticks, and at
//! least 5 s. The watch pauses while the operator holds the fleet: a held drone makes no
//! progress by the operator's choice.
//!
//! Sans-IO like the rest of the crate: time is passed in, nothing allocates per tick.

use rpf_planner::Vec2;

/// How much closer than its mark a drone must come for it to count as progress, m: more
/// than a hovering drone's wander under Motive's noise, less than a tenth of a second of
/// flight at the lowest useful speed.
pub const PROGRESS_M: f64 = 0.1;

/// A drone that stalled: it came no closer to its goal than `best_m` for `stalled_s`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stall {
    /// The drone.
    pub drone: usize,
    /// The closest it came to its goal on this leg, m (its mark).
    pub best_m: f64,
    /// How long since it last came [`PROGRESS_M`] closer, s.
    pub stalled_s: f64,
}

#[derive(Clone, Copy, Debug)]
struct Mark {
    goal: Vec2,
    /// The distance to the goal at the last progress, m; infinite before the first pose.
    distance_m: f64,
    /// When it last made progress (or began to be watched), s.
    since: f64,
}

/// The progress watch of a fleet (see the module docs).
#[derive(Clone, Debug)]
pub struct Progress {
    stall_after_s: f64,
    marks: Vec<Option<Mark>>,
}

impl Progress {
    /// The watch of `drones` drones, a drone stalling after `stall_after_s` without progress.
    pub fn new(drones: usize, stall_after_s: f64) -> Self {
        Progress { stall_after_s, marks: vec![None; drones] }
    }

    /// Drone `drone` at `now`: `goal` is the goal it flies to, `None` when it is not flying
    /// a leg (or the operator holds it), which stops its watch; `position` its latest
    /// horizontal position. Returns the stall once it has gone `stall_after_s` without
    /// progress; the caller acts on it, and the watch starts afresh.
    pub fn observe(
        &mut self,
        drone: usize,
        now: f64,
        goal: Option<Vec2>,
        position: Option<Vec2>,
    ) -> Option<Stall> {
        let slot = self.marks.get_mut(drone)?;
        let Some(goal) = goal else {
            *slot = None;
            return None;
        };
        let distance_m = position.map_or(f64::INFINITY, |p| (p - goal).norm());
        let mark = match slot {
            Some(m) if m.goal == goal => m,
            // A new leg (or a new goal from the operator): a fresh mark.
            _ => slot.insert(Mark { goal, distance_m, since: now }),
        };
        if distance_m <= mark.distance_m - PROGRESS_M
            || (mark.distance_m.is_infinite() && distance_m.is_finite())
        {
            mark.distance_m = distance_m;
            mark.since = now;
            return None;
        }
        let stalled_s = now - mark.since;
        if stalled_s < self.stall_after_s {
            return None;
        }
        let stall = Stall { drone, best_m: mark.distance_m, stalled_s };
        *slot = None;
        Some(stall)
    }

    /// The bound, s.
    pub fn stall_after_s(&self) -> f64 {
        self.stall_after_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(x: f64) -> Option<Vec2> {
        Some(Vec2::new(x, 0.0))
    }

    #[test]
    fn a_drone_that_comes_closer_is_never_stalled_and_one_that_hovers_is_after_the_bound() {
        let goal = Some(Vec2::new(10.0, 0.0));
        let mut p = Progress::new(2, 20.0);
        // Drone 0 flies at 2 m/s until 1 m short (at 4.5 s); drone 1 hovers 2 m short,
        // wandering ±5 cm.
        for k in 0..=400 {
            let t = f64::from(k) * 0.1;
            let x0 = (t * 2.0).min(9.0);
            assert_eq!(p.observe(0, t, goal, at(x0)), None, "t = {t}");
            let wander = if k % 2 == 0 { 0.05 } else { -0.05 };
            let stall = p.observe(1, t, goal, at(8.0 + wander));
            if t < 20.0 - 1e-9 {
                assert_eq!(stall, None, "t = {t}");
            } else {
                let s = stall.expect("stalled at 20 s");
                assert_eq!(s.drone, 1);
                assert!((s.stalled_s - 20.0).abs() < 1e-9 && (s.best_m - 1.95).abs() < 1e-9, "{s:?}");
                break;
            }
        }
        // Drone 0 stopped 1 m short at 4.5 s: it stalls 20 s later.
        assert_eq!(p.observe(0, 24.3, goal, at(9.0)), None);
        assert!(p.observe(0, 24.6, goal, at(9.0)).is_some());
    }

    #[test]
    fn circling_is_no_progress_and_a_new_goal_or_a_pause_starts_afresh() {
        let goal = Vec2::new(0.0, 0.0);
        let mut p = Progress::new(1, 5.0);
        // Circling the goal at 1 m: the distance never shrinks.
        for k in 0..50 {
            let a = f64::from(k) * 0.3;
            assert_eq!(p.observe(0, f64::from(k) * 0.1, Some(goal), Some(Vec2::new(a.cos(), a.sin()))), None);
        }
        assert!(p.observe(0, 5.0, Some(goal), at(1.0)).is_some());
        // A new goal at 5.5 s: watched afresh from then.
        let other = Some(Vec2::new(3.0, 0.0));
        assert_eq!(p.observe(0, 5.5, other, at(1.0)), None);
        assert_eq!(p.observe(0, 10.4, other, at(1.0)), None);
        // The operator's hold (no goal) stops the watch; resumed, the bound counts anew.
        assert_eq!(p.observe(0, 10.45, None, at(1.0)), None);
        assert_eq!(p.observe(0, 10.5, other, at(1.0)), None);
        assert_eq!(p.observe(0, 15.4, other, at(1.0)), None);
        assert!(p.observe(0, 15.5, other, at(1.0)).is_some());
        // Without a pose it is watched from its first one.
        assert_eq!(p.observe(0, 20.0, Some(goal), None), None);
        assert_eq!(p.observe(0, 30.0, Some(goal), at(1.0)), None);
        assert!(p.observe(0, 35.0, Some(goal), at(1.0)).is_some());
    }
}
