//! Arrival order for packed goals (docs/rpf.md, "Packing and arrival"): a robot whose goal
//! lies on another's way to a goal close by waits short of its own until that one is past.
//!
//! An arrived robot never moves again, and goals packed closer than the field's reach
//! (a 4 × 4 grid 0.45 m apart, gathered from a ring) fill from the outside in when every
//! robot flies straight at its own: the outer robots arrive first and close the gaps the
//! inner ones must pass, 0.25 m between two arrived robots where contact is 0.22
//! (`pack-16-s0.45-r4`, seed 2: one robot outside the grid for 80 s). The station sees
//! every robot's goal, so the planner keeps them all and lets the inner goals fill first:
//!
//! * Robot i **yields** to robot j when j has not arrived, j's goal lies within
//!   [`PACKED_M`] of i's, j is within [`NEAR_M`] of i's goal, and j's straight way to its
//!   goal passes within `block_m` of i's goal ahead of j: i sitting on its goal would
//!   stand in j's way.
//! * Where each of the two would stand in the other's way (a swap), neither yields: the
//!   rules for meetings settle it as before.
//! * A robot that stands in j's way already (its own position, not only its goal, is
//!   within `block_m` of j's way) does not yield: holding there would not clear the way
//!   (a stream out of a funnel into the goals beyond: `funnel-12-w0.8`).
//! * A yielding robot holds where it is, short of its goal, so the one it yields to
//!   passes its goal.
//!
//! Deadlock-free by construction: a robot yields at most [`MAX_YIELD_S`] in all on one leg,
//! after which it flies to its goal as without the rule; and robots that do not yield are
//! unchanged.

use crate::geometry::Vec2;

/// Goals closer than this to one another are packed, m: the field's goal relief (1 m)
/// and a robot's width either side.
pub(super) const PACKED_M: f64 = 1.5;

/// A robot considers yielding once within this of its goal, m.
pub(super) const YIELD_M: f64 = 0.7;

/// Longest a robot yields in all on one leg, s: the rule never holds a robot for good.
pub(super) const MAX_YIELD_S: f64 = 20.0;

/// A robot is yielded to only once within this of the yielding robot's goal, m: about to
/// pass it. Yielding to robots further off held streams through a funnel at every goal
/// beyond it (`funnel-12-w0.8`: travel doubled).
pub(super) const NEAR_M: f64 = 1.2;

/// One robot as the rule last saw it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Seen {
    position: Vec2,
    goal: Vec2,
    /// The clock when it was last planned: a robot no longer planned has arrived.
    seen: u64,
    /// Ticks it has yielded on this leg.
    yielded: u32,
}

/// Every robot's position and goal, and the clock that tells which are still flying.
#[derive(Clone, Debug, Default)]
pub(super) struct Arrivals {
    robots: Vec<Seen>,
    clock: u64,
}

impl Arrivals {
    /// Makes the records of robots `0..robots`, so that their ticks allocate nothing.
    pub(super) fn reserve(&mut self, robots: usize) {
        if self.robots.len() < robots {
            self.robots.resize(robots, Seen::default());
        }
    }

    /// Records robot `robot` at `position` bound for `goal`; whether it yields this tick
    /// (holds where it is). `block_m` is how near a way may pass an arrived robot;
    /// `max_ticks` the ticks of [`MAX_YIELD_S`].
    pub(super) fn yielding(
        &mut self,
        robot: usize,
        position: Vec2,
        goal: Vec2,
        block_m: f64,
        max_ticks: u32,
    ) -> bool {
        self.reserve(robot + 1);
        self.clock += 1;
        let old = self.robots[robot];
        let yielded = if old.goal == goal { old.yielded } else { 0 };
        self.robots[robot] = Seen { position, goal, seen: self.clock, yielded };
        if (position - goal).norm() >= YIELD_M || yielded >= max_ticks || !self.in_the_way(robot, block_m) {
            return false;
        }
        self.robots[robot].yielded = yielded + 1;
        true
    }

    /// Whether robot `me` on its goal would stand in the way of a flying robot whose goal
    /// is packed with its own, and not the other way round.
    fn in_the_way(&self, me: usize, block_m: f64) -> bool {
        let fresh = 2 * self.robots.len() as u64;
        let mine = self.robots[me];
        self.robots.iter().enumerate().any(|(j, other)| {
            j != me
                && self.clock - other.seen <= fresh
                && (other.goal - mine.goal).norm() < PACKED_M
                && (other.position - mine.goal).norm() < NEAR_M
                && passes(other, &mine.goal, block_m)
                && !passes(other, &mine.position, block_m)
                && !passes(&mine, &other.goal, block_m)
        })
    }
}

/// Whether `r`'s straight way to its goal passes within `block_m` of `point`, ahead of it
/// and short of its goal.
fn passes(r: &Seen, point: &Vec2, block_m: f64) -> bool {
    let way = r.goal - r.position;
    let length2 = way.norm_squared();
    if length2 < 1e-12 {
        return false;
    }
    let t = (point - r.position).dot(&way) / length2;
    t > 0.0 && t < 1.0 && (r.position + way * t - point).norm() < block_m && (r.goal - point).norm() > 1e-9
}

#[cfg(test)]
mod tests {
    use super::*;

    const BLOCK_M: f64 = 0.28;

    /// Two goals 0.45 m apart on a line from the west: the robot bound for the outer one
    /// waits short of it while the one bound for the inner one passes, then goes.
    #[test]
    fn the_outer_goal_waits_for_the_inner_one_to_pass() {
        let (inner, outer) = (Vec2::new(0.0, 0.0), Vec2::new(-0.45, 0.0));
        let mut a = Arrivals::default();
        a.reserve(2);
        // Robot 1 (inner goal) is 1 m out; robot 0 is 0.5 m from the outer goal, off its way.
        assert!(!a.yielding(1, Vec2::new(-1.45, 0.05), inner, BLOCK_M, 300));
        assert!(a.yielding(0, Vec2::new(-0.7, 0.45), outer, BLOCK_M, 300), "robot 0 yields");
        // Standing in robot 1's way already, robot 0 would not clear it by holding.
        assert!(!a.yielding(0, Vec2::new(-0.9, 0.02), outer, BLOCK_M, 300));
        // Past the outer goal, robot 1 is no longer in the way's reach: robot 0 goes.
        assert!(!a.yielding(1, Vec2::new(-0.3, 0.0), inner, BLOCK_M, 300));
        assert!(!a.yielding(0, Vec2::new(-0.7, 0.45), outer, BLOCK_M, 300));
    }

    /// Goals far apart, a swap (each in the other's way), an arrived robot (no longer
    /// planned) and a yield that has lasted its limit: no one yields.
    #[test]
    fn only_a_flying_robot_bound_for_a_packed_goal_beyond_is_yielded_to() {
        let mut a = Arrivals::default();
        a.reserve(2);
        // Robot 1's goal is 3 m on: not packed with robot 0's.
        a.yielding(1, Vec2::new(-1.0, 0.0), Vec2::new(3.0, 0.0), BLOCK_M, 300);
        assert!(!a.yielding(0, Vec2::new(-0.3, 0.3), Vec2::zeros(), BLOCK_M, 300));
        // Robot 1 bound for a packed goal beyond, but still 2 m off: not yet.
        a.yielding(1, Vec2::new(-2.0, 0.0), Vec2::new(0.45, 0.0), BLOCK_M, 300);
        assert!(!a.yielding(0, Vec2::new(-0.3, 0.3), Vec2::zeros(), BLOCK_M, 300));
        a.yielding(1, Vec2::new(-1.0, 0.0), Vec2::new(0.45, 0.0), BLOCK_M, 300);
        assert!(a.yielding(0, Vec2::new(-0.3, 0.3), Vec2::zeros(), BLOCK_M, 300));
        // A swap of two goals 0.6 m apart: each passes the other's goal.
        let mut a = Arrivals::default();
        a.reserve(2);
        let (g0, g1) = (Vec2::new(0.3, 0.0), Vec2::new(-0.3, 0.0));
        a.yielding(1, Vec2::new(0.6, 0.0), g1, BLOCK_M, 300);
        assert!(!a.yielding(0, Vec2::new(-0.3, 0.1), g0, BLOCK_M, 300));
        // The inner robot stops being planned (it arrived): after two ticks' worth the
        // outer one goes.
        let mut a = Arrivals::default();
        a.reserve(2);
        a.yielding(1, Vec2::new(-1.2, 0.0), Vec2::zeros(), BLOCK_M, 300);
        let held: Vec<bool> = (0..6)
            .map(|_| a.yielding(0, Vec2::new(-1.0, 0.3), Vec2::new(-0.45, 0.0), BLOCK_M, 300))
            .collect();
        assert_eq!(held, [true, true, true, true, false, false]);
        // A yield lasts at most its limit of ticks.
        let mut a = Arrivals::default();
        a.reserve(2);
        let held: Vec<bool> = (0..4)
            .map(|_| {
                a.yielding(1, Vec2::new(-1.2, 0.0), Vec2::zeros(), BLOCK_M, 2);
                a.yielding(0, Vec2::new(-1.0, 0.3), Vec2::new(-0.45, 0.0), BLOCK_M, 2)
            })
            .collect();
        assert_eq!(held, [true, true, false, false]);
    }
}
