//! How a station run ended, as the binary reports it.

use std::path::PathBuf;

use rpf_station::summary::Summary;
use rpf_station::{Action, Fleet};

/// How a run ended.
#[derive(Debug)]
pub struct Outcome {
    /// What the flight measured.
    pub summary: Summary,
    /// The flight's trajectories as SVG.
    pub svg: Option<String>,
    /// The recording's path, if one was written.
    pub recording: Option<PathBuf>,
    /// The operator stopped it.
    pub stopped: bool,
    /// An emergency stop was sent.
    pub emergency: bool,
    /// Every enabled drone's mission ended on the ground: landed and disarmed, or never
    /// taken off.
    pub on_the_ground: bool,
    /// The setpoints the ticks decided: (station time, drone, action); kept by replays only.
    pub setpoints: Vec<(f64, usize, Action)>,
}

impl Outcome {
    /// The setpoints a replay kept, as the recording holds a flight's, for the comparison.
    pub fn replayed_setpoints(&self, fleet: &Fleet) -> Vec<rpf_record::RecordedSetpoint> {
        self.setpoints
            .iter()
            .filter_map(|(t, i, action)| {
                let s = action.setpoint()?;
                Some(rpf_record::RecordedSetpoint {
                    t: *t,
                    drone: *i,
                    name: fleet.drones.get(*i)?.name.clone(),
                    hold: matches!(action, Action::Hold(..)),
                    position: [s.position.x, s.position.y, s.position.z],
                    yaw: s.yaw,
                })
            })
            .collect()
    }

    /// Every enabled drone arrived and landed, nothing collided, and nobody stopped it.
    pub fn success(&self) -> bool {
        let s = &self.summary;
        !self.stopped
            && !self.emergency
            && s.collisions == 0
            && s.drones.iter().filter(|d| d.enabled).all(|d| d.arrived && d.landed)
    }
}
