//! `/scene`: the arena and the fleet as `foxglove.SceneUpdate`s, one per planner tick in the
//! live view, [`RECORDED_HZ`] in a recording.
//!
//! Every update holds every entity (the arena's and each drone's), each replacing the one of
//! the same id: a client that subscribes mid-flight sees the whole scene at its first
//! message, and a recording seeked anywhere draws it whole too.

use std::collections::VecDeque;

use foxglove::messages::line_primitive::Type as LineType;
use foxglove::messages::{
    Color, CubePrimitive, CylinderPrimitive, LinePrimitive, Point3, Pose, Quaternion, SceneEntity,
    SceneUpdate, SpherePrimitive, TextPrimitive, Timestamp, Vector3,
};
use rpf_planner::{Obstacle, Vec2};
use rpf_station::{Fleet, Flight, Geofence, Phase};

use crate::WORLD_FRAME;

/// The recording's rate of `/scene`, Hz: the live view sends it every tick, a recording
/// keeps two a second (each whole, so a seek still draws everything; the bodies move at the
/// mocap rate on `/mocap/tf`). At the tick rate the scene was a third of a six-drone flight's
/// recording (docs/recording.md, "Size").
pub(crate) const RECORDED_HZ: u64 = 2;
/// [`RECORDED_HZ`] as the recording sink's minimum interval per topic, ns.
pub(crate) const RECORDED_EVERY: &[(&str, u64)] = &[(crate::SCENE_TOPIC, 1_000_000_000 / RECORDED_HZ)];

/// How much of each drone's path the scene draws, s.
pub(crate) const PATH_S: f64 = 5.0;
/// The drone's body, drawn as a sphere of this diameter, m.
const BODY_M: f64 = 0.12;

pub(crate) struct SceneBuilder {
    arena: SceneEntity,
    names: Vec<String>,
    enabled: Vec<bool>,
    radius: f64,
    paths: Vec<VecDeque<Point3>>,
    path_len: usize,
}

impl SceneBuilder {
    pub(crate) fn new(fleet: &Fleet) -> Self {
        // At the tick rate, PATH_S of positions; the fleet check bounds rate_hz (1–100 Hz).
        let path_len = (PATH_S * fleet.planner.rate_hz.clamp(1.0, 100.0)).ceil() as usize;
        SceneBuilder {
            arena: arena(fleet),
            names: fleet.drones.iter().map(|d| d.name.clone()).collect(),
            enabled: fleet.drones.iter().map(|d| d.enabled).collect(),
            radius: fleet.planner.params.safety_radius,
            paths: fleet.drones.iter().map(|_| VecDeque::with_capacity(path_len)).collect(),
            path_len,
        }
    }

    /// Adds each drone's latest position to its path.
    pub(crate) fn observe(&mut self, flight: &Flight) {
        for (i, path) in self.paths.iter_mut().enumerate() {
            if let Some(p) = flight.poses().latest(i) {
                if path.len() >= self.path_len {
                    path.pop_front();
                }
                path.push_back(point(p.position.x, p.position.y, p.position.z));
            }
        }
    }

    /// The scene now: the arena and every enabled drone.
    pub(crate) fn update(&self, stamp: Timestamp, flight: &Flight) -> SceneUpdate {
        let mut entities = Vec::with_capacity(self.names.len() + 1);
        let mut arena = self.arena.clone();
        arena.timestamp = Some(stamp);
        entities.push(arena);
        for (i, name) in self.names.iter().enumerate() {
            if self.enabled.get(i) == Some(&true) {
                entities.push(self.drone(i, name, stamp, flight));
            }
        }
        SceneUpdate { deletions: Vec::new(), entities }
    }

    fn drone(&self, i: usize, name: &str, stamp: Timestamp, flight: &Flight) -> SceneEntity {
        let mut e = entity(format!("drone/{name}"), stamp);
        let Some(mission) = flight.missions().get(i) else { return e };
        let phase = mission.phase();
        let colour = phase_colour(phase);
        let height = mission.height();
        let here = flight.poses().latest(i).map(|p| p.position);
        if let Some(p) = here {
            e.spheres.push(SpherePrimitive {
                pose: Some(at(p.x, p.y, p.z)),
                size: Some(vector(BODY_M, BODY_M, BODY_M)),
                color: Some(colour),
            });
            e.cylinders.push(CylinderPrimitive {
                pose: Some(at(p.x, p.y, p.z)),
                size: Some(vector(2.0 * self.radius, 2.0 * self.radius, 0.01)),
                bottom_scale: 1.0,
                top_scale: 1.0,
                color: Some(Color { a: 0.15, ..colour }),
            });
            let leg = if mission.leg_count() > 1 {
                format!(" · leg {}/{}", mission.leg() + 1, mission.leg_count())
            } else {
                String::new()
            };
            e.texts.push(TextPrimitive {
                pose: Some(at(p.x, p.y, p.z + 0.15)),
                billboard: true,
                font_size: 14.0,
                scale_invariant: true,
                color: Some(WHITE),
                text: format!("{name} · {}{leg}", flight.state_words(i)),
            });
        }
        // The goal, then the legs after it.
        let goals = remaining_goals(mission);
        if let Some(goal) = goals.first() {
            e.spheres.push(SpherePrimitive {
                pose: Some(at(goal.x, goal.y, height)),
                size: Some(vector(0.08, 0.08, 0.08)),
                color: Some(Color { a: 0.6, ..colour }),
            });
        }
        if mission.streams_setpoints()
            && let Some(p) = here
        {
            let legs = planned_line(p.xy(), flight.planned_way(i), &goals);
            if legs.len() > 1 {
                let legs = legs.iter().map(|v| point(v.x, v.y, height)).collect();
                e.lines.push(line(LineType::LineStrip, legs, 0.01, Color { a: 0.4, ..colour }));
            }
        }
        if let Some(path) = self.paths.get(i).filter(|p| p.len() > 1) {
            e.lines.push(line(LineType::LineStrip, path.iter().copied().collect(), 0.02, colour));
        }
        if let (Some(p), Some(s)) = (here, flight.actions().get(i).and_then(|a| a.setpoint())) {
            let s = s.position;
            e.cubes.push(CubePrimitive {
                pose: Some(at(s.x, s.y, s.z)),
                size: Some(vector(0.04, 0.04, 0.04)),
                color: Some(WHITE),
            });
            e.lines.push(line(
                LineType::LineStrip,
                vec![point(p.x, p.y, p.z), point(s.x, s.y, s.z)],
                0.01,
                WHITE,
            ));
        }
        e
    }
}

/// The line a flying drone is drawn to follow: from where it is along the planner's way
/// through the map (`way`: waypoints ending at the leg's goal; empty for a method without
/// guidance, which then aims at the goal itself), then to each later leg's goal.
fn planned_line(here: Vec2, way: &[Vec2], goals: &[Vec2]) -> Vec<Vec2> {
    let mut line = Vec::with_capacity(1 + way.len() + goals.len());
    line.push(here);
    match goals.split_first() {
        Some((goal, later)) => {
            // The way is the planner's as of its last tick, for this leg's goal: a way that
            // ends elsewhere (a leg just begun) is not drawn.
            let way = way.last().filter(|end| (**end - *goal).norm() < 1e-6).map_or(&[][..], |_| way);
            line.extend_from_slice(way);
            if way.is_empty() {
                line.push(*goal);
            }
            line.extend_from_slice(later);
        }
        None => line.extend_from_slice(way),
    }
    line
}

/// The goal of the leg flown now and of each leg after it.
fn remaining_goals(mission: &rpf_station::Mission) -> Vec<Vec2> {
    (mission.leg()..mission.leg_count()).filter_map(|k| mission.goal_of_leg(k)).collect()
}

/// The arena's floor, its geofence and its obstacles, which never change during a flight.
fn arena(fleet: &Fleet) -> SceneEntity {
    let a = &fleet.arena;
    let fence = Geofence::of(fleet);
    let mut e = entity("arena".to_owned(), Timestamp::new(0, 0));
    let floor = [(a.min.x, a.min.y), (a.max.x, a.min.y), (a.max.x, a.max.y), (a.min.x, a.max.y)];
    e.lines.push(line(
        LineType::LineLoop,
        floor.iter().map(|&(x, y)| point(x, y, 0.0)).collect(),
        0.02,
        GREY,
    ));
    // The geofence, from the floor to its top.
    let top = fence.top_m().max(0.0);
    let (lo, hi) = (fence.min(), fence.max());
    let (w, d) = ((hi.x - lo.x).max(0.0), (hi.y - lo.y).max(0.0));
    e.cubes.push(CubePrimitive {
        pose: Some(at((lo.x + hi.x) / 2.0, (lo.y + hi.y) / 2.0, top / 2.0)),
        size: Some(vector(w, d, top)),
        color: Some(Color { r: 0.3, g: 0.6, b: 1.0, a: 0.06 }),
    });
    for o in &a.obstacles {
        match *o {
            Obstacle::Circle { center, radius } => e.cylinders.push(CylinderPrimitive {
                pose: Some(at(center.x, center.y, a.ceiling / 2.0)),
                size: Some(vector(2.0 * radius, 2.0 * radius, a.ceiling)),
                bottom_scale: 1.0,
                top_scale: 1.0,
                color: Some(OBSTACLE),
            }),
            Obstacle::Rect { center, half_extents, yaw } => e.cubes.push(CubePrimitive {
                pose: Some(Pose {
                    position: Some(vector(center.x, center.y, a.ceiling / 2.0)),
                    orientation: Some(Quaternion {
                        x: 0.0,
                        y: 0.0,
                        z: (yaw / 2.0).sin(),
                        w: (yaw / 2.0).cos(),
                    }),
                }),
                size: Some(vector(2.0 * half_extents.x, 2.0 * half_extents.y, a.ceiling)),
                color: Some(OBSTACLE),
            }),
            // The border is the floor's outline above.
            Obstacle::Border { .. } => {}
        }
    }
    e
}

/// Green flying, blue holding, amber taking off or landing, red for a fault, grey on the
/// ground.
fn phase_colour(phase: Phase) -> Color {
    let (r, g, b) = match phase {
        Phase::Flying => (0.2, 0.8, 0.3),
        Phase::Holding => (0.3, 0.5, 1.0),
        Phase::TakingOff | Phase::Landing => (1.0, 0.7, 0.1),
        Phase::LinkLost | Phase::LandTimeout | Phase::Refused(_) => (0.9, 0.2, 0.2),
        _ => (0.6, 0.6, 0.6),
    };
    Color { r, g, b, a: 1.0 }
}

const WHITE: Color = Color { r: 1.0, g: 1.0, b: 1.0, a: 1.0 };
const GREY: Color = Color { r: 0.7, g: 0.7, b: 0.7, a: 1.0 };
const OBSTACLE: Color = Color { r: 0.8, g: 0.4, b: 0.2, a: 0.5 };

fn entity(id: String, stamp: Timestamp) -> SceneEntity {
    SceneEntity { timestamp: Some(stamp), frame_id: WORLD_FRAME.to_owned(), id, ..SceneEntity::default() }
}

fn line(kind: LineType, points: Vec<Point3>, thickness: f64, colour: Color) -> LinePrimitive {
    LinePrimitive {
        r#type: kind as i32,
        pose: Some(at(0.0, 0.0, 0.0)),
        thickness,
        scale_invariant: false,
        points,
        color: Some(colour),
        colors: Vec::new(),
        indices: Vec::new(),
    }
}

fn point(x: f64, y: f64, z: f64) -> Point3 {
    Point3 { x, y, z }
}

fn vector(x: f64, y: f64, z: f64) -> Vector3 {
    Vector3 { x, y, z }
}

fn at(x: f64, y: f64, z: f64) -> Pose {
    Pose { position: Some(vector(x, y, z)), orientation: Some(Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_guided_drone_is_drawn_along_its_way_then_its_later_legs() {
        let here = Vec2::new(-2.0, 0.0);
        let door = Vec2::new(0.0, 1.0);
        let goal = Vec2::new(2.0, 0.0);
        let next = Vec2::new(2.0, 2.0);
        let line = planned_line(here, &[door, goal], &[goal, next]);
        assert_eq!(line, vec![here, door, goal, next]);
    }

    #[test]
    fn without_a_way_or_with_a_stale_one_the_line_runs_straight_to_the_goal() {
        let here = Vec2::new(-2.0, 0.0);
        let goal = Vec2::new(2.0, 0.0);
        assert_eq!(planned_line(here, &[], &[goal]), vec![here, goal]);
        // A way to the previous leg's goal is not this leg's.
        let stale = [Vec2::new(0.0, 1.0), Vec2::new(-1.0, -1.0)];
        assert_eq!(planned_line(here, &stale, &[goal]), vec![here, goal]);
    }
}
