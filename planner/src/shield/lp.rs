//! The small linear program every velocity filter here solves: the velocity nearest a
//! preferred one inside a disc of the top speed and a set of half-planes, or, when the
//! half-planes leave nothing, the velocity that violates the worst of them least.
//!
//! This is the incremental randomised LP of Seidel as van den Berg et al. use it for ORCA
//! ("Reciprocal n-body collision avoidance", 2011, section 5.2), in two dimensions with the
//! speed disc as the extra constraint. Written for this crate from the paper's
//! description: a half-plane is a line with the feasible side on its left.
//!
//! Nothing here allocates except [`solve`]'s fallback, which reuses the scratch buffer its
//! caller owns.

use crate::geometry::Vec2;

/// Parallel lines and degenerate determinants below this are treated as exact.
const EPS: f64 = 1e-9;

/// A half-plane of velocities: those on the left of the directed line through `point`
/// along `direction` (unit), i.e. `det(direction, v − point) ≥ 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HalfPlane {
    /// A point on the boundary line, m/s.
    pub point: Vec2,
    /// The boundary's direction (unit); the feasible side is on its left.
    pub direction: Vec2,
}

impl HalfPlane {
    /// `{v : normal · v ≥ bound}` for a unit `normal`.
    pub fn at_least(normal: Vec2, bound: f64) -> Self {
        HalfPlane { point: normal * bound, direction: Vec2::new(normal.y, -normal.x) }
    }

    /// How far `v` lies on the wrong side, m/s (≤ 0 when `v` is feasible).
    pub fn violation(&self, v: &Vec2) -> f64 {
        det(&self.direction, &(self.point - v))
    }
}

fn det(a: &Vec2, b: &Vec2) -> f64 {
    a.x * b.y - a.y * b.x
}

/// What the program optimises.
#[derive(Clone, Copy, Debug)]
enum Goal {
    /// The velocity nearest this one.
    Nearest(Vec2),
    /// The velocity furthest along this unit direction.
    Furthest(Vec2),
}

/// The optimum on the boundary of `planes[i]` that keeps `planes[..i]` and the disc of
/// radius `speed`, or `None` if that segment is empty.
fn on_line(planes: &[HalfPlane], i: usize, speed: f64, goal: Goal) -> Option<Vec2> {
    let line = planes[i];
    // Points p + t d of the line inside the disc: t² + 2t (p·d) + |p|² ≤ speed².
    let along = line.point.dot(&line.direction);
    let disc = along * along + speed * speed - line.point.norm_squared();
    if disc < 0.0 {
        return None;
    }
    let root = disc.sqrt();
    let (mut lo, mut hi) = (-along - root, -along + root);
    for other in &planes[..i] {
        // det(d_j, p + t d − p_j) ≥ 0  ⇔  t · det(d_j, d) ≥ −det(d_j, p − p_j).
        let slope = det(&other.direction, &line.direction);
        let offset = det(&other.direction, &(line.point - other.point));
        if slope.abs() <= EPS {
            if offset < 0.0 {
                return None;
            }
            continue;
        }
        let t = -offset / slope;
        if slope > 0.0 {
            lo = lo.max(t);
        } else {
            hi = hi.min(t);
        }
        if lo > hi {
            return None;
        }
    }
    let t = match goal {
        Goal::Nearest(v) => line.direction.dot(&(v - line.point)).clamp(lo, hi),
        Goal::Furthest(d) => {
            if d.dot(&line.direction) > 0.0 {
                hi
            } else {
                lo
            }
        }
    };
    Some(line.point + line.direction * t)
}

/// Adds the planes one by one, moving the optimum onto a plane's line when it violates it.
/// Returns the optimum so far and the index of the first plane that could not be met.
fn incremental(planes: &[HalfPlane], speed: f64, goal: Goal) -> (Vec2, Option<usize>) {
    let mut v = match goal {
        Goal::Furthest(d) => d * speed,
        Goal::Nearest(v) if v.norm() > speed => v.normalize() * speed,
        Goal::Nearest(v) => v,
    };
    for (i, plane) in planes.iter().enumerate() {
        if plane.violation(&v) > 0.0 {
            match on_line(planes, i, speed, goal) {
                Some(next) => v = next,
                None => return (v, Some(i)),
            }
        }
    }
    (v, None)
}

/// The velocity nearest `preferred` within `|v| ≤ speed` and every plane.
///
/// The first `hard` planes are never traded off. When the rest cannot all be met, the
/// result meets the hard ones and minimises the largest violation of the others (the
/// third program of van den Berg et al.), using `scratch` for the projected planes.
pub fn solve(
    planes: &[HalfPlane],
    hard: usize,
    speed: f64,
    preferred: Vec2,
    scratch: &mut Vec<HalfPlane>,
) -> Vec2 {
    let (mut v, failed) = incremental(planes, speed, Goal::Nearest(preferred));
    let Some(first) = failed else { return v };
    let hard = hard.min(planes.len());
    let mut worst = 0.0f64;
    for i in first.max(hard)..planes.len() {
        let plane = planes[i];
        if plane.violation(&v) <= worst {
            continue;
        }
        // Keep the hard planes, and for every soft plane j before i the side of the
        // bisector where j is violated no more than i; then push as far into i as they allow.
        scratch.clear();
        scratch.extend_from_slice(&planes[..hard]);
        for other in &planes[hard..i] {
            let cross = det(&plane.direction, &other.direction);
            let point = if cross.abs() <= EPS {
                if plane.direction.dot(&other.direction) > 0.0 {
                    // Same direction: whichever is further in, meeting i meets it as well.
                    continue;
                }
                (plane.point + other.point) * 0.5
            } else {
                plane.point + plane.direction * (det(&other.direction, &(plane.point - other.point)) / cross)
            };
            let direction = (other.direction - plane.direction).normalize();
            scratch.push(HalfPlane { point, direction });
        }
        let inward = Vec2::new(-plane.direction.y, plane.direction.x);
        let (next, failed) = incremental(scratch, speed, Goal::Furthest(inward));
        // Only rounding can fail here (the previous optimum met every projected plane).
        if failed.is_none() {
            v = next;
        }
        worst = plane.violation(&v);
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &Vec2, b: &Vec2) -> bool {
        (a - b).norm() < 1e-9
    }

    #[test]
    fn without_planes_the_preferred_velocity_clipped_to_the_disc() {
        let mut s = Vec::new();
        assert!(close(&solve(&[], 0, 1.0, Vec2::new(0.3, 0.4), &mut s), &Vec2::new(0.3, 0.4)));
        assert!(close(&solve(&[], 0, 1.0, Vec2::new(3.0, 4.0), &mut s), &Vec2::new(0.6, 0.8)));
    }

    #[test]
    fn a_violated_plane_projects_onto_its_line() {
        // v.x ≤ 0.25, i.e. (−1, 0)·v ≥ −0.25; preferred (1, 0.5): the nearest point (0.25, 0.5).
        let p = [HalfPlane::at_least(Vec2::new(-1.0, 0.0), -0.25)];
        let v = solve(&p, 0, 2.0, Vec2::new(1.0, 0.5), &mut Vec::new());
        assert!(close(&v, &Vec2::new(0.25, 0.5)), "{v:?}");
        assert!(p[0].violation(&v).abs() < 1e-12);
    }

    #[test]
    fn two_planes_meet_at_their_corner_and_the_disc_bounds_the_line() {
        // x ≤ 0 and y ≤ 0, preferred (1, 1): the corner (0, 0).
        let p =
            [HalfPlane::at_least(Vec2::new(-1.0, 0.0), 0.0), HalfPlane::at_least(Vec2::new(0.0, -1.0), 0.0)];
        assert!(close(&solve(&p, 0, 1.0, Vec2::new(1.0, 1.0), &mut Vec::new()), &Vec2::zeros()));
        // x ≥ 0.6 with preferred (0, 5) and speed 1: on the line, at the disc: (0.6, 0.8).
        let p = [HalfPlane::at_least(Vec2::x(), 0.6)];
        assert!(close(&solve(&p, 0, 1.0, Vec2::new(0.0, 5.0), &mut Vec::new()), &Vec2::new(0.6, 0.8)));
    }

    #[test]
    fn infeasible_planes_share_the_violation() {
        // x ≥ 0.5 and x ≤ −0.5 cannot both hold: the least worst violation is x = 0.
        let p = [HalfPlane::at_least(Vec2::x(), 0.5), HalfPlane::at_least(-Vec2::x(), 0.5)];
        let v = solve(&p, 0, 1.0, Vec2::new(0.2, 0.0), &mut Vec::new());
        assert!(v.x.abs() < 1e-9, "{v:?}");
        assert!((p[0].violation(&v) - 0.5).abs() < 1e-9 && (p[1].violation(&v) - 0.5).abs() < 1e-9);
    }

    #[test]
    fn a_hard_plane_is_kept_when_the_soft_ones_give() {
        // Hard: x ≥ 0.5. Soft: x ≤ −0.5. The hard one wins outright.
        let p = [HalfPlane::at_least(Vec2::x(), 0.5), HalfPlane::at_least(-Vec2::x(), 0.5)];
        let v = solve(&p, 1, 1.0, Vec2::zeros(), &mut Vec::new());
        assert!(p[0].violation(&v) <= 1e-9, "{v:?}");
    }

    #[test]
    fn a_plane_beyond_the_disc_is_infeasible_and_met_as_nearly_as_the_disc_allows() {
        // x ≥ 2 with speed 1: the best is x = 1.
        let p = [HalfPlane::at_least(Vec2::x(), 2.0)];
        let v = solve(&p, 0, 1.0, Vec2::new(0.0, 1.0), &mut Vec::new());
        assert!(close(&v, &Vec2::new(1.0, 0.0)), "{v:?}");
    }

    proptest::proptest! {
        /// Whenever v = 0 meets every plane (the filters' invariant), the result meets every
        /// plane, stays in the disc, and is no further from the preferred velocity than 0 is.
        #[test]
        fn feasible_programs_are_solved(
            planes in proptest::collection::vec((0.0..std::f64::consts::TAU, -1.0f64..0.0), 0..12),
            px in -2.0f64..2.0, py in -2.0f64..2.0,
        ) {
            let planes: Vec<_> = planes
                .iter()
                .map(|(a, b)| HalfPlane::at_least(Vec2::new(a.cos(), a.sin()), *b))
                .collect();
            let preferred = Vec2::new(px, py);
            let v = solve(&planes, 0, 1.0, preferred, &mut Vec::new());
            proptest::prop_assert!(v.norm() <= 1.0 + 1e-9);
            for p in &planes {
                proptest::prop_assert!(p.violation(&v) <= 1e-9, "{:?} violates {:?}", v, p);
            }
            proptest::prop_assert!((v - preferred).norm() <= preferred.norm() + 1e-9);
        }
    }
}
