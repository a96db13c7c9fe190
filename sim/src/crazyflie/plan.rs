//! The high-level commander's plans: smooth point-to-point trajectories computed on board,
//! so a high-level flight needs no setpoint stream (and never trips the setpoint watchdog).
//!
//! The firmware plans take-off, land and go-to as 7th-order polynomials with zero velocity,
//! acceleration and jerk at both ends; so do we, with the normalised profile
//! s(τ) = 35τ⁴ − 84τ⁵ + 70τ⁶ − 20τ⁷. A "linear" go-to moves at constant speed.

use nalgebra::Vector3;

/// A point-to-point plan started at `start_s` (seconds since boot).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plan {
    from: Vector3<f64>,
    to: Vector3<f64>,
    from_yaw: f64,
    to_yaw: f64,
    start_s: f64,
    duration_s: f64,
    linear: bool,
}

/// Where a plan puts the reference at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reference {
    /// Position, m.
    pub position: Vector3<f64>,
    /// Velocity, m/s.
    pub velocity: Vector3<f64>,
    /// Yaw, rad.
    pub yaw: f64,
}

impl Plan {
    /// A plan from `from` to `to` over `duration_s` (a non-positive or non-finite duration
    /// jumps straight to the end).
    pub fn new(
        from: Vector3<f64>,
        from_yaw: f64,
        to: Vector3<f64>,
        to_yaw: f64,
        start_s: f64,
        duration_s: f64,
        linear: bool,
    ) -> Self {
        let duration_s = if duration_s.is_finite() { duration_s.max(0.0) } else { 0.0 };
        let to_yaw = from_yaw + super::dynamics::wrap(to_yaw - from_yaw);
        Self { from, to, from_yaw, to_yaw, start_s, duration_s, linear }
    }

    /// The end point.
    pub fn target(&self) -> Vector3<f64> {
        self.to
    }

    /// Whether the plan is over at `now_s`.
    pub fn finished(&self, now_s: f64) -> bool {
        now_s >= self.start_s + self.duration_s
    }

    /// The reference at `now_s`.
    pub fn at(&self, now_s: f64) -> Reference {
        let (s, ds) = if self.duration_s <= 0.0 {
            (1.0, 0.0)
        } else {
            let tau = ((now_s - self.start_s) / self.duration_s).clamp(0.0, 1.0);
            let (s, ds_dtau) = if self.linear {
                (tau, if tau < 1.0 { 1.0 } else { 0.0 })
            } else {
                let t4 = tau.powi(4);
                let s = t4 * (35.0 - 84.0 * tau + 70.0 * tau * tau - 20.0 * tau.powi(3));
                let ds = 140.0 * tau.powi(3) * (1.0 - tau).powi(3);
                (s, ds)
            };
            (s, ds_dtau / self.duration_s)
        };
        let delta = self.to - self.from;
        Reference {
            position: self.from + delta * s,
            velocity: delta * ds,
            yaw: self.from_yaw + (self.to_yaw - self.from_yaw) * s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_smooth_plan_starts_and_ends_at_rest() {
        let plan = Plan::new(Vector3::zeros(), 0.0, Vector3::new(0.0, 0.0, 1.0), 0.0, 10.0, 2.0, false);
        assert_eq!(plan.at(9.0).position, Vector3::zeros());
        assert_eq!(plan.at(10.0).velocity, Vector3::zeros());
        assert!((plan.at(11.0).position.z - 0.5).abs() < 1e-12, "symmetric profile");
        // Peak speed of the 7th-order profile: 35/16 of the mean speed.
        assert!((plan.at(11.0).velocity.z - 35.0 / 32.0).abs() < 1e-12);
        assert_eq!(plan.at(12.0).position.z, 1.0);
        assert_eq!(plan.at(12.0).velocity.z, 0.0);
        assert!(plan.finished(12.0) && !plan.finished(11.9));
    }

    #[test]
    fn a_linear_plan_moves_at_constant_speed() {
        let plan = Plan::new(Vector3::zeros(), 0.0, Vector3::new(2.0, 0.0, 0.0), 0.0, 0.0, 4.0, true);
        assert!((plan.at(1.0).position.x - 0.5).abs() < 1e-12);
        assert_eq!(plan.at(1.0).velocity.x, 0.5);
    }

    #[test]
    fn yaw_takes_the_short_way_round() {
        let plan = Plan::new(Vector3::zeros(), 3.0, Vector3::zeros(), -3.0, 0.0, 1.0, false);
        assert!(plan.at(1.0).yaw > 3.0, "{}", plan.at(1.0).yaw);
    }

    #[test]
    fn zero_duration_jumps_to_the_end() {
        let plan = Plan::new(Vector3::zeros(), 0.0, Vector3::new(1.0, 0.0, 0.0), 0.0, 0.0, f64::NAN, false);
        assert_eq!(plan.at(0.0).position.x, 1.0);
    }
}
