//! How the simulated Crazyflie's body answers a reference: a position loop feeding a fast
//! velocity loop, with the limits of the firmware's PID position controller.
//!
//! The firmware (`position_controller_pid.c`) turns a position error into a velocity
//! command with gain 2 /s, clamps it to 1 m/s per axis (`xyVelMax`, `zVelMax`), and a
//! velocity loop turns that into attitude limited to 20° of tilt (`rpLimit`), i.e. a
//! horizontal acceleration of g·tan 20° ≈ 3.6 m/s². We keep those numbers and model the
//! inner loops as a first-order velocity response (time constant 0.1 s) with a vertical
//! acceleration limit of 5 m/s². A step in position is therefore followed with a 0.5 s time
//! constant until the 1 m/s limit binds: 1 m sideways takes about 2.5 s to settle within
//! 5 cm. These are a credible Crazyflie 2.1 with default gains, not a system
//! identification.

use nalgebra::Vector3;

/// Gravity, m/s².
pub const G: f64 = 9.81;
/// Position-loop gain, 1/s (firmware `pidX/Y/Z.kp` = 2): the 0.5 s time constant.
pub const POSITION_GAIN: f64 = 2.0;
/// Horizontal speed limit per axis, m/s (firmware `xyVelMax`).
pub const MAX_SPEED_XY: f64 = 1.0;
/// Vertical speed limit, m/s (firmware `zVelMax`).
pub const MAX_SPEED_Z: f64 = 1.0;
/// Time constant of the velocity response, s.
pub const VELOCITY_TIME_CONSTANT: f64 = 0.1;
/// Horizontal acceleration limit, m/s²: g·tan(20°), the firmware's default tilt limit.
pub const MAX_ACCEL_XY: f64 = 3.57;
/// Vertical acceleration limit, m/s².
pub const MAX_ACCEL_Z: f64 = 5.0;
/// Decay time of horizontal velocity with the attitude held level (air drag), s.
pub const DRAG_TIME_CONSTANT: f64 = 2.0;
/// Yaw-rate limit, rad/s.
pub const MAX_YAW_RATE: f64 = 3.5;
/// Integration step, s (the firmware's position loop runs at 100 Hz; we sub-step finer).
pub const STEP: f64 = 0.002;

/// What drives the body during one integration step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Drive {
    /// Motors off: free fall to the floor.
    MotorsOff,
    /// Track a position (estimate frame) with a velocity feed-forward.
    Position {
        /// Reference position, m.
        position: Vector3<f64>,
        /// Feed-forward velocity, m/s.
        velocity: Vector3<f64>,
        /// Reference yaw, rad.
        yaw: f64,
    },
    /// Track a world-frame velocity; `z` holds a height instead when given.
    Velocity {
        /// Commanded velocity, m/s.
        velocity: Vector3<f64>,
        /// Height to hold instead of following `velocity.z`, m.
        hold_z: Option<f64>,
        /// Yaw rate, rad/s.
        yaw_rate: f64,
    },
    /// Level attitude, hold a height: the firmware's watchdog level-out.
    LevelOut {
        /// Height to hold, m.
        hold_z: f64,
    },
}

/// The body: true position, velocity and yaw.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Body {
    /// Position, m (z = 0 is the floor).
    pub position: Vector3<f64>,
    /// Velocity, m/s.
    pub velocity: Vector3<f64>,
    /// Yaw, rad.
    pub yaw: f64,
}

impl Body {
    /// At rest at `position`.
    pub fn at_rest(position: Vector3<f64>, yaw: f64) -> Self {
        Self { position, velocity: Vector3::zeros(), yaw }
    }

    /// Whether the body rests on the floor.
    pub fn on_floor(&self) -> bool {
        self.position.z <= 1e-3 && self.velocity.z.abs() < 1e-3
    }

    /// Advances one [`STEP`]. `estimate_offset` is estimate − truth: the controller acts
    /// on the estimate, so a biased estimate moves the body off its reference.
    pub fn step(&mut self, drive: &Drive, estimate_offset: Vector3<f64>) {
        let estimate = self.position + estimate_offset;
        let (desired_velocity, yaw_rate) = match *drive {
            Drive::MotorsOff => {
                self.velocity.z -= G * STEP;
                self.integrate();
                return;
            }
            Drive::Position { position, velocity, yaw } => {
                let v = velocity + (position - estimate) * POSITION_GAIN;
                (v, (wrap(yaw - self.yaw) / VELOCITY_TIME_CONSTANT).clamp(-MAX_YAW_RATE, MAX_YAW_RATE))
            }
            Drive::Velocity { velocity, hold_z, yaw_rate } => {
                let mut v = velocity;
                if let Some(z) = hold_z {
                    v.z = (z - estimate.z) * POSITION_GAIN;
                }
                (v, yaw_rate.clamp(-MAX_YAW_RATE, MAX_YAW_RATE))
            }
            Drive::LevelOut { hold_z } => {
                // No tilt: horizontal velocity only decays with drag.
                let mut a = -self.velocity / DRAG_TIME_CONSTANT;
                let vz = ((hold_z - estimate.z) * POSITION_GAIN).clamp(-MAX_SPEED_Z, MAX_SPEED_Z);
                a.z = ((vz - self.velocity.z) / VELOCITY_TIME_CONSTANT).clamp(-MAX_ACCEL_Z, MAX_ACCEL_Z);
                self.velocity += a * STEP;
                self.integrate();
                return;
            }
        };
        let target = Vector3::new(
            desired_velocity.x.clamp(-MAX_SPEED_XY, MAX_SPEED_XY),
            desired_velocity.y.clamp(-MAX_SPEED_XY, MAX_SPEED_XY),
            desired_velocity.z.clamp(-MAX_SPEED_Z, MAX_SPEED_Z),
        );
        let mut a = (target - self.velocity) / VELOCITY_TIME_CONSTANT;
        let horizontal = a.xy().norm();
        if horizontal > MAX_ACCEL_XY {
            let scale = MAX_ACCEL_XY / horizontal;
            a.x *= scale;
            a.y *= scale;
        }
        a.z = a.z.clamp(-MAX_ACCEL_Z, MAX_ACCEL_Z);
        self.velocity += a * STEP;
        self.yaw = wrap(self.yaw + yaw_rate * STEP);
        self.integrate();
    }

    fn integrate(&mut self) {
        self.position += self.velocity * STEP;
        if self.position.z <= 0.0 {
            // The floor stops the fall and friction holds the drone.
            self.position.z = 0.0;
            if self.velocity.z <= 0.0 {
                self.velocity = Vector3::zeros();
            }
        }
    }
}

/// An angle in (−π, π].
pub fn wrap(angle: f64) -> f64 {
    let a = angle.rem_euclid(std::f64::consts::TAU);
    if a > std::f64::consts::PI { a - std::f64::consts::TAU } else { a }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hold(position: Vector3<f64>) -> Drive {
        Drive::Position { position, velocity: Vector3::zeros(), yaw: 0.0 }
    }

    fn run(body: &mut Body, drive: Drive, seconds: f64) -> f64 {
        let mut top_speed: f64 = 0.0;
        for _ in 0..(seconds / STEP).round() as usize {
            body.step(&drive, Vector3::zeros());
            top_speed = top_speed.max(body.velocity.x.abs());
        }
        top_speed
    }

    #[test]
    fn a_small_step_settles_with_the_position_time_constant() {
        let mut body = Body::at_rest(Vector3::new(0.0, 0.0, 1.0), 0.0);
        // 0.2 m: the speed limit never binds (0.4 m/s peak command).
        run(&mut body, hold(Vector3::new(0.2, 0.0, 1.0)), 0.6);
        let done = body.position.x / 0.2;
        // A first-order 0.5 s loop behind a 0.1 s lag reaches about half way in 0.6 s.
        assert!((0.45..0.75).contains(&done), "fraction done {done}");
        run(&mut body, hold(Vector3::new(0.2, 0.0, 1.0)), 3.0);
        assert!((body.position.x - 0.2).abs() < 1e-3);
    }

    #[test]
    fn a_long_step_is_speed_limited() {
        let mut body = Body::at_rest(Vector3::new(0.0, 0.0, 1.0), 0.0);
        let top = run(&mut body, hold(Vector3::new(3.0, 0.0, 1.0)), 1.5);
        assert!((top - MAX_SPEED_XY).abs() < 1e-6, "top speed {top}");
        assert!(body.position.x < 1.5, "{}", body.position.x);
        run(&mut body, hold(Vector3::new(3.0, 0.0, 1.0)), 4.0);
        assert!((body.position.x - 3.0).abs() < 0.05);
    }

    #[test]
    fn acceleration_is_limited_by_the_tilt_limit() {
        let mut body = Body::at_rest(Vector3::new(0.0, 0.0, 1.0), 0.0);
        body.step(&hold(Vector3::new(3.0, 0.0, 1.0)), Vector3::zeros());
        assert!((body.velocity.x - MAX_ACCEL_XY * STEP).abs() < 1e-9);
    }

    #[test]
    fn motors_off_falls_to_the_floor_and_stays() {
        let mut body = Body::at_rest(Vector3::new(0.0, 0.0, 1.0), 0.0);
        run(&mut body, Drive::MotorsOff, 0.4);
        assert!(body.position.z < 0.3 && body.position.z > 0.0, "{}", body.position.z);
        run(&mut body, Drive::MotorsOff, 0.3);
        assert!(body.on_floor());
    }

    #[test]
    fn level_out_holds_height_and_coasts() {
        let mut body = Body::at_rest(Vector3::new(0.0, 0.0, 1.0), 0.0);
        body.velocity.x = 0.5;
        run(&mut body, Drive::LevelOut { hold_z: 1.0 }, 1.0);
        assert!((body.position.z - 1.0).abs() < 1e-6);
        assert!(body.velocity.x > 0.25 && body.velocity.x < 0.5, "{}", body.velocity.x);
    }

    #[test]
    fn a_biased_estimate_moves_the_truth() {
        let mut body = Body::at_rest(Vector3::new(0.0, 0.0, 1.0), 0.0);
        for _ in 0..2000 {
            body.step(&hold(Vector3::new(0.0, 0.0, 1.0)), Vector3::new(0.1, 0.0, 0.0));
        }
        assert!((body.position.x + 0.1).abs() < 1e-3);
    }

    #[test]
    fn wrap_keeps_angles_in_range() {
        assert!((wrap(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap(-0.5) + 0.5).abs() < 1e-12);
    }
}
