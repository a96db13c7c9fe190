//! The drones' link reports as the station loop takes them: recorded with their place among
//! the frames and ticks (`/station/reports`), so that a replay gives the flight the very
//! reports it had; and, in a replay that plays them, the replay's own drones' reports told
//! but not taken.

use rpf_station::LinkReport;

use super::Station;
use super::drone;
use super::record::{self, RecordItem};

impl Station {
    /// A drone task's report. A panicked task is that drone's fault: reported (log, live
    /// status, recording), then handled as a lost link (docs/failsafes.md).
    pub(crate) fn on_report(&mut self, t: f64, drone: usize, report: drone::Report) {
        match report {
            // A replay of the recorded reports hears its own drones only in the log.
            drone::Report::Link(_) if self.plays_reports => {}
            drone::Report::Link(report) => self.take_report(t, drone, report),
            drone::Report::Note { warning, text } => {
                if let Some(r) = &self.records {
                    r.send(RecordItem::Event { t, kind: "link", drone: Some(drone), text: text.clone() });
                }
                let level = if warning { rpf_live::LogLevel::Warning } else { rpf_live::LogLevel::Info };
                self.tell(t, level, &text);
            }
            drone::Report::Panicked(message) => {
                let name = self.names.get(drone).map_or("?", String::as_str);
                let text = format!("{name}: drone task panicked ({message}): handled as a lost link");
                if let Some(r) = &self.records {
                    r.send(RecordItem::Event { t, kind: "link", drone: Some(drone), text: text.clone() });
                }
                self.tell(t, rpf_live::LogLevel::Warning, &text);
                if !self.plays_reports {
                    self.take_report(t, drone, LinkReport::Input(rpf_station::MissionInput::LinkLost));
                }
            }
        }
    }

    /// Hands a link report to the flight, recorded first with how many frames and ticks
    /// came before it. A replayed report naming a drone the fleet does not have is told and
    /// dropped (a recording of another fleet).
    pub(crate) fn take_report(&mut self, t: f64, drone: usize, report: LinkReport) {
        if drone >= self.names.len() {
            let text =
                format!("recording: a link report for drone {drone}, which this fleet has not: ignored");
            self.tell(t, rpf_live::LogLevel::Warning, &text);
            return;
        }
        if let LinkReport::Pose(pose) = report {
            self.record_onboard_pose(drone, pose);
        }
        if let Some(r) = &self.records {
            r.send(RecordItem::Report { t, frames: self.frames, ticks: self.ticks_run, drone, report });
        }
        self.flight.handle_link(t, drone, report);
    }

    /// Records a drone's own pose sample as a one-body frame, so that a recording of a
    /// fleet positioned on board holds its positions where Foxglove and `rpf mocap` look.
    fn record_onboard_pose(&mut self, drone: usize, pose: rpf_station::OnboardPose) {
        let (Some(records), Some((clock, count)), Some((id, name))) =
            (&self.records, &mut self.onboard, self.bodies.get(drone))
        else {
            return;
        };
        *count = count.wrapping_add(1);
        records.send(RecordItem::Frame(record::onboard_frame(*count, clock.now(), (*id, name), pose)));
    }
}

/// Each drone's rigid body ([`rpf_station::flight::body_of`]) with a shared name, as each
/// recorded frame holds it.
pub(crate) fn recorded_bodies(fleet: &rpf_station::Fleet) -> Vec<(i32, std::sync::Arc<str>)> {
    fleet
        .drones
        .iter()
        .enumerate()
        .map(|(i, d)| {
            let (id, name) = rpf_station::flight::body_of(i, d);
            (id, name.into())
        })
        .collect()
}
