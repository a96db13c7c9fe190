//! A fleet tick: every robot planned from one snapshot, neighbours found through a
//! spatial hash so that 1000 robots cost O(N), not O(N²).
//!
//! The hash buckets cells of side d_r, so every robot within d_r of another lies in the
//! 3 × 3 cells around it. Buckets come from hashing the cell coordinates into a table of
//! about 2N slots: memory stays bounded however far apart the robots are (a uniform grid
//! over the bounding box would grow with the spread). A hash collision only adds
//! candidates, which the distance test drops.

use crate::geometry::{Obstacles, Vec2};
use crate::method::{Command, Method, plan};
use crate::params::Params;
use crate::situation::{RobotState, Situation};

/// The planner of a whole fleet; its buffers are sized once and reused every tick.
#[derive(Clone, Debug, Default)]
pub struct FleetTick {
    /// Bucket b holds `order[bucket_start[b]..bucket_start[b + 1]]`.
    bucket_start: Vec<u32>,
    /// Table size − 1 (a power of two minus one).
    mask: usize,
    order: Vec<u32>,
    bucket_of: Vec<u32>,
    neighbours: Vec<RobotState>,
}

impl FleetTick {
    /// A fleet planner whose buffers hold `capacity` robots (more robots still work: the
    /// buffers then grow once).
    pub fn with_capacity(capacity: usize) -> Self {
        let table = table_size(capacity);
        FleetTick {
            bucket_start: Vec::with_capacity(table + 2),
            mask: table - 1,
            order: Vec::with_capacity(capacity),
            bucket_of: Vec::with_capacity(capacity),
            neighbours: Vec::with_capacity(capacity),
        }
    }

    /// Plans every robot of the snapshot `robots` (goal `goals[i]` for robot i) with
    /// `method`, writing robot i's command into `out[i]`. Robot i is robot i to the method
    /// too ([`Situation::robot`]); when the snapshot leaves robots out, give their fleet
    /// indices with [`FleetTick::tick_with_ids`].
    ///
    /// Allocation-free once the buffers have reached the fleet's size.
    ///
    /// # Panics
    /// If `goals` or `out` is not as long as `robots`.
    pub fn tick(
        &mut self,
        method: &mut (impl Method + ?Sized),
        params: &Params,
        obstacles: &Obstacles,
        robots: &[RobotState],
        goals: &[Vec2],
        out: &mut [Command],
    ) {
        self.run(method, params, obstacles, robots, |i| i, goals, out);
    }

    /// As [`FleetTick::tick`], with robot i of the snapshot known to the method as `ids[i]`:
    /// the station's snapshot holds only the drones Motive sees, and a drone must keep its
    /// per-robot state when another drops out.
    ///
    /// # Panics
    /// If `ids`, `goals` or `out` is not as long as `robots`.
    #[allow(clippy::too_many_arguments)]
    pub fn tick_with_ids(
        &mut self,
        method: &mut (impl Method + ?Sized),
        params: &Params,
        obstacles: &Obstacles,
        robots: &[RobotState],
        ids: &[usize],
        goals: &[Vec2],
        out: &mut [Command],
    ) {
        assert!(ids.len() == robots.len(), "one id per robot");
        self.run(method, params, obstacles, robots, |i| ids[i], goals, out);
    }

    #[allow(clippy::too_many_arguments)]
    fn run(
        &mut self,
        method: &mut (impl Method + ?Sized),
        params: &Params,
        obstacles: &Obstacles,
        robots: &[RobotState],
        id: impl Fn(usize) -> usize,
        goals: &[Vec2],
        out: &mut [Command],
    ) {
        assert!(
            goals.len() == robots.len() && out.len() == robots.len(),
            "one goal and one command per robot"
        );
        let cell = params.detection_range;
        self.index(robots, cell);
        let mask = self.mask;
        for (i, me) in robots.iter().enumerate() {
            let (cx, cy) = cell_of(&me.position, cell);
            let mut seen = [u32::MAX; 9];
            self.neighbours.clear();
            for (k, (dx, dy)) in NEIGHBOUR_CELLS.iter().enumerate() {
                let b = bucket(cx + dx, cy + dy, mask);
                if seen[..k].contains(&b) {
                    continue;
                }
                seen[k] = b;
                let (start, end) = (self.bucket_start[b as usize], self.bucket_start[b as usize + 1]);
                for &j in &self.order[start as usize..end as usize] {
                    let other = &robots[j as usize];
                    if j as usize != i && (other.position - me.position).norm() < params.detection_range {
                        self.neighbours.push(*other);
                    }
                }
            }
            let s = Situation { robot: id(i), me: *me, goal: goals[i], obstacles, others: &self.neighbours };
            out[i] = plan(method, params, &s);
        }
    }

    /// Counting sort of the robots by bucket.
    fn index(&mut self, robots: &[RobotState], cell: f64) {
        let table = table_size(robots.len());
        self.mask = table - 1;
        let mask = self.mask;
        self.bucket_start.clear();
        self.bucket_start.resize(table + 2, 0);
        self.bucket_of.clear();
        for r in robots {
            let (cx, cy) = cell_of(&r.position, cell);
            let b = bucket(cx, cy, mask);
            self.bucket_of.push(b);
            self.bucket_start[b as usize + 2] += 1;
        }
        // Prefix sums shifted by one, so the fill below can use bucket_start[b + 1] as
        // the write cursor and leaves bucket_start[b]..bucket_start[b + 1] as bucket b.
        for k in 2..self.bucket_start.len() {
            self.bucket_start[k] += self.bucket_start[k - 1];
        }
        self.order.clear();
        self.order.resize(robots.len(), 0);
        for (i, &b) in self.bucket_of.iter().enumerate() {
            let cursor = &mut self.bucket_start[b as usize + 1];
            self.order[*cursor as usize] = i as u32;
            *cursor += 1;
        }
    }
}

const NEIGHBOUR_CELLS: [(i64, i64); 9] =
    [(0, 0), (-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)];

/// A power of two ≥ 2N (at least 16), so buckets average under one robot.
fn table_size(robots: usize) -> usize {
    (2 * robots).next_power_of_two().max(16)
}

fn cell_of(p: &Vec2, cell: f64) -> (i64, i64) {
    // Saturating float → int casts keep absurd coordinates in some cell rather than panicking.
    ((p.x / cell).floor() as i64, (p.y / cell).floor() as i64)
}

fn bucket(cx: i64, cy: i64, mask: usize) -> u32 {
    // Two large odd multipliers (from the FxHash / Teschner et al. family) spread
    // neighbouring cells over the table.
    let h = (cx as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (cy as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    ((h ^ (h >> 29)) as usize & mask) as u32
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::method::Apf;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A method that records how many neighbours within range it was shown.
    struct Count(Vec<usize>);
    impl Method for Count {
        fn plan(&mut self, params: &Params, s: &Situation<'_>) -> Command {
            let n = s
                .others
                .iter()
                .filter(|o| (o.position - s.me.position).norm() < params.detection_range)
                .count();
            assert!(s.others.iter().all(|o| o.position != s.me.position), "the robot itself was passed");
            self.0.push(n);
            Command::hold(&s.me)
        }
    }

    /// A method that records which robot it plans.
    struct Who(Vec<usize>);
    impl Method for Who {
        fn plan(&mut self, _: &Params, s: &Situation<'_>) -> Command {
            self.0.push(s.robot);
            Command::hold(&s.me)
        }
    }

    #[test]
    fn the_method_knows_each_robot_by_its_fleet_index() {
        let params = Params::default();
        let robots: Vec<_> = (0..3).map(|k| RobotState::at_rest(Vec2::new(k as f64, 0.0), 0.0)).collect();
        let goals = vec![Vec2::new(9.0, 9.0); 3];
        let mut out = vec![Command::hold(&robots[0]); 3];
        let mut who = Who(Vec::new());
        let mut fleet = FleetTick::with_capacity(3);
        fleet.tick(&mut who, &params, &Obstacles::none(), &robots, &goals, &mut out);
        assert_eq!(who.0, [0, 1, 2]);
        // Drone 1 of four dropped out of the snapshot: the others keep their indices.
        who.0.clear();
        fleet.tick_with_ids(&mut who, &params, &Obstacles::none(), &robots, &[0, 2, 3], &goals, &mut out);
        assert_eq!(who.0, [0, 2, 3]);
    }

    #[test]
    fn spatial_hash_finds_exactly_the_brute_force_neighbours() {
        let params = Params::default();
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for n in [1usize, 2, 17, 300] {
            let robots: Vec<_> = (0..n)
                .map(|_| {
                    RobotState::at_rest(
                        Vec2::new(rng.random_range(-40.0..40.0), rng.random_range(-40.0..40.0)),
                        0.0,
                    )
                })
                .collect();
            let goals = vec![Vec2::new(100.0, 100.0); n];
            let mut out = vec![Command::hold(&robots[0]); n];
            let mut count = Count(Vec::new());
            FleetTick::with_capacity(4).tick(
                &mut count,
                &params,
                &Obstacles::none(),
                &robots,
                &goals,
                &mut out,
            );
            for (i, me) in robots.iter().enumerate() {
                let brute = robots
                    .iter()
                    .enumerate()
                    .filter(|(j, o)| *j != i && (o.position - me.position).norm() < params.detection_range)
                    .count();
                assert_eq!(count.0[i], brute, "robot {i} of {n}");
            }
        }
    }

    #[test]
    fn fleet_tick_equals_planning_each_robot_alone() {
        let params = Params::default();
        let robots: Vec<_> =
            (0..12).map(|k| RobotState::at_rest(Vec2::new(k as f64 * 1.1, (k % 3) as f64), 0.3)).collect();
        let goals: Vec<_> = (0..12).map(|k| Vec2::new(20.0 - k as f64, 5.0)).collect();
        let mut out = vec![Command::hold(&robots[0]); 12];
        FleetTick::default().tick(
            &mut Apf::default(),
            &params,
            &Obstacles::none(),
            &robots,
            &goals,
            &mut out,
        );
        for i in 0..12 {
            let others: Vec<_> =
                robots.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, r)| *r).collect();
            let s = Situation {
                robot: i,
                me: robots[i],
                goal: goals[i],
                obstacles: &Obstacles::none(),
                others: &others,
            };
            let alone = plan(&mut Apf::default(), &params, &s);
            assert!((alone.velocity - out[i].velocity).norm() < 1e-12, "robot {i}");
        }
    }
}
