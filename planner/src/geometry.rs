//! The horizontal plane the planner works in: obstacles as circles and (possibly rotated)
//! rectangles, the arena border, nearest-surface queries and local-frame azimuths.
//!
//! Each drone flies at its own altitude, so planning is 2-D: cylinders become circles,
//! boxes and walls become rectangles, and the border of the flight area is a rectangle
//! whose *inside* is free, as the paper's experiment treats it.

use nalgebra::{Rotation2, Vector2};

/// A point or vector in the horizontal plane, metres, world frame (x east, y north).
pub type Vec2 = Vector2<f64>;

/// Wraps an angle into (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let w = a.rem_euclid(TAU);
    if w > PI { w - TAU } else { w }
}

/// The unit vector of a heading angle (radians, counter-clockwise from +x).
pub fn heading_vector(heading: f64) -> Vec2 {
    Vec2::new(heading.cos(), heading.sin())
}

/// Azimuth of `target` seen from `from` in the local frame of a robot whose heading is
/// `heading`: 0 straight ahead, positive to the left (counter-clockwise), in (−π, π].
pub fn azimuth(from: &Vec2, heading: f64, target: &Vec2) -> f64 {
    let d = target - from;
    wrap_angle(d.y.atan2(d.x) - heading)
}

/// A static obstacle.
#[derive(Clone, Debug, PartialEq)]
pub enum Obstacle {
    /// A cylinder seen from above.
    Circle {
        /// Centre in metres.
        center: Vec2,
        /// Radius in metres.
        radius: f64,
    },
    /// A box or wall seen from above, rotated by `yaw` about its centre.
    Rect {
        /// Centre in metres.
        center: Vec2,
        /// Half the side lengths along the box's own x and y axes, metres.
        half_extents: Vec2,
        /// Rotation of the box's axes from the world's, radians.
        yaw: f64,
    },
    /// The border of the flight area: free inside the axis-aligned rectangle, solid outside.
    Border {
        /// Lower-left corner in metres.
        min: Vec2,
        /// Upper-right corner in metres.
        max: Vec2,
    },
}

/// The point of an obstacle's surface nearest to a robot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Surface {
    /// The nearest surface point p_o.
    pub point: Vec2,
    /// Signed distance from the robot to the surface: positive in free space, negative
    /// inside the obstacle.
    pub distance: f64,
    /// Unit normal of the surface at `point`, pointing into free space. Outside the
    /// obstacle it equals (p − p_o)/d_o; it stays defined inside and on the surface, where
    /// (p − p_o) has no direction of its own.
    pub normal: Vec2,
}

impl Obstacle {
    /// The outline as a counter-clockwise polygon: a rectangle's four corners, or a
    /// circle as the regular polygon of `circle_sides` sides (at least 3) circumscribed
    /// about it, so the polygon contains the circle. ORCA's obstacles and the plots use it.
    pub fn outline(&self, circle_sides: usize) -> Vec<Vec2> {
        let box_corners = |center: &Vec2, h: Vec2, yaw: f64| {
            let rot = Rotation2::new(yaw);
            [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                .iter()
                .map(|(sx, sy)| rot * Vec2::new(sx * h.x, sy * h.y) + center)
                .collect()
        };
        match self {
            Obstacle::Circle { center, radius } => {
                let sides = circle_sides.max(3);
                let step = std::f64::consts::TAU / sides as f64;
                let r = radius / (step / 2.0).cos();
                (0..sides).map(|k| center + heading_vector(step * k as f64) * r).collect()
            }
            Obstacle::Rect { center, half_extents, yaw } => box_corners(center, *half_extents, *yaw),
            Obstacle::Border { min, max } => box_corners(&((min + max) / 2.0), (max - min) / 2.0, 0.0),
        }
    }

    /// The nearest surface point to `p`.
    pub fn surface(&self, p: &Vec2) -> Surface {
        match self {
            Obstacle::Circle { center, radius } => circle_surface(center, *radius, p),
            Obstacle::Rect { center, half_extents, yaw } => {
                rect_surface(center, half_extents, &Rotation2::new(*yaw), p)
            }
            Obstacle::Border { min, max } => border_surface(min, max, p),
        }
    }

    /// [`Obstacle::surface`] with a box's rotation `rot` made beforehand (the same
    /// numbers: `Rotation2::new(yaw)`), as [`Obstacles`] keeps it: a sine and cosine per box
    /// and query were most of a narrow passage's queries.
    fn surface_turned(&self, rot: &Rotation2<f64>, p: &Vec2) -> Surface {
        match self {
            Obstacle::Rect { center, half_extents, .. } => rect_surface(center, half_extents, rot, p),
            _ => self.surface(p),
        }
    }
}

fn rect_surface(center: &Vec2, half_extents: &Vec2, rot: &Rotation2<f64>, p: &Vec2) -> Surface {
    let local = rot.inverse() * (p - center);
    let s = box_surface(&local, half_extents);
    Surface { point: rot * s.point + center, distance: s.distance, normal: rot * s.normal }
}

fn circle_surface(center: &Vec2, radius: f64, p: &Vec2) -> Surface {
    let d = p - center;
    let n = d.norm();
    // At the exact centre every direction is nearest; +x is as good as any.
    let normal = if n > 0.0 { d / n } else { Vec2::x() };
    Surface { point: center + normal * radius, distance: n - radius, normal }
}

/// Nearest surface of an axis-aligned box centred at the origin.
fn box_surface(q: &Vec2, h: &Vec2) -> Surface {
    let outside = Vec2::new((q.x.abs() - h.x).max(0.0), (q.y.abs() - h.y).max(0.0));
    if outside.x > 0.0 || outside.y > 0.0 {
        let point = Vec2::new(q.x.clamp(-h.x, h.x), q.y.clamp(-h.y, h.y));
        let d = q - point;
        let distance = d.norm();
        return Surface { point, distance, normal: d / distance };
    }
    // Inside (or on the surface): the nearest face is the one with the least depth.
    let depth_x = h.x - q.x.abs();
    let depth_y = h.y - q.y.abs();
    if depth_x <= depth_y {
        let sx = if q.x >= 0.0 { 1.0 } else { -1.0 };
        Surface { point: Vec2::new(sx * h.x, q.y), distance: -depth_x, normal: Vec2::new(sx, 0.0) }
    } else {
        let sy = if q.y >= 0.0 { 1.0 } else { -1.0 };
        Surface { point: Vec2::new(q.x, sy * h.y), distance: -depth_y, normal: Vec2::new(0.0, sy) }
    }
}

fn border_surface(min: &Vec2, max: &Vec2, p: &Vec2) -> Surface {
    // Distance to each side, positive inside the arena; the nearest side wins, and outside
    // the arena the most violated one does (it is the most negative).
    let sides = [
        (p.x - min.x, Vec2::new(min.x, p.y), Vec2::x()),
        (max.x - p.x, Vec2::new(max.x, p.y), -Vec2::x()),
        (p.y - min.y, Vec2::new(p.x, min.y), Vec2::y()),
        (max.y - p.y, Vec2::new(p.x, max.y), -Vec2::y()),
    ];
    let mut best = sides[0];
    for s in &sides[1..] {
        if s.0 < best.0 {
            best = *s;
        }
    }
    let (distance, point, normal) = best;
    Surface { point, distance, normal }
}

/// The static obstacles of an arena, searched for the nearest surface.
///
/// A linear scan: lab arenas hold tens of obstacles, and one scan of 50 circles costs less
/// than the policy's first layer.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Obstacles {
    items: Vec<Obstacle>,
    /// Each item's rotation (a box's yaw, the identity for the rest), made once.
    turns: Vec<Rotation2<f64>>,
}

impl Obstacles {
    /// An arena of these obstacles.
    pub fn new(items: Vec<Obstacle>) -> Self {
        let turns = items
            .iter()
            .map(|o| match o {
                Obstacle::Rect { yaw, .. } => Rotation2::new(*yaw),
                _ => Rotation2::identity(),
            })
            .collect();
        Obstacles { items, turns }
    }

    /// No obstacles at all (an open field).
    pub fn none() -> Self {
        Obstacles::default()
    }

    /// The obstacles, in the order given.
    pub fn items(&self) -> &[Obstacle] {
        &self.items
    }

    /// The nearest obstacle surface to `p`, or `None` in an empty arena.
    pub fn nearest(&self, p: &Vec2) -> Option<Surface> {
        let mut best: Option<Surface> = None;
        for (o, rot) in self.items.iter().zip(&self.turns) {
            let s = o.surface_turned(rot, p);
            if best.is_none_or(|b| s.distance < b.distance) {
                best = Some(s);
            }
        }
        best
    }

    /// Calls `f(normal, distance)` for every supporting half-plane of the free space within
    /// `reach` of `p`: the tangent at the nearest point of each cylinder and box (convex, so
    /// the whole obstacle lies behind it), and each side of a border on its own, so that a
    /// robot in a corner keeps clear of both walls. `normal` points into free space and
    /// `distance` is signed (negative inside an obstacle). The safety layer bounds motion
    /// by these planes: staying in front of them keeps a robot off every surface.
    pub fn supporting(&self, p: &Vec2, reach: f64, mut f: impl FnMut(Vec2, f64)) {
        for (o, rot) in self.items.iter().zip(&self.turns) {
            if let Obstacle::Border { min, max } = o {
                let sides = [
                    (p.x - min.x, Vec2::x()),
                    (max.x - p.x, -Vec2::x()),
                    (p.y - min.y, Vec2::y()),
                    (max.y - p.y, -Vec2::y()),
                ];
                for (distance, normal) in sides {
                    if distance < reach {
                        f(normal, distance);
                    }
                }
            } else {
                let s = o.surface_turned(rot, p);
                if s.distance < reach {
                    f(s.normal, s.distance);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    /// The arena's kept rotations give every query the numbers of the obstacle's own.
    #[test]
    fn an_arena_measures_as_its_obstacles_do() {
        let items = vec![
            Obstacle::Rect { center: Vec2::new(1.0, -0.5), half_extents: Vec2::new(0.8, 0.2), yaw: 0.7 },
            Obstacle::Rect { center: Vec2::new(-2.0, 1.0), half_extents: Vec2::new(0.3, 1.2), yaw: -2.1 },
            Obstacle::Circle { center: Vec2::new(0.5, 2.0), radius: 0.4 },
            Obstacle::Border { min: Vec2::repeat(-4.0), max: Vec2::repeat(4.0) },
        ];
        let arena = Obstacles::new(items.clone());
        for i in 0..=40 {
            for j in 0..=40 {
                let p = Vec2::new(-5.0 + 0.25 * f64::from(i), -5.0 + 0.25 * f64::from(j));
                let own = items.iter().map(|o| o.surface(&p)).fold(None, |b: Option<Surface>, s| {
                    if b.is_none_or(|b| s.distance < b.distance) { Some(s) } else { b }
                });
                assert_eq!(arena.nearest(&p), own, "at {p}");
            }
        }
    }

    #[test]
    fn azimuths_are_in_the_robot_frame() {
        let p = Vec2::new(1.0, 1.0);
        // Facing +y, a target at +x is to the right: −π/2.
        assert!(close(azimuth(&p, FRAC_PI_2, &Vec2::new(2.0, 1.0)), -FRAC_PI_2));
        // Facing +y, a target at −x is to the left: +π/2.
        assert!(close(azimuth(&p, FRAC_PI_2, &Vec2::new(0.0, 1.0)), FRAC_PI_2));
        // Facing −x, a target behind (at +x) is at π, not −π.
        assert!(close(azimuth(&p, PI, &Vec2::new(2.0, 1.0)), PI));
        // Facing 45°, a target at 90° world bearing is 45° to the left.
        assert!(close(azimuth(&p, PI / 4.0, &Vec2::new(1.0, 3.0)), PI / 4.0));
        // Heading given unwrapped still yields a wrapped azimuth.
        assert!(close(azimuth(&p, 5.0 * PI / 2.0, &Vec2::new(2.0, 1.0)), -FRAC_PI_2));
    }

    #[test]
    fn wrap_angle_range() {
        assert!(close(wrap_angle(3.0 * PI), PI));
        assert!(close(wrap_angle(-PI), PI));
        assert!(close(wrap_angle(-3.0 * PI / 2.0), FRAC_PI_2));
        assert!(close(wrap_angle(0.25), 0.25));
    }

    #[test]
    fn circle_surface_outside_and_inside() {
        let c = Obstacle::Circle { center: Vec2::new(1.0, 0.0), radius: 0.5 };
        let s = c.surface(&Vec2::new(3.0, 0.0));
        assert!(close(s.distance, 1.5));
        assert_eq!(s.point, Vec2::new(1.5, 0.0));
        assert_eq!(s.normal, Vec2::new(1.0, 0.0));
        let s = c.surface(&Vec2::new(1.0, 0.2));
        assert!(close(s.distance, -0.3));
        assert_eq!(s.normal, Vec2::new(0.0, 1.0));
    }

    #[test]
    fn rect_surface_corner_face_and_rotated() {
        let r = Obstacle::Rect { center: Vec2::zeros(), half_extents: Vec2::new(1.0, 0.5), yaw: 0.0 };
        // Off a corner: the corner is nearest.
        let s = r.surface(&Vec2::new(4.0, 4.5));
        assert!(close(s.distance, 5.0));
        assert_eq!(s.point, Vec2::new(1.0, 0.5));
        // Facing a side.
        let s = r.surface(&Vec2::new(0.3, -2.5));
        assert!(close(s.distance, 2.0));
        assert_eq!(s.normal, Vec2::new(0.0, -1.0));
        // Inside, nearer the top face.
        let s = r.surface(&Vec2::new(0.2, 0.4));
        assert!(close(s.distance, -0.1));
        assert_eq!(s.normal, Vec2::new(0.0, 1.0));
        // The same box turned 90°: its long side now runs along y.
        let r =
            Obstacle::Rect { center: Vec2::new(5.0, 0.0), half_extents: Vec2::new(1.0, 0.5), yaw: FRAC_PI_2 };
        let s = r.surface(&Vec2::new(7.0, 0.0));
        assert!(close(s.distance, 1.5));
        assert!((s.point - Vec2::new(5.5, 0.0)).norm() < 1e-12);
        assert!((s.normal - Vec2::new(1.0, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn border_is_solid_outside() {
        let b = Obstacle::Border { min: Vec2::new(-5.0, -5.0), max: Vec2::new(5.0, 5.0) };
        let s = b.surface(&Vec2::new(4.0, 1.0));
        assert!(close(s.distance, 1.0));
        assert_eq!(s.point, Vec2::new(5.0, 1.0));
        assert_eq!(s.normal, Vec2::new(-1.0, 0.0));
        let s = b.surface(&Vec2::new(1.0, -5.5));
        assert!(close(s.distance, -0.5));
        assert_eq!(s.normal, Vec2::new(0.0, 1.0));
    }

    #[test]
    fn nearest_of_several() {
        let obs = Obstacles::new(vec![
            Obstacle::Circle { center: Vec2::new(3.0, 0.0), radius: 0.5 },
            Obstacle::Circle { center: Vec2::new(0.0, 2.0), radius: 0.5 },
        ]);
        let s = obs.nearest(&Vec2::zeros()).unwrap();
        assert!(close(s.distance, 1.5));
        assert_eq!(s.point, Vec2::new(0.0, 1.5));
        assert!(Obstacles::none().nearest(&Vec2::zeros()).is_none());
    }
}
