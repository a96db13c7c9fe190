//! The pose's way from Motive to the drone, as named conversions: every change of
//! precision, unit or quaternion order between a Motive frame (or a drone's own estimate)
//! and the CRTP packet happens in one of these functions, so that no stage converts inline.
//!
//! A pose travels: NatNet bytes → rpf-mocap's `BodyPose` (Z-up metres, `f32`, `[x, y, z, w]`)
//! → [`BodySample`] (the same values, borrowed) → [`station_pose`] (the pose store's `f64`
//! vector and unit quaternion, which the planner and failsafes read) → [`Forward`] →
//! [`crtp_pose`] (the CRTP external pose's `f32` metres and `[x, y, z, w]`, whether sent one
//! by one or packed). `f32 → f64 → f32` is exact, so a forwarded pose is Motive's to the bit.
//! A planned [`Setpoint`] (`f64` metres, yaw in rad) becomes the CRTP position setpoint's
//! `f32` metres and degrees in [`crtp_setpoint`].

use nalgebra::{Quaternion, UnitQuaternion};

use super::messages::{BodySample, Forward, OnboardPose};
use crate::planning::Setpoint;
use crate::pose_store::Vec3;

/// A mocap body's pose as the pose store keeps it. The quaternion is renormalised (Motive's
/// is unit to `f32` precision).
pub fn station_pose(body: &BodySample<'_>) -> (Vec3, UnitQuaternion<f64>) {
    let [x, y, z] = body.position.map(f64::from);
    let [qx, qy, qz, qw] = body.orientation.map(f64::from);
    (Vec3::new(x, y, z), UnitQuaternion::from_quaternion(Quaternion::new(qw, qx, qy, qz)))
}

/// A drone's own estimate as the pose store keeps it: its yaw as a rotation about Z (the
/// pose log carries no roll or pitch, which no stage downstream reads).
pub fn onboard_station_pose(pose: &OnboardPose) -> (Vec3, UnitQuaternion<f64>) {
    let [x, y, z] = pose.position.map(f64::from);
    (Vec3::new(x, y, z), UnitQuaternion::from_euler_angles(0.0, 0.0, f64::from(pose.yaw)))
}

/// A forwarded pose as the CRTP external pose carries it: metres and `[x, y, z, w]`, `f32`.
pub fn crtp_pose(forward: &Forward) -> ([f32; 3], [f32; 4]) {
    let p = forward.position.cast::<f32>();
    let q = forward.orientation.cast::<f32>();
    let q = q.quaternion();
    ([p.x, p.y, p.z], [q.i, q.j, q.k, q.w])
}

/// A planned setpoint as the CRTP position setpoint carries it: metres and yaw in degrees,
/// `f32`.
pub fn crtp_setpoint(setpoint: &Setpoint) -> ([f32; 3], f32) {
    let p = setpoint.position.cast::<f32>();
    ([p.x, p.y, p.z], setpoint.yaw.to_degrees() as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_forwarded_pose_is_motives_to_the_bit() {
        let h = std::f32::consts::FRAC_1_SQRT_2;
        let body = BodySample {
            id: 1,
            name: None,
            position: [0.1, -2.345_678_9, 1.0e-3],
            orientation: [0.0, 0.0, h, h],
            valid: true,
        };
        let (position, orientation) = station_pose(&body);
        let forward = Forward { drone: 0, via: super::super::Via::Unicast, position, orientation };
        let (p, q) = crtp_pose(&forward);
        assert_eq!(p, body.position);
        for (a, b) in q.iter().zip(body.orientation) {
            assert!((a - b).abs() <= f32::EPSILON, "{q:?}");
        }
        // 90° about Z: x → y.
        let turned = orientation * nalgebra::Vector3::x();
        assert!((turned - nalgebra::Vector3::y()).norm() < 1e-6);
    }

    #[test]
    fn setpoints_leave_in_metres_and_degrees() {
        let s = Setpoint { position: Vec3::new(1.5, -0.25, 1.0), yaw: std::f64::consts::FRAC_PI_2 };
        assert_eq!(crtp_setpoint(&s), ([1.5, -0.25, 1.0], 90.0));
        let pose = OnboardPose { position: [1.0, 2.0, 0.5], yaw: std::f32::consts::PI };
        let (p, q) = onboard_station_pose(&pose);
        assert_eq!(p, Vec3::new(1.0, 2.0, 0.5));
        assert!((q.euler_angles().2.abs() - std::f64::consts::PI).abs() < 1e-6);
    }
}
