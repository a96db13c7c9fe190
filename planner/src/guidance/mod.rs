//! Global guidance from the known map: each robot's way to its goal through the static
//! obstacles and the fence, and the point on it the field pulls towards.
//!
//! A potential field cannot find a way it does not point to: behind a U open towards the
//! robot, or along an S between two long walls, the attraction to the goal holds the
//! robot in a minimum (docs/rpf.md, "Guidance"). The station knows the map exactly, so
//! the product planner reads it as a map: the shortest way on the visibility graph of
//! the obstacles grown by the robot's clearance ([`search`]), found when a leg starts, when
//! the robot has lost sight of the point it flies to, and when it stalls. The field then
//! pulls towards the furthest waypoint in sight instead of the goal; everything else
//! (the gains, the repulsion, the rules for passages, the safety layer) is unchanged, so
//! no guarantee of the shield is lost. Where the goal is in sight the way is the goal
//! alone, and the planner flies exactly as without guidance.
//!
//! Nothing here allocates once [`Guidance::reserve`] made each robot's way: the search's
//! buffers are made with the planner, and ways are `heapless`.

mod search;
mod visibility;

pub use search::{MAX_NODES, MAX_WAYPOINTS, Search};

use crate::geometry::{Obstacles, Vec2};

/// Within this of a waypoint (not the goal) a robot moves on to the next one, m, even
/// before it sees it: a robot pushed onto a corner by others still follows its way.
pub const REACH_M: f64 = 0.25;

/// Every this many ticks a robot checks that its waypoint is still in sight, and searches
/// its way again if not: a robot jostled behind a corner for a moment keeps its way, and
/// a search costs a few hundred segment tests.
pub const RESEARCH_TICKS: u32 = 10;

/// How far past a waypoint along the next leg the field pulls, m.
pub const LEAD_M: f64 = 0.5;

/// One robot's way.
#[derive(Clone, Debug, Default)]
struct Way {
    /// The goal it leads to; another goal is another leg.
    goal: Option<Vec2>,
    /// The obstacles it was found among, by count: a new map is searched again.
    map_len: usize,
    /// Waypoints after the start, the goal last; empty when no way was found.
    points: heapless::Vec<Vec2, MAX_WAYPOINTS>,
    /// Index of the waypoint flown to.
    next: usize,
    /// The way's length from that waypoint on, m.
    rest_m: f64,
    /// Where the last search started.
    from: Vec2,
    /// Ticks since the last search.
    since: u32,
    /// Searches so far, for tests and logs.
    searches: u32,
}

impl Way {
    /// Moves on to waypoint `next`, and measures the way from there on.
    fn fly_to(&mut self, next: usize) {
        self.next = next;
        self.rest_m = self
            .points
            .get(next..)
            .map_or(0.0, |rest| rest.windows(2).map(|w| (w[1] - w[0]).norm()).sum::<f64>());
    }

    /// The waypoint flown to, or the goal where no way was found.
    fn waypoint(&self, goal: &Vec2) -> Vec2 {
        self.points.get(self.next).copied().unwrap_or(*goal)
    }

    /// The point the field pulls to: [`LEAD_M`] past the waypoint along the way's next
    /// leg, so a robot swings round a corner rather than aiming at it (the field's
    /// repulsion holds a robot off a corner further than the way passes it), or the goal.
    fn target(&self, goal: &Vec2) -> Vec2 {
        match (self.points.get(self.next), self.points.get(self.next + 1)) {
            (Some(p), Some(q)) => {
                let leg = q - p;
                let length = leg.norm();
                if length > 0.0 { p + leg * (LEAD_M.min(length) / length) } else { *p }
            }
            (Some(p), None) => *p,
            _ => *goal,
        }
    }
}

/// Every robot's way, and the search that finds them.
#[derive(Clone, Debug, Default)]
pub struct Guidance {
    search: Box<Search>,
    ways: Vec<Way>,
}

impl Guidance {
    /// Makes the ways of robots `0..robots`, so that their ticks allocate nothing.
    pub fn reserve(&mut self, robots: usize) {
        if self.ways.len() < robots {
            self.ways.resize(robots, Way::default());
        }
    }

    /// Searches robot `robot`'s way from `position` to `goal` again now.
    pub fn research(
        &mut self,
        robot: usize,
        obstacles: &Obstacles,
        position: Vec2,
        goal: Vec2,
        margin_m: f64,
    ) {
        self.reserve(robot + 1);
        let way = &mut self.ways[robot];
        self.search.find(obstacles, position, goal, margin_m, &mut way.points);
        way.goal = Some(goal);
        way.from = position;
        way.map_len = obstacles.items().len();
        way.fly_to(0);
        way.since = 0;
        way.searches = way.searches.saturating_add(1);
    }

    /// Robot `robot` stalled at `position`: its way is searched again if it has moved
    /// more than [`REACH_M`] since the last search (from the same place, the same way).
    pub fn stalled(
        &mut self,
        robot: usize,
        obstacles: &Obstacles,
        position: Vec2,
        goal: Vec2,
        margin_m: f64,
    ) {
        if self.ways.get(robot).is_none_or(|w| (w.from - position).norm() > REACH_M) {
            self.research(robot, obstacles, position, goal, margin_m);
        }
    }

    /// The point robot `robot`'s field pulls towards this tick, at `position` bound for
    /// `goal`, with `clearance_m` to the nearest surface; `margin_m` is what its way keeps
    /// from every surface. A new goal (a leg starts) or a new map is searched at once; a
    /// waypoint out of sight after [`RESEARCH_TICKS`], since the robot was pushed off its
    /// way.
    pub fn target(
        &mut self,
        robot: usize,
        obstacles: &Obstacles,
        position: Vec2,
        goal: Vec2,
        clearance_m: f64,
        margin_m: f64,
    ) -> Vec2 {
        self.reserve(robot + 1);
        let way = &self.ways[robot];
        if way.goal != Some(goal) || way.map_len != obstacles.items().len() {
            self.research(robot, obstacles, position, goal, margin_m);
        }
        // From a robot inside the margin (pushed there by others, or a goal by a wall),
        // sight lines keep what clearance it has.
        let sight = margin_m.min(clearance_m - 1e-3).max(1e-3);
        let way = &mut self.ways[robot];
        way.since = way.since.saturating_add(1);
        let mut next = way.next;
        while next + 1 < way.points.len() {
            let (here, ahead) = (way.points[next], way.points[next + 1]);
            if (position - here).norm() < REACH_M || visibility::clear(obstacles, &position, &ahead, sight) {
                next += 1;
            } else {
                break;
            }
        }
        if next != way.next {
            way.fly_to(next);
        }
        let target = way.target(&goal);
        // Whether the waypoint is still in sight is asked once every RESEARCH_TICKS only.
        let due = way.since >= RESEARCH_TICKS && way.since.is_multiple_of(RESEARCH_TICKS);
        if due && !visibility::clear(obstacles, &position, &way.waypoint(&goal), sight) {
            self.research(robot, obstacles, position, goal, margin_m);
            return self.ways[robot].target(&goal);
        }
        target
    }

    /// How far robot `robot` still has to fly along its way from `position`, m: the goal
    /// distance where the goal is in sight or no way was found.
    pub fn remaining(&self, robot: usize, position: &Vec2, goal: &Vec2) -> f64 {
        let Some(way) = self.ways.get(robot).filter(|w| w.goal == Some(*goal)) else {
            return (goal - position).norm();
        };
        let Some(first) = way.points.get(way.next) else { return (goal - position).norm() };
        // The rest is measured when the robot moves on to a waypoint, not every tick.
        (first - position).norm() + way.rest_m
    }

    /// Robot `robot`'s way from the waypoint it flies to on, the goal last (empty before
    /// its first tick, or when no way was found): what the live view would draw.
    pub fn way(&self, robot: usize) -> &[Vec2] {
        self.ways.get(robot).map_or(&[], |w| &w.points[w.next.min(w.points.len())..])
    }

    /// How many times robot `robot`'s way was searched.
    pub fn searches(&self, robot: usize) -> u32 {
        self.ways.get(robot).map_or(0, |w| w.searches)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Obstacle;

    #[test]
    fn a_robot_follows_its_way_and_searches_again_only_when_needed() {
        // A wall across the way from the south border, with a gap at its north end.
        let map = Obstacles::new(vec![
            Obstacle::Rect { center: Vec2::new(0.0, -1.5), half_extents: Vec2::new(0.1, 2.5), yaw: 0.0 },
            Obstacle::Border { min: Vec2::repeat(-4.0), max: Vec2::repeat(4.0) },
        ]);
        let (start, goal) = (Vec2::new(-2.0, 0.0), Vec2::new(2.0, 0.0));
        let mut g = Guidance::default();
        let clearance = |p: &Vec2| map.nearest(p).map_or(f64::INFINITY, |s| s.distance);
        let first = g.target(0, &map, start, goal, clearance(&start), 0.15);
        assert_eq!(g.searches(0), 1);
        // Past the wall's north-west corner, along the leg over its end.
        assert!(first.y > 1.0 && (first.x - 0.23).abs() < 1e-9, "to the wall's north end first: {first}");
        assert!(g.remaining(0, &start, &goal) > (goal - start).norm());
        // Past the end the goal is in sight: the field pulls to the goal itself.
        let past = Vec2::new(0.3, 1.4);
        assert_eq!(g.target(0, &map, past, goal, clearance(&past), 0.15), goal);
        assert!((g.remaining(0, &past, &goal) - (goal - past).norm()).abs() < 1e-12);
        assert_eq!(g.searches(0), 1);
        // A new goal is a new leg.
        let back = Vec2::new(-2.0, -2.0);
        g.target(0, &map, past, back, clearance(&past), 0.15);
        assert_eq!(g.searches(0), 2);
        // Pushed back behind the wall, the robot searches again, once the pause is over.
        let behind = Vec2::new(-1.0, -2.5);
        let mut targets = Vec::new();
        let lost = Vec2::new(1.0, -2.5);
        g.target(1, &map, lost, Vec2::new(1.0, -3.0), clearance(&lost), 0.15);
        for _ in 0..RESEARCH_TICKS {
            targets.push(g.target(1, &map, behind, Vec2::new(1.0, -3.0), clearance(&behind), 0.15));
        }
        assert_eq!(g.searches(1), 2, "{targets:?}");
        assert!(targets.last().is_some_and(|t| t.y > 1.0), "{targets:?}");
    }
}
