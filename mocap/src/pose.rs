//! `PoseFrame`: what one NatNet frame of data means to the station.
//!
//! Z-up and metres are fixed here, at the edge: everything downstream sees a right-handed,
//! Z-up world (the Crazyflie's ENU convention), whatever the Motive stream's up axis.

use std::sync::Arc;
use std::time::Duration;

/// The up axis of the Motive stream ("Up Axis" in Motive's streaming settings).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum UpAxis {
    /// Motive streams Z-up (what Crazyswarm2 and rpf ask labs to set): poses pass unchanged.
    #[default]
    Z,
    /// Motive's default, Y-up: converted by a +90° rotation about X, as mocap_optitrack does
    /// for Motive ≥ 2.0: `x' = x, y' = −z, z' = y`, `q' = (qx, −qz, qy, qw)`.
    Y,
}

impl UpAxis {
    /// Position from the stream's frame to the Z-up world.
    pub fn position(self, p: [f32; 3]) -> [f32; 3] {
        match self {
            Self::Z => p,
            Self::Y => [p[0], -p[2], p[1]],
        }
    }

    /// Quaternion `[x, y, z, w]` from the stream's frame to the Z-up world.
    pub fn orientation(self, q: [f32; 4]) -> [f32; 4] {
        match self {
            Self::Z => q,
            Self::Y => [q[0], -q[2], q[1], q[3]],
        }
    }

    /// The inverse of [`Self::position`], for the simulated Motive streaming Y-up.
    pub fn position_to_stream(self, p: [f32; 3]) -> [f32; 3] {
        match self {
            Self::Z => p,
            Self::Y => [p[0], p[2], -p[1]],
        }
    }

    /// The inverse of [`Self::orientation`].
    pub fn orientation_to_stream(self, q: [f32; 4]) -> [f32; 4] {
        match self {
            Self::Z => q,
            Self::Y => [q[0], q[2], -q[1], q[3]],
        }
    }
}

/// One rigid body in one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyPose {
    /// Motive's Streaming ID.
    pub id: i32,
    /// The rigid body's name from MODELDEF; `None` until MODELDEF named this id.
    pub name: Option<Arc<str>>,
    /// Position in metres, Z-up right-handed world.
    pub position: [f32; 3],
    /// Unit quaternion `[x, y, z, w]`, body to Z-up world.
    pub orientation: [f32; 4],
    /// Motive tracked the body in this frame (params bit 0) and every component is finite.
    /// When false, `position` and `orientation` are meaningless (Motive sends stale or NaN
    /// values) and must not be used.
    pub valid: bool,
    /// Mean marker error in metres, as Motive reports it.
    pub mean_marker_error: f32,
}

/// One frame of data: every rigid body Motive streamed at one camera exposure.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseFrame {
    /// Motive's frame number (consecutive at the camera rate; a jump means lost frames).
    pub frame_number: i32,
    /// Motive's timestamp: seconds since Motive started.
    pub timestamp: f64,
    /// Mid-exposure time of the cameras on the server's high-resolution clock, seconds
    /// (`cameraMidExposure / HighResClockFrequency`); `None` if the clock frequency is unknown.
    pub mid_exposure: Option<f64>,
    /// Motive's own latency, mid-exposure to transmit, seconds; `None` as above.
    pub server_latency: Option<f64>,
    /// When this frame's datagram was received, on the local clock (since the UNIX epoch);
    /// in a replay, the recorded receive time.
    pub received: Duration,
    /// Frame params bit 1: Motive says its list of tracked models changed.
    pub models_changed: bool,
    /// The rigid bodies, in stream order.
    pub bodies: Vec<BodyPose>,
}

impl PoseFrame {
    /// The tracked bodies as a `foxglove.FrameTransforms` JSON object: one transform from
    /// `parent` to each valid body (named by MODELDEF, else `body<id>`), stamped with the
    /// receive time. The `/mocap/tf` channel of a recording and of the live view, so that the
    /// two draw alike.
    pub fn transforms_json(&self, parent: &str) -> serde_json::Value {
        let stamp = serde_json::json!({"sec": self.received.as_secs(), "nsec": self.received.subsec_nanos()});
        let transforms: Vec<_> = self
            .bodies
            .iter()
            .filter(|b| b.valid)
            .map(|b| {
                let name = b.name.as_deref().map_or_else(|| format!("body{}", b.id), str::to_string);
                let [x, y, z] = b.position;
                let [qx, qy, qz, qw] = b.orientation;
                serde_json::json!({
                    "timestamp": stamp, "parent_frame_id": parent, "child_frame_id": name,
                    "translation": {"x": x, "y": y, "z": z},
                    "rotation": {"x": qx, "y": qy, "z": qz, "w": qw},
                })
            })
            .collect();
        serde_json::json!({ "transforms": transforms })
    }

    /// The frame as one JSON object: `frame, t` (Motive's timestamp, s), `received` (s since
    /// the UNIX epoch), `mid_exposure` and `server_latency` (s, or null), and
    /// `bodies: [{id, name, pos, quat, valid, err}]` (`quat` is `[x, y, z, w]`; NaN is null).
    /// The format of `rpf mocap listen --json` and of the `/mocap/poses` MCAP channel.
    pub fn to_json(&self) -> serde_json::Value {
        let bodies: Vec<_> = self
            .bodies
            .iter()
            .map(|b| {
                serde_json::json!({
                    "id": b.id,
                    "name": b.name.as_deref(),
                    "pos": b.position,
                    "quat": b.orientation,
                    "valid": b.valid,
                    "err": b.mean_marker_error,
                })
            })
            .collect();
        serde_json::json!({
            "frame": self.frame_number,
            "t": self.timestamp,
            "received": self.received.as_secs_f64(),
            "mid_exposure": self.mid_exposure,
            "server_latency": self.server_latency,
            "bodies": bodies,
        })
    }

    /// The body named `name`, if present in this frame.
    pub fn body(&self, name: &str) -> Option<&BodyPose> {
        self.bodies.iter().find(|b| b.name.as_deref() == Some(name))
    }

    /// Builds the frame from a decoded NatNet frame. `name_of` maps Streaming IDs to names;
    /// `clock_hz` is SERVERINFO's HighResClockFrequency (0 if unknown).
    pub fn from_natnet(
        frame: &natnet::FrameOfData,
        received: Duration,
        clock_hz: u64,
        up: UpAxis,
        mut name_of: impl FnMut(i32) -> Option<Arc<str>>,
    ) -> Self {
        let t = &frame.timing;
        let ticks = |v: u64| (clock_hz > 0).then(|| v as f64 / clock_hz as f64);
        let bodies = frame
            .rigid_bodies
            .iter()
            .map(|rb| {
                let finite = rb.position.iter().chain(&rb.orientation).all(|c| c.is_finite());
                let norm = rb.orientation.iter().map(|c| c * c).sum::<f32>().sqrt();
                let valid = rb.tracking_valid() && finite && norm > 0.5;
                let orientation = if !valid {
                    rb.orientation
                } else if norm.is_finite() {
                    rb.orientation.map(|c| c / norm)
                } else {
                    // Components beyond 1.8e19 overflow the f32 sum of squares: normalising by
                    // ∞ would give a zero quaternion called valid (found by
                    // tests/fuzz_session.rs). In f64 the sum cannot overflow.
                    let norm = rb.orientation.iter().map(|&c| f64::from(c).powi(2)).sum::<f64>().sqrt();
                    rb.orientation.map(|c| (f64::from(c) / norm) as f32)
                };
                BodyPose {
                    id: rb.id,
                    name: name_of(rb.id),
                    position: up.position(rb.position),
                    orientation: up.orientation(orientation),
                    valid,
                    mean_marker_error: rb.mean_marker_error,
                }
            })
            .collect();
        Self {
            frame_number: frame.frame_number,
            timestamp: t.timestamp,
            mid_exposure: ticks(t.camera_mid_exposure),
            server_latency: ticks(t.transmit.saturating_sub(t.camera_mid_exposure)),
            received,
            models_changed: frame.params & 0x02 != 0,
            bodies,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn y_up_conversion_puts_height_on_z_and_stays_right_handed() {
        // A point 1.45 m up in a Y-up stream is 1.45 m up on Z.
        assert_eq!(UpAxis::Y.position([0.1, 1.45, -0.7]), [0.1, 0.7, 1.45]);
        // x × y = z must still hold after the conversion (a proper rotation, not a mirror).
        let x = UpAxis::Y.position([1.0, 0.0, 0.0]);
        let y = UpAxis::Y.position([0.0, 1.0, 0.0]);
        let z = UpAxis::Y.position([0.0, 0.0, 1.0]);
        let cross = [x[1] * y[2] - x[2] * y[1], x[2] * y[0] - x[0] * y[2], x[0] * y[1] - x[1] * y[0]];
        assert_eq!(cross, z);
    }

    /// Fuzz regression (tests/fuzz_session.rs, `session_never_panics`): a quaternion with a
    /// component beyond 1.8e19 came out as a zero (or NaN) quaternion marked valid.
    #[test]
    fn fuzz_a_huge_quaternion_normalises_to_a_unit_one() {
        let body = |orientation| natnet::RigidBody {
            id: 1,
            position: [0.0, 1.0, 0.0],
            orientation,
            mean_marker_error: 0.0,
            params: 0x01,
        };
        let empty = || natnet::RawSection { count: 0, payload: Vec::new() };
        let frame = natnet::FrameOfData {
            frame_number: 1,
            marker_sets: Vec::new(),
            other_markers: Vec::new(),
            rigid_bodies: vec![body([0.0, 0.0, 0.0, 1e25]), body([f32::MAX, 0.0, f32::MAX, 0.0])],
            skeletons: empty(),
            assets: empty(),
            labeled_markers: Vec::new(),
            force_plates: empty(),
            devices: empty(),
            timing: natnet::FrameTiming {
                timecode: 0,
                timecode_subframe: 0,
                timestamp: 0.0,
                camera_mid_exposure: 0,
                camera_data_received: 0,
                transmit: 0,
                precision_timestamp_secs: 0,
                precision_timestamp_fractional_secs: 0,
            },
            params: 0,
        };
        let pose = PoseFrame::from_natnet(&frame, Duration::ZERO, 0, UpAxis::Z, |_| None);
        for b in &pose.bodies {
            let norm = b.orientation.iter().map(|c| c * c).sum::<f32>().sqrt();
            assert!(b.valid && (norm - 1.0).abs() < 1e-6, "{:?}", b.orientation);
        }
        assert_eq!(pose.bodies[0].orientation, [0.0, 0.0, 0.0, 1.0]);
    }

    #[test]
    fn y_up_round_trips_through_the_stream_frame() {
        let p = [0.3, -1.2, 2.5];
        let q = [0.1, 0.2, 0.3, 0.927];
        assert_eq!(UpAxis::Y.position(UpAxis::Y.position_to_stream(p)), p);
        assert_eq!(UpAxis::Y.orientation(UpAxis::Y.orientation_to_stream(q)), q);
    }
}
