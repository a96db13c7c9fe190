//! How a station run ended, as the binary reports it.

use std::path::PathBuf;

use serde::Serialize;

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
    /// How the station itself fared: its ticks, its output, its recording.
    pub health: StationHealth,
    /// The signal that first stopped the run, if one did.
    pub signal: Option<crate::StopSignal>,
    /// The operator stopped it.
    pub stopped: bool,
    /// An emergency stop was sent.
    pub emergency: bool,
    /// Every enabled drone's mission ended on the ground: landed and disarmed, or never
    /// taken off.
    pub on_the_ground: bool,
    /// The setpoints the ticks decided: (station time, drone, action); kept by replays only.
    pub setpoints: Vec<(f64, usize, Action)>,
    /// The events the flight decided, as a recording holds them; kept by replays only.
    pub events: Vec<rpf_record::RecordedEvent>,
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

/// How the station itself fared, beside what the flight measured: in the summary's text
/// and, as `station`, in its JSON (docs/station.md, "The loop waits on nothing but flight").
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct StationHealth {
    /// Planner ticks later than half a period (docs/failsafes.md, "The station loop stalls").
    pub late_ticks: u64,
    /// The longest gap between two ticks among the late ones, s (0 when none was late).
    pub longest_tick_gap_s: f64,
    /// Lines of terminal output dropped because stdout or stderr was not taking them.
    pub output_dropped_lines: u64,
    /// Records the recorder could not keep up with (dropped, not written).
    pub records_dropped: u64,
    /// Why the recording failed, if it did (the flight went on without it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recording_error: Option<String>,
}

impl std::fmt::Display for StationHealth {
    /// One line per thing that went wrong; nothing when all went well.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.late_ticks > 0 {
            writeln!(
                f,
                "  station: {} late tick{}, the longest gap {:.2} s",
                self.late_ticks,
                if self.late_ticks == 1 { "" } else { "s" },
                self.longest_tick_gap_s
            )?;
        }
        if self.output_dropped_lines > 0 {
            writeln!(
                f,
                "  output: {} line{} dropped (the terminal or pipe was not reading)",
                self.output_dropped_lines,
                if self.output_dropped_lines == 1 { "" } else { "s" }
            )?;
        }
        if self.records_dropped > 0 {
            writeln!(f, "  recording: {} records dropped (the disk did not keep up)", self.records_dropped)?;
        }
        if let Some(e) = &self.recording_error {
            writeln!(f, "  recording FAILED: {e}")?;
        }
        Ok(())
    }
}
