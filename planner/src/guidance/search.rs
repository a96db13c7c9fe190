//! The shortest way on the visibility graph: A* over the start, the goal and the grown
//! obstacles' corners, with the edges tested as the search reaches them, in buffers made
//! once so that a search allocates nothing.

use crate::geometry::{Obstacles, Vec2};

use super::visibility::{clear, clearance, corners};

/// The most nodes a search holds: start, goal and 254 corners (63 boxes, or 31 cylinders).
/// Corners beyond it are left out, which can only make a way longer or not found (the field
/// then pulls to the goal, as without guidance).
pub const MAX_NODES: usize = 256;

/// The most waypoints of a way, the goal included; a longer way is not kept.
pub const MAX_WAYPOINTS: usize = 32;

/// The least clearance an edge from a start or goal inside the margin keeps, m: a robot
/// pushed within the margin of a wall may still fly away from it, never through it.
const LEAST_EDGE_M: f64 = 1e-3;

/// A* buffers for one search at a time.
#[derive(Clone, Debug)]
pub struct Search {
    nodes: heapless::Vec<Vec2, MAX_NODES>,
    /// Clearance of each node from the nearest surface, m.
    clear_m: [f64; MAX_NODES],
    /// Cost so far.
    g: [f64; MAX_NODES],
    prev: [u16; MAX_NODES],
    closed: [bool; MAX_NODES],
}

impl Default for Search {
    fn default() -> Self {
        Search {
            nodes: heapless::Vec::new(),
            clear_m: [0.0; MAX_NODES],
            g: [f64::INFINITY; MAX_NODES],
            prev: [0; MAX_NODES],
            closed: [false; MAX_NODES],
        }
    }
}

impl Search {
    /// The margin the edge between nodes `i` and `j` keeps: `margin_m`, or less where an
    /// end (a start or goal) is closer than that to a surface.
    fn edge_margin(&self, i: usize, j: usize, margin_m: f64) -> f64 {
        margin_m.min(self.clear_m[i] - LEAST_EDGE_M).min(self.clear_m[j] - LEAST_EDGE_M).max(LEAST_EDGE_M)
    }

    /// The shortest way from `start` to `goal` keeping `margin_m` from every surface, into
    /// `way` (waypoints after the start, the goal last); false, and `way` empty, when there
    /// is none within [`MAX_NODES`] and [`MAX_WAYPOINTS`].
    pub fn find(
        &mut self,
        obstacles: &Obstacles,
        start: Vec2,
        goal: Vec2,
        margin_m: f64,
        way: &mut heapless::Vec<Vec2, MAX_WAYPOINTS>,
    ) -> bool {
        way.clear();
        self.nodes.clear();
        // Two pushes into an empty buffer of 256 cannot fail.
        let _ = self.nodes.push(start);
        let _ = self.nodes.push(goal);
        self.clear_m[0] = clearance(obstacles, &start);
        self.clear_m[1] = clearance(obstacles, &goal);
        if clear(obstacles, &start, &goal, self.edge_margin(0, 1, margin_m)) {
            let _ = way.push(goal);
            return true;
        }
        let (nodes, clear_m) = (&mut self.nodes, &mut self.clear_m);
        corners(obstacles, margin_m, |p| {
            let c = clearance(obstacles, &p);
            // A corner inside another obstacle's margin (where walls meet) is no way point.
            if c >= margin_m && nodes.len() < MAX_NODES {
                clear_m[nodes.len()] = c;
                let _ = nodes.push(p);
            }
        });
        let n = self.nodes.len();
        self.g[..n].fill(f64::INFINITY);
        self.closed[..n].fill(false);
        self.g[0] = 0.0;
        loop {
            // The open node of least estimate (a linear scan: a few hundred nodes at most).
            let mut best: Option<(usize, f64)> = None;
            for i in 0..n {
                if !self.closed[i] && self.g[i].is_finite() {
                    let f = self.g[i] + (self.nodes[i] - goal).norm();
                    if best.is_none_or(|(_, b)| f < b) {
                        best = Some((i, f));
                    }
                }
            }
            let Some((i, _)) = best else { return false };
            if i == 1 {
                return self.trace(way);
            }
            self.closed[i] = true;
            for j in 1..n {
                if self.closed[j] {
                    continue;
                }
                let through = self.g[i] + (self.nodes[i] - self.nodes[j]).norm();
                // The cheap test first: most edges cannot improve on what is known.
                if through < self.g[j]
                    && clear(obstacles, &self.nodes[i], &self.nodes[j], self.edge_margin(i, j, margin_m))
                {
                    self.g[j] = through;
                    // Node indices are below MAX_NODES = 256, so they fit.
                    self.prev[j] = i as u16;
                }
            }
        }
    }

    /// The way back from the goal (node 1) to the start (node 0), into `way` in order.
    fn trace(&self, way: &mut heapless::Vec<Vec2, MAX_WAYPOINTS>) -> bool {
        let mut at = 1usize;
        while at != 0 {
            if way.push(self.nodes[at]).is_err() {
                way.clear();
                return false;
            }
            at = usize::from(self.prev[at]);
        }
        way.reverse();
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Obstacle;

    fn u_trap() -> Obstacles {
        // A U open to the west: its bottom at x = 1, arms from x = -1 to 1 at y = ±1.
        let rect = |cx: f64, cy: f64, hx: f64, hy: f64| Obstacle::Rect {
            center: Vec2::new(cx, cy),
            half_extents: Vec2::new(hx, hy),
            yaw: 0.0,
        };
        Obstacles::new(vec![
            rect(1.0, 0.0, 0.1, 1.1),
            rect(0.0, 1.0, 1.1, 0.1),
            rect(0.0, -1.0, 1.1, 0.1),
            Obstacle::Border { min: Vec2::repeat(-4.0), max: Vec2::repeat(4.0) },
        ])
    }

    #[test]
    fn a_way_round_a_u_goes_past_its_arms_and_keeps_clear() {
        let map = u_trap();
        let mut search = Search::default();
        let mut way = heapless::Vec::new();
        let (start, goal) = (Vec2::new(0.0, 0.0), Vec2::new(2.5, 0.0));
        assert!(search.find(&map, start, goal, 0.15, &mut way));
        assert_eq!(way.last(), Some(&goal));
        assert!(way.len() >= 3, "out of the mouth and round an arm: {way:?}");
        let mut from = start;
        let mut length = 0.0;
        for p in &way {
            assert!(clear(&map, &from, p, 0.1), "{from} -> {p}");
            length += (p - from).norm();
            from = *p;
        }
        // Out of the mouth past an arm's inner corner, round its outer one and the bottom's:
        // 6.31 m by hand (corners 0.17 m out).
        assert!((length - 6.31).abs() < 0.02, "{length}");
        // In the open the way is the goal alone.
        assert!(search.find(&map, Vec2::new(-3.0, -3.0), Vec2::new(3.0, -3.0), 0.15, &mut way));
        assert_eq!(way.as_slice(), &[Vec2::new(3.0, -3.0)]);
    }

    #[test]
    fn no_way_through_a_closed_wall_and_none_into_an_obstacle() {
        let wall = Obstacles::new(vec![
            Obstacle::Rect { center: Vec2::zeros(), half_extents: Vec2::new(0.1, 5.0), yaw: 0.0 },
            Obstacle::Border { min: Vec2::repeat(-4.0), max: Vec2::repeat(4.0) },
        ]);
        let mut search = Search::default();
        let mut way = heapless::Vec::new();
        assert!(!search.find(&wall, Vec2::new(-1.0, 0.0), Vec2::new(1.0, 0.0), 0.15, &mut way));
        assert!(way.is_empty());
        // A door 0.4 m wide passes a margin of 0.15 m, not of 0.25 m.
        let door = Obstacles::new(vec![
            Obstacle::Rect { center: Vec2::new(0.0, 2.2), half_extents: Vec2::new(0.1, 2.0), yaw: 0.0 },
            Obstacle::Rect { center: Vec2::new(0.0, -2.2), half_extents: Vec2::new(0.1, 2.0), yaw: 0.0 },
            Obstacle::Border { min: Vec2::repeat(-4.0), max: Vec2::repeat(4.0) },
        ]);
        let (start, goal) = (Vec2::new(-2.0, 1.5), Vec2::new(2.0, 1.5));
        assert!(search.find(&door, start, goal, 0.15, &mut way));
        assert!(way.iter().any(|p| p.x.abs() < 0.5 && p.y.abs() < 0.3), "through the door: {way:?}");
        assert!(!search.find(&door, start, goal, 0.25, &mut way));
    }
}
