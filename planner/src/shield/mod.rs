//! The safety layer: a filter on the planned velocity that keeps every robot off every
//! other robot and every obstacle, whatever the method upstream asked for.
//!
//! It is a discrete-time control barrier function for the first-order robots the planner
//! commands (`p ← p + v·Δt`). For a neighbour at centre distance d along the unit vector
//! n (from the neighbour to the robot), with the gap g = d − D to the kept distance
//! D = 2r + margin, each robot keeps
//!
//! ```text
//! n · v ≥ −γ g / (2 Δt)
//! ```
//!
//! Both robots of a pair keep their half, so after one tick n·(p_i − p_j)' ≥ d − γ g, and
//! since the distance is at least its projection on n, the new gap is at least (1 − γ) g:
//! never negative once it was not, whatever the two robots' velocities were before and
//! whichever way they slide along each other. A robot that holds still (arrived, or
//! planned by something else that stops) meets its half trivially. Obstacles are convex
//! or walls, so the tangent plane at the nearest surface point has the whole obstacle
//! behind it; for them the robot keeps the whole `n · v ≥ −γ g / Δt` alone.
//!
//! The velocity flown is the one nearest the planned velocity that keeps every such
//! half-plane and the top speed ([`lp::solve`]). v = 0 always keeps them, so the program is
//! feasible whenever the fleet starts clear; if a robot finds itself inside a margin
//! (a start too close, a pose that jumped) the obstacle planes stay hard and the robot
//! planes share the violation, which pushes the robots apart as fast as the speed allows.
//!
//! On real drones the guarantee holds for the setpoints; the margin covers the tracking
//! lag of the drones' own controllers.
//!
//! The per-tick path allocates nothing once its buffers have grown to the densest
//! neighbourhood seen (they start with room for [`PLANES`] constraints).

pub mod lp;

use crate::geometry::Vec2;
use crate::params::Params;
use crate::situation::Situation;
use lp::HalfPlane;

/// Constraints the buffers hold before they grow: more than can physically bind at once
/// (robots at least 2r apart within a gap of a few centimetres).
pub const PLANES: usize = 64;

/// The layer's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShieldOptions {
    /// The planner's tick Δt, s: the filter bounds the motion of one tick.
    pub step_s: f64,
    /// Distance kept between two robots beyond contact (2r), m.
    pub robot_margin_m: f64,
    /// Distance kept from an obstacle surface beyond contact (r), m.
    pub obstacle_margin_m: f64,
    /// γ ∈ (0, 1]: the share of the remaining gap one tick may close. Smaller slows
    /// robots earlier and more gently as they close in.
    pub closing_rate: f64,
    /// With a horizon τ, each neighbour also adds ORCA's reciprocal half-plane for τ
    /// (see [`orca_plane`]): robots then give way before they are close, as ORCA's do,
    /// not only at the barrier. These planes give way first when not all can hold.
    pub horizon_s: Option<f64>,
}

impl Default for ShieldOptions {
    /// The paper's 10 Hz tick, 2 cm of margin both ways, and at most half the gap a tick.
    fn default() -> Self {
        ShieldOptions {
            step_s: 0.1,
            robot_margin_m: 0.02,
            obstacle_margin_m: 0.02,
            closing_rate: 0.5,
            horizon_s: None,
        }
    }
}

/// A setting out of its range.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("safety layer: {what} must be {range}, is {value}")]
pub struct ShieldError {
    /// The setting.
    pub what: &'static str,
    /// Its range.
    pub range: &'static str,
    /// The value given.
    pub value: f64,
}

impl ShieldOptions {
    /// The same settings, for a planner that ticks every `step_s`.
    pub fn with_step(self, step_s: f64) -> Self {
        ShieldOptions { step_s, ..self }
    }

    fn check(&self) -> Result<(), ShieldError> {
        let within = |what, value: f64, lo: f64, hi: f64, lo_open: bool, range| {
            let above = if lo_open { value > lo } else { value >= lo };
            if value.is_finite() && above && value <= hi {
                Ok(())
            } else {
                Err(ShieldError { what, range, value })
            }
        };
        within("step_s", self.step_s, 0.0, 10.0, true, "in (0, 10] s")?;
        within("robot_margin_m", self.robot_margin_m, 0.0, 1.0, false, "in [0, 1] m")?;
        within("obstacle_margin_m", self.obstacle_margin_m, 0.0, 1.0, false, "in [0, 1] m")?;
        within("closing_rate", self.closing_rate, 0.0, 1.0, true, "in (0, 1]")?;
        if let Some(h) = self.horizon_s {
            within("horizon_s", h, 0.0, 60.0, true, "in (0, 60] s")?;
        }
        Ok(())
    }
}

/// The filter, with its reused buffers.
#[derive(Clone, Debug)]
pub struct Shield {
    options: ShieldOptions,
    planes: Vec<HalfPlane>,
    scratch: Vec<HalfPlane>,
    /// Whether the last call changed the planned velocity.
    acted: bool,
}

impl Shield {
    /// A filter with these settings.
    pub fn new(options: ShieldOptions) -> Result<Self, ShieldError> {
        options.check()?;
        Ok(Shield {
            options,
            planes: Vec::with_capacity(PLANES),
            scratch: Vec::with_capacity(PLANES),
            acted: false,
        })
    }

    /// Its settings.
    pub fn options(&self) -> ShieldOptions {
        self.options
    }

    /// Whether the last [`Shield::filter`] had to change the planned velocity.
    pub fn acted(&self) -> bool {
        self.acted
    }

    /// The velocity nearest `planned` that keeps `s.me` clear of every neighbour in
    /// `s.others` and every obstacle for the next tick, at most `params.speed`.
    pub fn filter(&mut self, params: &Params, s: &Situation<'_>, planned: Vec2) -> Vec2 {
        let o = self.options;
        let planned = if planned.x.is_finite() && planned.y.is_finite() { planned } else { Vec2::zeros() };
        let speed = params.speed;
        let p = s.me.position;
        self.planes.clear();
        // A plane binds once −γ g / (k Δt) > −speed: only gaps below k Δt speed / γ matter.
        let reach = |share: f64| share * o.step_s * speed / o.closing_rate;
        let keep_obstacle = params.safety_radius + o.obstacle_margin_m;
        let planes = &mut self.planes;
        s.obstacles.supporting(&p, keep_obstacle + reach(1.0), |normal, distance| {
            let gap = distance - keep_obstacle;
            planes.push(HalfPlane::at_least(normal, -o.closing_rate * gap / o.step_s));
        });
        let obstacle_planes = planes.len();
        let keep_robot = 2.0 * params.safety_radius + o.robot_margin_m;
        for other in s.others {
            let d = p - other.position;
            let distance = d.norm();
            let gap = distance - keep_robot;
            // A neighbour at the very same point gives no direction to leave by; the next
            // tick, after the others have moved, will.
            if distance > 0.0 && gap < reach(2.0) {
                planes.push(HalfPlane::at_least(d / distance, -o.closing_rate * gap / (2.0 * o.step_s)));
            }
        }
        let barriers = self.planes.len();
        if let Some(horizon) = o.horizon_s {
            for other in s.others {
                if let Some(plane) = orca_plane(&s.me, other, keep_robot, horizon, speed) {
                    self.planes.push(plane);
                }
            }
        }
        // A plan that keeps every plane comes back unchanged from the program's first pass.
        let v = lp::solve(&self.planes, barriers, speed, planned, &mut self.scratch);
        let v = if self.planes[..barriers].iter().all(|h| h.violation(&v) <= 1e-9) {
            v
        } else {
            // Inside a margin already: the robot barriers give way too, obstacles never.
            lp::solve(&self.planes[..barriers], obstacle_planes, speed, planned, &mut self.scratch)
        };
        self.acted = v != planned;
        v
    }
}

/// ORCA's half-plane for `me` against `other` (van den Berg et al. 2011, eq. 7): of the
/// velocities that would bring the two within `keep` m of each other within `horizon` s
/// (the truncated cone of the velocity obstacle), the smallest change u of the relative
/// velocity that leaves the cone, half of it taken by `me`: `(v − (v_me + u/2)) · n ≥ 0`,
/// n the cone's outward normal there. `None` for neighbours too far to matter within the
/// horizon and for overlapping ones (the barrier handles those).
pub fn orca_plane(
    me: &crate::situation::RobotState,
    other: &crate::situation::RobotState,
    keep: f64,
    horizon: f64,
    speed: f64,
) -> Option<HalfPlane> {
    let x = other.position - me.position;
    let dist2 = x.norm_squared();
    let relative = me.velocity - other.velocity;
    if dist2 <= keep * keep || dist2.sqrt() - keep > 2.0 * speed * horizon {
        return None;
    }
    // From the cut-off disc's centre x/τ to the relative velocity.
    let w = relative - x / horizon;
    let wx = w.dot(&x);
    let (u, normal) = if wx < 0.0 && wx * wx > keep * keep * w.norm_squared() {
        // Nearest the disc of radius keep/τ: out along w.
        let wn = w.norm();
        let n = if wn > 0.0 { w / wn } else { -x / dist2.sqrt() };
        (n * (keep / horizon - wn), n)
    } else {
        // Nearest a leg, a tangent from the origin to the disc of radius keep about x:
        // x turned by ±α with sin α = keep/|x|.
        let leg = (dist2 - keep * keep).sqrt();
        let left = x.x * relative.y - x.y * relative.x > 0.0;
        let (dir, n) = if left {
            let d = Vec2::new(x.x * leg - x.y * keep, x.x * keep + x.y * leg) / dist2;
            (d, Vec2::new(-d.y, d.x))
        } else {
            let d = Vec2::new(x.x * leg + x.y * keep, -x.x * keep + x.y * leg) / dist2;
            (d, Vec2::new(d.y, -d.x))
        };
        (dir * relative.dot(&dir) - relative, n)
    };
    let point = me.velocity + u * 0.5;
    Some(HalfPlane::at_least(normal, normal.dot(&point)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Obstacle, Obstacles};
    use crate::situation::RobotState;

    fn situation<'a>(me: RobotState, obstacles: &'a Obstacles, others: &'a [RobotState]) -> Situation<'a> {
        Situation { robot: 0, me, goal: Vec2::new(10.0, 0.0), obstacles, others }
    }

    #[test]
    fn settings_out_of_range_are_refused_by_name() {
        let e = Shield::new(ShieldOptions { closing_rate: 0.0, ..ShieldOptions::default() }).unwrap_err();
        assert_eq!(e.to_string(), "safety layer: closing_rate must be in (0, 1], is 0");
        assert!(Shield::new(ShieldOptions { step_s: f64::NAN, ..ShieldOptions::default() }).is_err());
        assert!(Shield::new(ShieldOptions { robot_margin_m: -0.1, ..ShieldOptions::default() }).is_err());
        assert!(Shield::new(ShieldOptions::default().with_step(0.05)).is_ok());
    }

    #[test]
    fn far_from_everything_the_plan_passes_unchanged() {
        let params = Params::default();
        let mut shield = Shield::new(ShieldOptions::default()).unwrap();
        let others = [RobotState::at_rest(Vec2::new(3.0, 0.0), 0.0)];
        let obstacles = Obstacles::new(vec![Obstacle::Circle { center: Vec2::new(0.0, 2.0), radius: 0.5 }]);
        let planned = Vec2::new(0.5, 0.0);
        let v = shield.filter(
            &params,
            &situation(RobotState::at_rest(Vec2::zeros(), 0.0), &obstacles, &others),
            planned,
        );
        assert_eq!(v, planned);
        assert!(!shield.acted());
    }

    #[test]
    fn a_head_on_pair_closes_at_most_the_allowed_share_of_its_gap() {
        let params = Params::default();
        let o = ShieldOptions::default();
        let mut shield = Shield::new(o).unwrap();
        // Centres 0.32 m apart: gap 0.32 − 0.22 = 0.1 m. Each may close γ g / 2 = 0.025 m,
        // i.e. approach at 0.25 m/s, and keeps its sideways wish.
        let other = [RobotState::at_rest(Vec2::new(0.32, 0.0), 0.0)];
        let none = Obstacles::none();
        let s = situation(RobotState::at_rest(Vec2::zeros(), 0.0), &none, &other);
        let v = shield.filter(&params, &s, Vec2::new(0.5, 0.1));
        assert!((v.x - 0.25).abs() < 1e-9 && (v.y - 0.1).abs() < 1e-9, "{v:?}");
        assert!(shield.acted());
    }

    #[test]
    fn walls_of_a_corner_both_hold() {
        let params = Params::default();
        let mut shield = Shield::new(ShieldOptions::default()).unwrap();
        let border =
            Obstacles::new(vec![Obstacle::Border { min: Vec2::new(-5.0, -5.0), max: Vec2::new(5.0, 5.0) }]);
        // 0.17 m from both walls of the corner (4.83, 4.83): gap 0.05 m each, so at most
        // γ g / Δt = 0.25 m/s towards each wall.
        let s = situation(RobotState::at_rest(Vec2::new(4.83, 4.83), 0.0), &border, &[]);
        let v = shield.filter(&params, &s, Vec2::new(0.35, 0.35));
        assert!(v.x <= 0.25 + 1e-9 && v.y <= 0.25 + 1e-9, "{v:?}");
    }

    #[test]
    fn a_robot_inside_the_margin_is_pushed_out() {
        let params = Params::default();
        let mut shield = Shield::new(ShieldOptions::default()).unwrap();
        let other = [RobotState::at_rest(Vec2::new(0.2, 0.0), 0.0)];
        let none = Obstacles::none();
        let s = situation(RobotState::at_rest(Vec2::zeros(), 0.0), &none, &other);
        let v = shield.filter(&params, &s, Vec2::new(0.5, 0.0));
        assert!(v.x < 0.0, "{v:?}");
        // Non-finite plans become a stop before the filter.
        let lone = situation(RobotState::at_rest(Vec2::zeros(), 0.0), &none, &[]);
        assert_eq!(shield.filter(&params, &lone, Vec2::new(f64::NAN, 0.0)), Vec2::zeros());
    }
}
