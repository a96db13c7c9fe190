//! What the flight summary's plot shows, as plain values: the arena, its geofence, the
//! obstacles, and per enabled drone its start, goals, path and name. Drawing it is not the
//! station's: rpf-runtime hands these to rpf-plot (`rpf_plot::arena_svg`), so that this
//! sans-IO core links no plotting library.

use rpf_fleet::{Fleet, Geofence};
use rpf_planner::{Obstacle, Vec2};

use super::FlightLog;

/// The trajectories of a flight over its arena, for a plot at equal scale on both axes.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectories<'a> {
    /// "2 drones · 12.3 s · 2/2 arrived · 0 collisions · min separation 0.41 m".
    pub title: String,
    /// The arena's lower and upper corners, m.
    pub arena: (Vec2, Vec2),
    /// The geofence (the arena shrunk by `geofence_margin`).
    pub fence: Geofence,
    /// The arena's obstacles, as the fleet lists them (a border included).
    pub obstacles: &'a [Obstacle],
    /// Every enabled drone, in the fleet's order; disabled drones are left out.
    pub drones: Vec<DroneTrajectory<'a>>,
}

/// One drone's part of [`Trajectories`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DroneTrajectory<'a> {
    /// Its index in the fleet (`fleet.drones`), which picks its colour: a drone keeps its
    /// colour whichever others are disabled.
    pub index: usize,
    /// Its name.
    pub name: &'a str,
    /// Where it started, m.
    pub start: Vec2,
    /// The fleet file's goals, m, in order.
    pub goals: &'a [Vec2],
    /// Its horizontal positions while airborne, one per tick, m ([`FlightLog::trajectory`]).
    pub path: &'a [Vec2],
}

impl FlightLog {
    /// The flight's trajectories over `fleet`'s arena: what the summary's plot draws.
    pub fn trajectories<'a>(&'a self, fleet: &'a Fleet) -> Trajectories<'a> {
        let drones = fleet
            .drones
            .iter()
            .enumerate()
            .filter(|(_, d)| d.enabled)
            .map(|(index, d)| DroneTrajectory {
                index,
                name: &d.name,
                start: d.start,
                goals: &d.legs,
                path: self.trajectory(index),
            })
            .collect();
        Trajectories {
            title: self.title(fleet),
            arena: (fleet.arena.min, fleet.arena.max),
            fence: Geofence::of(fleet),
            obstacles: &fleet.arena.obstacles,
            drones,
        }
    }

    /// "2 drones · 12.3 s · 2/2 arrived · 0 collisions · min separation 0.41 m".
    fn title(&self, fleet: &Fleet) -> String {
        let enabled = fleet.enabled().count();
        let arrived = self.tracks.iter().filter(|t| t.arrived).count();
        let duration_s = self.now.zip(self.first).map_or(0.0, |(last, first)| last - first);
        let plural = |n: usize| if n == 1 { "" } else { "s" };
        let mut title = format!(
            "{enabled} drone{} · {duration_s:.1} s · {arrived}/{enabled} arrived · {} collision{}",
            plural(enabled),
            self.collisions,
            plural(self.collisions)
        );
        if let Some(m) = self.min_separation {
            title += &format!(" · min separation {m:.2} m");
        }
        title
    }
}
