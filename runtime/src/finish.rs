//! The end of a run: the drone tasks closed, the recording finished (on the wall clock,
//! bounded), the summary, the plot and the station's own health gathered into the
//! [`Outcome`].

use std::time::Duration;

use rpf_station::{Fleet, FlightLog};

use super::{
    Outcome, RECORDER_FINISH, RecorderThread, RuntimeError, Station, StationHealth, error, terminal,
};

impl Station {
    /// Ends the run and says how it went.
    pub(crate) async fn finish(mut self, fleet: &Fleet) -> Result<Outcome, RuntimeError> {
        let recorder = self.recorder.take();
        self.pump();
        // The view's last messages are recorded before the recorder closes.
        self.live = None;
        // Closing the command channels ends the drone tasks once they have sent what is
        // queued (an emergency stop included); a link that hangs is not waited for long.
        self.drones.clear();
        self.radios.clear();
        for join in self.joins.drain(..) {
            let _ = tokio::time::timeout(Duration::from_secs(3), join).await;
        }
        self.records = None;
        let recorded = recorder.as_ref().map(RecorderThread::counts);
        let records_dropped = recorder.as_ref().map_or(0, RecorderThread::dropped);
        // A recording that failed is the summary's news, never the reason it is lost.
        let (recording, recording_error) = match recorder {
            Some(r) => {
                // A thread of its own finishes the file, so that a disk that hangs does not
                // hang rpf; the wait for it is on the wall clock (a blocking task, which also
                // keeps a dry run's simulated clock from running ahead while it waits).
                let (tx, finished) = std::sync::mpsc::channel();
                let waiter = std::thread::Builder::new().name("recorder-finish".into());
                let _ = waiter.spawn(move || tx.send(r.finish()));
                let waited =
                    tokio::task::spawn_blocking(move || finished.recv_timeout(RECORDER_FINISH)).await;
                match waited {
                    Ok(Ok(Ok(path))) => (Some(path), None),
                    Ok(Ok(Err(e))) => (None, Some(error::with_sources(&e))),
                    Ok(Err(std::sync::mpsc::RecvTimeoutError::Timeout)) => {
                        (None, Some(format!("the disk did not take the rest within {RECORDER_FINISH:?}")))
                    }
                    Ok(Err(std::sync::mpsc::RecvTimeoutError::Disconnected)) | Err(_) => {
                        (None, Some(RuntimeError::RecorderPanicked.to_string()))
                    }
                }
            }
            None => (None, self.record_error.take()),
        };
        if let Some(e) = &recording_error {
            crate::errln!("error: the recording failed: {e}");
        }
        let mut summary = self.flight.summary();
        summary.recording = recording.as_ref().map(|p| p.display().to_string());
        summary.recorded = recorded;
        let svg = match trajectories_svg(self.flight.log(), fleet) {
            Ok(svg) => Some(svg),
            Err(e) => {
                tracing::warn!("trajectory plot: {e}");
                None
            }
        };
        self.output.finish();
        let health = StationHealth {
            late_ticks: self.ticks.late,
            longest_tick_gap_s: self.ticks.longest_gap_s,
            output_dropped_lines: terminal::dropped(),
            records_dropped,
            recording_error,
        };
        Ok(Outcome {
            summary,
            svg,
            recording,
            health,
            signal: self.flight.stopped_by(),
            stopped: self.flight.stopped_by_operator(),
            emergency: self.flight.emergency(),
            on_the_ground: self.flight.missions().iter().zip(&fleet.drones).all(|(m, d)| {
                !d.enabled || matches!(m.phase(), rpf_station::Phase::Done | rpf_station::Phase::Refused(_))
            }),
            setpoints: self.setpoints,
            events: self.events,
        })
    }
}

/// The summary's plot of `log` over `fleet`'s arena as an SVG document: what it shows is
/// the station's ([`FlightLog::trajectories`]), drawing it is rpf-plot's; each drone keeps
/// the colour of its place in the fleet.
fn trajectories_svg(log: &FlightLog, fleet: &Fleet) -> Result<String, rpf_plot::PlotError> {
    let t = log.trajectories(fleet);
    let tracks = t
        .drones
        .iter()
        .map(|d| rpf_plot::Track {
            color: d.index,
            path: d.path,
            start: Some(d.start),
            name: Some(d.name),
            goals: d.goals,
        })
        .collect();
    rpf_plot::arena_svg(&rpf_plot::ArenaPlot {
        title: &t.title,
        arena: t.arena,
        fence: (t.fence.min(), t.fence.max()),
        obstacles: t.obstacles,
        tracks,
    })
}

#[cfg(test)]
mod tests {
    use rpf_plot::{FENCE, PALETTE, Rgb};
    use rpf_station::{Phase, Vec3};

    use super::*;

    fn hex(c: Rgb) -> String {
        format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
    }

    #[test]
    fn the_plot_draws_each_enabled_drone_in_the_colour_of_its_place_and_the_fence() {
        let text = include_str!("../../examples/fleets/two-rooms.toml");
        let mut fleet = rpf_station::check_str(text, "two-rooms.toml").fleet.expect("the example flies");
        fleet.drones[1].enabled = false;
        let n = fleet.drones.len();
        let mut log = FlightLog::new(&fleet);
        for k in 0..5 {
            let positions: Vec<_> = fleet
                .drones
                .iter()
                .map(|d| Some(Vec3::new(d.start.x + 0.1 * f64::from(k), d.start.y, 1.0)))
                .collect();
            log.observe(f64::from(k) * 0.1, &positions, &vec![Phase::Flying; n], &vec![0; n]);
        }
        let svg = trajectories_svg(&log, &fleet).unwrap();
        let polylines =
            |c: Rgb| svg.lines().filter(|l| l.starts_with("<polyline") && l.contains(&hex(c))).count();
        for (i, d) in fleet.drones.iter().enumerate() {
            let (paths, label) = (polylines(PALETTE[i % PALETTE.len()]), format!(">\n{}\n</text>", d.name));
            assert_eq!(
                (paths, svg.contains(&label)),
                if d.enabled { (1, true) } else { (0, false) },
                "{}",
                d.name
            );
        }
        assert_eq!(polylines(FENCE), 1, "the geofence");
    }
}
