//! Passability by construction: the gap between two obstacles, and an occupancy grid
//! inflated by the safety radius whose connected components say which start reaches
//! which goal.

use rpf_planner::{Obstacle, Obstacles, Vec2};

/// Spacing of the points an obstacle's boundary is sampled at when a gap has no closed
/// form, m. Between two samples the true gap is at most this squared over eight times the
/// radius of curvature below the sampled one, far under a millimetre here.
const SAMPLE_SPACING: f64 = 0.01;

/// Points on the boundary of a circle or box, corners included, at most
/// [`SAMPLE_SPACING`] apart. A border yields its four corners and edges.
fn boundary(o: &Obstacle) -> Vec<Vec2> {
    match o {
        Obstacle::Circle { center, radius } => {
            let n = ((std::f64::consts::TAU * radius / SAMPLE_SPACING).ceil() as usize).clamp(8, 100_000);
            (0..n)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / n as f64;
                    center + Vec2::new(a.cos(), a.sin()) * *radius
                })
                .collect()
        }
        _ => {
            let corners = o.outline(4);
            let mut points = Vec::new();
            for (k, a) in corners.iter().enumerate() {
                let b = corners[(k + 1) % corners.len()];
                let n = (((b - a).norm() / SAMPLE_SPACING).ceil() as usize).clamp(1, 100_000);
                points.extend((0..n).map(|j| a + (b - a) * (j as f64 / n as f64)));
            }
            points
        }
    }
}

/// The free distance between two obstacles' surfaces, m, negative when they overlap.
///
/// Exact for a cylinder and anything. For two boxes, the least signed distance of either's sampled
/// boundary to the other: two convex shapes that overlap have a boundary point of one
/// inside the other, and the nearest points of two disjoint ones include a corner or lie
/// between samples [`SAMPLE_SPACING`] apart.
pub(crate) fn gap(a: &Obstacle, b: &Obstacle) -> f64 {
    match (a, b) {
        (Obstacle::Circle { center: ca, radius: ra }, Obstacle::Circle { center: cb, radius: rb }) => {
            (ca - cb).norm() - ra - rb
        }
        // A box's signed distance at the cylinder's centre, less the radius: exact.
        (Obstacle::Circle { center, radius }, o) | (o, Obstacle::Circle { center, radius }) => {
            o.surface(center).distance - radius
        }
        _ => {
            let (ba, bb) = (bounding(a), bounding(b));
            let apart = (ba.0 - bb.0).norm() - ba.1 - bb.1;
            // Far apart: the gap is at least that of the bounding circles, which is enough
            // for every use here; only close boxes are sampled.
            if apart >= 1.0 {
                return apart;
            }
            let one = boundary(a).iter().map(|p| b.surface(p).distance).fold(f64::INFINITY, f64::min);
            let two = boundary(b).iter().map(|p| a.surface(p).distance).fold(f64::INFINITY, f64::min);
            one.min(two)
        }
    }
}

/// A circle holding the obstacle: centre and radius.
fn bounding(o: &Obstacle) -> (Vec2, f64) {
    match o {
        Obstacle::Circle { center, radius } => (*center, *radius),
        Obstacle::Rect { center, half_extents, .. } => (*center, half_extents.norm()),
        Obstacle::Border { min, max } => ((min + max) / 2.0, (max - min).norm() / 2.0),
    }
}

/// The free distance between an obstacle and the inside of the arena's border, m:
/// negative when it pokes out.
pub(crate) fn wall_gap(o: &Obstacle, lo: Vec2, hi: Vec2) -> f64 {
    let border = Obstacle::Border { min: lo, max: hi };
    boundary(o).iter().map(|p| border.surface(p).distance).fold(f64::INFINITY, f64::min)
}

/// Cell size of the occupancy grid, m.
pub(crate) const CELL: f64 = 0.05;

/// The arena's free cells, grouped into connected components.
///
/// A cell is free when its centre lies at least `r + 0.75·CELL` from every surface; the
/// segment between two 4-neighbouring free centres then stays at least r from every
/// surface (each of its points lies within CELL/2 of a centre), so cells connected on the
/// grid are connected for a robot of radius r.
pub(crate) struct Grid {
    lo: Vec2,
    nx: usize,
    ny: usize,
    /// Component of each cell, 0 for blocked.
    label: Vec<u32>,
}

impl Grid {
    /// The grid of the arena `lo`–`hi` among `obstacles` (its border included) for robots
    /// of radius `r`. The arena is bounded where it comes in (at most 100 m a side, so
    /// 2000 cells).
    pub(crate) fn new(lo: Vec2, hi: Vec2, obstacles: &Obstacles, r: f64) -> Self {
        let cells = |extent: f64| ((extent / CELL).ceil().max(1.0) as usize).min(4000);
        let (nx, ny) = (cells(hi.x - lo.x), cells(hi.y - lo.y));
        let inflate = r + 0.75 * CELL;
        let centre = |x: usize, y: usize| lo + Vec2::new((x as f64 + 0.5) * CELL, (y as f64 + 0.5) * CELL);
        let mut free: Vec<bool> = (0..nx * ny)
            .map(|k| {
                let c = centre(k % nx, k / nx);
                c.x < hi.x && c.y < hi.y
            })
            .collect();
        // Each obstacle blocks only the cells near it: visit the cells of its bounding
        // square grown by the inflation, not the whole grid (a border visits them all).
        for o in obstacles.items() {
            let (x0, x1, y0, y1) = match o {
                Obstacle::Border { .. } => (0, nx, 0, ny),
                _ => {
                    let (c, radius) = bounding(o);
                    let reach = radius + inflate + CELL;
                    let index = |v: f64, n: usize| ((v / CELL).floor().max(0.0) as usize).min(n);
                    let (a, b) = (c - Vec2::repeat(reach) - lo, c + Vec2::repeat(reach) - lo);
                    (index(a.x, nx), index(b.x, nx) + 1, index(a.y, ny), index(b.y, ny) + 1)
                }
            };
            for y in y0..y1.min(ny) {
                for x in x0..x1.min(nx) {
                    let k = y * nx + x;
                    if free[k] && o.surface(&centre(x, y)).distance < inflate {
                        free[k] = false;
                    }
                }
            }
        }
        let mut label = vec![0u32; nx * ny];
        let mut next = 0u32;
        let mut stack = Vec::new();
        for seed in 0..nx * ny {
            if !free[seed] || label[seed] != 0 {
                continue;
            }
            next += 1;
            label[seed] = next;
            stack.push(seed);
            while let Some(k) = stack.pop() {
                let (x, y) = (k % nx, k / nx);
                let mut visit = |j: usize| {
                    if free[j] && label[j] == 0 {
                        label[j] = next;
                        stack.push(j);
                    }
                };
                if x > 0 {
                    visit(k - 1);
                }
                if x + 1 < nx {
                    visit(k + 1);
                }
                if y > 0 {
                    visit(k - nx);
                }
                if y + 1 < ny {
                    visit(k + nx);
                }
            }
        }
        Grid { lo, nx, ny, label }
    }

    fn component(&self, p: &Vec2) -> u32 {
        let d = (p - self.lo) / CELL;
        if !(d.x >= 0.0 && d.y >= 0.0) {
            return 0;
        }
        let (x, y) = (d.x.floor() as usize, d.y.floor() as usize);
        if x >= self.nx || y >= self.ny { 0 } else { self.label[y * self.nx + x] }
    }

    /// Whether a robot of radius r can fly from `a` to `b` without touching a surface.
    pub(crate) fn connected(&self, a: &Vec2, b: &Vec2) -> bool {
        let ca = self.component(a);
        ca != 0 && ca == self.component(b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect(x: f64, y: f64, w: f64, h: f64, yaw_deg: f64) -> Obstacle {
        Obstacle::Rect {
            center: Vec2::new(x, y),
            half_extents: Vec2::new(w / 2.0, h / 2.0),
            yaw: yaw_deg.to_radians(),
        }
    }

    #[test]
    fn gaps_between_shapes() {
        let c = |x: f64, r: f64| Obstacle::Circle { center: Vec2::new(x, 0.0), radius: r };
        assert!((gap(&c(0.0, 0.5), &c(2.0, 0.5)) - 1.0).abs() < 1e-12);
        // A box 1 m wide at x = 2 and a cylinder of 0.5 at 0: 1 m between.
        assert!((gap(&c(0.0, 0.5), &rect(2.0, 0.0, 1.0, 1.0, 0.0)) - 1.0).abs() < 1e-3);
        // Two thin bars crossing as a plus sign overlap though no corner is inside the other.
        assert!(gap(&rect(0.0, 0.0, 2.0, 0.1, 0.0), &rect(0.0, 0.0, 0.1, 2.0, 0.0)) < 0.0);
        // Corner to face: a box turned 45° with its corner 0.3 m from a face.
        let d = gap(&rect(0.0, 0.0, 1.0, 1.0, 0.0), &rect(0.8 + 0.25 * 2f64.sqrt(), 0.0, 0.5, 0.5, 45.0));
        assert!((d - 0.3).abs() < 1e-3, "{d}");
        let w = wall_gap(&c(4.0, 0.5), Vec2::new(-5.0, -5.0), Vec2::new(5.0, 5.0));
        assert!((w - 0.5).abs() < 1e-12);
    }

    #[test]
    fn a_wall_with_a_door_connects_only_through_a_wide_enough_door() {
        let (lo, hi) = (Vec2::new(-2.0, -2.0), Vec2::new(2.0, 2.0));
        let wall = |door: f64| {
            let h = 2.0 - door / 2.0;
            Obstacles::new(vec![
                rect(0.0, door / 2.0 + h / 2.0, 0.2, h, 0.0),
                rect(0.0, -door / 2.0 - h / 2.0, 0.2, h, 0.0),
                Obstacle::Border { min: lo, max: hi },
            ])
        };
        let (a, b) = (Vec2::new(-1.0, 0.5), Vec2::new(1.0, -0.5));
        assert!(Grid::new(lo, hi, &wall(0.4), 0.1).connected(&a, &b));
        // 0.15 m: narrower than a robot (2r = 0.2 m).
        assert!(!Grid::new(lo, hi, &wall(0.15), 0.1).connected(&a, &b));
        let g = Grid::new(lo, hi, &wall(0.4), 0.1);
        assert!(g.connected(&a, &Vec2::new(-1.5, 1.5)));
        assert!(!g.connected(&a, &Vec2::new(0.0, 1.0)), "inside the wall");
        assert!(!g.connected(&a, &Vec2::new(3.0, 0.0)), "outside the arena");
    }
}
