//! The drones' rigid bodies in Motive's stream, against the fleet file.

use rpf_fleet::{Drone, Fleet, RigidBody};
use rpf_mocap::PoseFrame;

use super::{Check, Status};

/// Every enabled drone's rigid body in `frame`: there, named as the fleet says, tracked, and
/// within `start_tolerance` of its start.
pub fn body_checks(fleet: &Fleet, frame: Option<&PoseFrame>) -> Vec<Check> {
    let Some(frame) = frame else {
        return vec![Check::new(Status::Skip, "rigid bodies", "no frame to look in")];
    };
    let streamed: Vec<String> = frame
        .bodies
        .iter()
        .map(|b| b.name.as_deref().map_or_else(|| format!("id {}", b.id), str::to_owned))
        .collect();
    fleet.enabled().map(|d| body_check(d, frame, &streamed)).collect()
}

fn body_check(d: &Drone, frame: &PoseFrame, streamed: &[String]) -> Check {
    let what = format!("{} rigid body {}", d.name, d.rigid_body);
    let body = frame.bodies.iter().find(|b| match &d.rigid_body {
        RigidBody::Name(n) => b.name.as_deref() == Some(n.as_str()),
        RigidBody::Id(id) => b.id == *id,
    });
    let Some(body) = body else {
        let near = match &d.rigid_body {
            RigidBody::Name(n) => streamed.iter().find(|s| s.eq_ignore_ascii_case(n) || s.trim() == n.trim()),
            RigidBody::Id(_) => None,
        };
        let hint = near.map_or_else(
            || "name the asset in Motive's Assets pane as the fleet does, or set its rigid_body".to_owned(),
            |s| format!("Motive streams \"{s}\": names must match exactly"),
        );
        return Check::new(
            Status::Fail,
            what,
            format!("not streamed (Motive streams {}); {hint}", list(streamed)),
        );
    };
    if !body.valid {
        return Check::new(
            Status::Fail,
            what,
            "streamed but not tracked: are its markers visible to the cameras?",
        );
    }
    let [x, y, z] = body.position.map(f64::from);
    let off_m = ((x - d.start.x).powi(2) + (y - d.start.y).powi(2)).sqrt();
    let at = format!("at ({x:.2}, {y:.2}, {z:.2})");
    if off_m > d.start_tolerance {
        Check::new(
            Status::Fail,
            what,
            format!(
                "{at}, {off_m:.2} m from its start ({:.2}, {:.2}), more than start_tolerance = {}: place it there or fix its start",
                d.start.x, d.start.y, d.start_tolerance
            ),
        )
    } else {
        Check::new(Status::Ok, what, format!("{at}, {off_m:.2} m from its start"))
    }
}

fn list(names: &[String]) -> String {
    if names.is_empty() { "no rigid body".to_owned() } else { names.join(", ") }
}
