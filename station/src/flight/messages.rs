//! What goes in and out of the [`super::Flight`]: the link's commands and reports, mocap
//! bodies, and the poses the runtime forwards.

use nalgebra::UnitQuaternion;

use crate::mission::{MissionCommand, MissionInput};
use crate::pose_store::Vec3;
use crate::preflight::DroneStatus;

/// What the runtime sends on one drone's link.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LinkCommand {
    /// A mission step (connect, configure, arm, takeoff, notify, land, disarm).
    Mission(MissionCommand),
    /// Motors off now; the drone locks until rebooted.
    EmergencyStop,
}

/// What a drone's link reported.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LinkReport {
    /// A mission step finished, or the link is lost.
    Input(MissionInput),
    /// A telemetry sample: battery, supervisor, the drone's estimate and its variances (the
    /// battery failsafe and the pre-flight gates read it).
    Status(DroneStatus),
    /// The link quality, 0..1 (share of packets acknowledged).
    Quality(f64),
    /// The drone's own pose estimate (its pose log block), for a fleet positioned on board
    /// (`[mocap] source = "onboard"`): the pose the flight plans on, in place of Motive's.
    /// Ignored when Motive positions the fleet.
    Pose(OnboardPose),
    /// What the drone said of an emergency stop (rpf-link's confirmation, from its
    /// `supervisor.info`): the operator is told this, not that a packet was sent.
    Stop(StopReport),
}

/// A drone's word on an emergency stop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StopReport {
    /// It reports its motors stopped.
    Confirmed {
        /// The means sent last before its report ("the supervisor port", …).
        means: &'static str,
        /// Seconds from the first request to its report.
        after_s: f64,
        /// It reports itself locked (only a reboot flies it again).
        locked: bool,
    },
    /// It still reports its motors allowed to run after every means its release has; the
    /// link keeps sending the stop.
    Unconfirmed {
        /// Its last `supervisor.info`.
        supervisor_bits: u16,
    },
}

/// A pose the drone estimated itself: Z-up metres and yaw.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OnboardPose {
    /// Position, m.
    pub position: [f32; 3],
    /// Yaw, rad.
    pub yaw: f32,
}

/// A mocap body as the flight takes it: Z-up metres and a unit quaternion `[x, y, z, w]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodySample<'a> {
    /// Motive's streaming id.
    pub id: i32,
    /// Its rigid body name, once MODELDEF named it.
    pub name: Option<&'a str>,
    /// Position, m.
    pub position: [f32; 3],
    /// Orientation `[x, y, z, w]`.
    pub orientation: [f32; 4],
    /// Motive tracked it in this frame; an untracked body's pose is ignored.
    pub valid: bool,
}

/// A pose the runtime forwards to a drone's estimator (the Kalman filter's external pose).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Forward {
    /// The drone.
    pub drone: usize,
    /// How it goes to the drone.
    pub via: Via,
    /// Position, m.
    pub position: Vec3,
    /// Orientation.
    pub orientation: UnitQuaternion<f64>,
}

/// How a forwarded pose reaches its drone.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Via {
    /// In radio `radio`'s packed broadcast of the frame (index into `fleet.radios`): a
    /// radio the runtime broadcasts on ([`super::Flight::with_broadcasts`]).
    Broadcast {
        /// The radio.
        radio: usize,
    },
    /// On the drone's own link, one by one: a drone over UDP, or on a radio that does not
    /// broadcast.
    Unicast,
}
