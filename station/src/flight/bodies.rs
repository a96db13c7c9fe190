//! Which mocap rigid body is which drone, both ways, in one place: the flight finds a
//! frame's body's drone ([`super::Flight::drone_of`]), and the recording and a simulated
//! Motive name a drone's body ([`body_of`]).

use rpf_fleet::{Drone, RigidBody};

/// A drone's rigid body as the recording (and a simulated Motive) names it: the fleet
/// file's id, or its place in the file counted from 1, and its name.
pub fn body_of(index: usize, drone: &Drone) -> (i32, String) {
    let fallback = i32::try_from(index + 1).unwrap_or(i32::MAX);
    match &drone.rigid_body {
        RigidBody::Name(name) => (fallback, name.clone()),
        RigidBody::Id(id) => (*id, drone.name.clone()),
    }
}

/// Whether Motive's body `id` (named `name`, once MODELDEF named it) is `body`.
pub(super) fn is_body(body: &RigidBody, id: i32, name: Option<&str>) -> bool {
    match body {
        RigidBody::Name(n) => name == Some(n.as_str()),
        RigidBody::Id(i) => *i == id,
    }
}
