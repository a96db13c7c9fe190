//! The geofence: the arena shrunk by `[safety] geofence_margin` on every side, from the floor
//! up to the ceiling less the margin.
//!
//! One type so that the rule has one owner: the safety filter lands a drone outside it,
//! `rpf check` and the operator's commands refuse a start, goal or height outside it, the
//! planner's border is drawn in from it, and the summary's plot and the live view draw it.
//! Before it, each wrote out the margin arithmetic on its own, and a change to the rule had
//! six places to be made in.
//!
//! Every edge is inside (a goal on the fence itself is accepted, a drone on it flies on);
//! below, the fence is open (the floor is no fence: a landing drone is not landed for it);
//! a non-finite coordinate is outside.

use rpf_planner::Vec2;

use crate::fleet::{Arena, Fleet};
/// A point in the arena, m (the station's `Vec3`).
type Vec3 = nalgebra::Vector3<f64>;

/// The geofence of one arena and margin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geofence {
    /// Lower corner, m; z is −∞ (open below).
    min: Vec3,
    /// Upper corner, m; z is the top.
    max: Vec3,
    /// How far inside the arena's bounds it lies, m.
    margin_m: f64,
}

impl Geofence {
    /// The fence of `arena` shrunk by `margin_m` on every side and below its ceiling.
    pub fn new(arena: &Arena, margin_m: f64) -> Self {
        let m = margin_m;
        Geofence {
            min: Vec3::new(arena.min.x + m, arena.min.y + m, f64::NEG_INFINITY),
            max: Vec3::new(arena.max.x - m, arena.max.y - m, arena.ceiling - m),
            margin_m,
        }
    }

    /// The fence of `fleet`: its arena and `[safety] geofence_margin`.
    pub fn of(fleet: &Fleet) -> Self {
        Self::new(&fleet.arena, fleet.safety.geofence_margin)
    }

    /// Lower-left corner on the floor, m.
    pub fn min(&self) -> Vec2 {
        self.min.xy()
    }

    /// Upper-right corner on the floor, m.
    pub fn max(&self) -> Vec2 {
        self.max.xy()
    }

    /// Its top, m: the arena's ceiling less the margin.
    pub fn top_m(&self) -> f64 {
        self.max.z
    }

    /// How far inside the arena's bounds (and below its ceiling) it lies, m.
    pub fn margin_m(&self) -> f64 {
        self.margin_m
    }

    /// Whether `p` lies inside, edges included, at any height up to the top.
    pub fn contains(&self, p: &Vec3) -> bool {
        (0..3).all(|i| p[i] >= self.min[i] && p[i] <= self.max[i])
    }

    /// Whether `p` on the floor plan lies inside, edges included (at any height).
    pub fn contains_xy(&self, p: Vec2) -> bool {
        p.x >= self.min.x && p.x <= self.max.x && p.y >= self.min.y && p.y <= self.max.y
    }

    /// `p` moved into the fence, each coordinate clamped to its bounds.
    ///
    /// # Panics
    /// If a coordinate of `p` is NaN (as [`f64::clamp`] does); a fleet's fence always has
    /// its lower bounds below its upper ones.
    pub fn clamp(&self, p: Vec3) -> Vec3 {
        Vec3::from_fn(|i, _| p[i].clamp(self.min[i], self.max[i]))
    }

    /// How far in from the arena's bounds a border obstacle must lie so that a body of
    /// radius `radius_m`, kept `radius_m` from it, stays inside the fence: the margin less
    /// the radius, never outward past the bounds (0 when the radius is larger).
    pub fn border_inset_m(&self, radius_m: f64) -> f64 {
        (self.margin_m - radius_m).max(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Arena [-2, 2] × [-1, 3], ceiling 2.5 m, margin 0.25 m.
    fn fence() -> Geofence {
        let arena = Arena {
            min: Vec2::new(-2.0, -1.0),
            max: Vec2::new(2.0, 3.0),
            ceiling: 2.5,
            flight_altitude: 1.0,
            border_is_obstacle: false,
            obstacles: Vec::new(),
        };
        Geofence::new(&arena, 0.25)
    }

    #[test]
    fn it_is_the_arena_shrunk_by_the_margin_up_to_the_ceiling_less_the_margin() {
        let f = fence();
        assert_eq!(f.min(), Vec2::new(-1.75, -0.75));
        assert_eq!(f.max(), Vec2::new(1.75, 2.75));
        assert_eq!(f.top_m(), 2.25);
        assert_eq!(f.margin_m(), 0.25);
    }

    #[test]
    fn its_edges_are_inside_and_a_step_past_any_is_outside() {
        let f = fence();
        for p in [Vec2::new(-1.75, -0.75), Vec2::new(1.75, 2.75), Vec2::new(-1.75, 2.75), Vec2::new(0.0, 1.0)]
        {
            assert!(f.contains_xy(p), "{p:?}");
            assert!(f.contains(&Vec3::new(p.x, p.y, 2.25)), "{p:?} at the top");
        }
        let e = 1e-9;
        for p in [
            Vec2::new(-1.75 - e, 0.0),
            Vec2::new(1.75 + e, 0.0),
            Vec2::new(0.0, -0.75 - e),
            Vec2::new(0.0, 2.75 + e),
        ] {
            assert!(!f.contains_xy(p), "{p:?}");
            assert!(!f.contains(&Vec3::new(p.x, p.y, 1.0)), "{p:?}");
        }
        assert!(!f.contains(&Vec3::new(0.0, 1.0, 2.25 + e)), "above the top");
    }

    #[test]
    fn it_is_open_below_and_a_non_finite_point_is_outside() {
        let f = fence();
        assert!(f.contains(&Vec3::new(0.0, 1.0, -5.0)), "the floor is no fence");
        assert!(f.contains(&Vec3::new(0.0, 1.0, f64::NEG_INFINITY)));
        for p in
            [Vec3::new(f64::NAN, 1.0, 1.0), Vec3::new(0.0, 1.0, f64::NAN), Vec3::new(f64::INFINITY, 1.0, 1.0)]
        {
            assert!(!f.contains(&p), "{p:?}");
        }
        assert!(!f.contains_xy(Vec2::new(f64::NAN, 0.0)));
    }

    #[test]
    fn clamping_moves_each_coordinate_to_the_nearest_edge_and_keeps_inside_points() {
        let f = fence();
        assert_eq!(f.clamp(Vec3::new(5.0, -3.0, 4.0)), Vec3::new(1.75, -0.75, 2.25));
        assert_eq!(f.clamp(Vec3::new(0.5, 1.0, -1.0)), Vec3::new(0.5, 1.0, -1.0), "open below");
        let p = f.clamp(Vec3::new(-9.0, 9.0, 1.0));
        assert!(f.contains(&p), "{p:?}");
    }

    #[test]
    fn the_border_inset_is_the_margin_less_the_radius_and_never_outward() {
        let f = fence();
        assert_eq!(f.border_inset_m(0.1), 0.15);
        assert_eq!(f.border_inset_m(0.25), 0.0);
        assert_eq!(f.border_inset_m(0.4), 0.0, "never past the arena's bounds");
    }
}
