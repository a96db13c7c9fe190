//! The end of a run: the drone tasks closed, the recording finished (on the wall clock,
//! bounded), the summary, the plot and the station's own health gathered into the
//! [`Outcome`].

use std::time::Duration;

use rpf_station::Fleet;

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
        for (i, m) in self.flight.missions().iter().enumerate() {
            self.phases[i] = m.phase();
        }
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
        let mut summary = self.log.summary(&self.phases);
        summary.recording = recording.as_ref().map(|p| p.display().to_string());
        summary.recorded = recorded;
        let svg = match self.log.trajectories_svg(fleet) {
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
            signal: self.stopped_by,
            stopped: self.stops > 0,
            emergency: self.flight.emergency(),
            on_the_ground: self.flight.missions().iter().zip(&fleet.drones).all(|(m, d)| {
                !d.enabled || matches!(m.phase(), rpf_station::Phase::Done | rpf_station::Phase::Refused(_))
            }),
            setpoints: self.setpoints,
            events: self.events,
        })
    }
}
