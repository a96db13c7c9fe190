//! The station loop on a recording's timeline (`rpf replay`): recorded frames and ticks at
//! their recorded station times, sped up or not, with the live loop's link reports and
//! signals in between.

use std::collections::VecDeque;

use rpf_mocap::PoseFrame;
use rpf_station::duration::{MAX_SECONDS, bounded};
use tokio::sync::mpsc;
use tokio::time::Instant;

use super::{Signal, Station};

/// A replay's timeline: station time of a recorded receive time, and the playback speed.
#[derive(Clone, Copy)]
pub(super) struct ReplayClock {
    pub(super) origin: std::time::Duration,
    pub(super) recorded_speed: f64,
    pub(super) start_t: f64,
    pub(super) speed: f64,
}

impl Station {
    pub(super) async fn run_replay(
        &mut self,
        mut frames: VecDeque<PoseFrame>,
        clock: ReplayClock,
        recorded_ticks: Vec<f64>,
        period: f64,
        signals: &mut mpsc::UnboundedReceiver<Signal>,
    ) {
        let ReplayClock { origin, recorded_speed, start_t, speed } = clock;
        let real_start = Instant::now();
        let now = move || start_t + real_start.elapsed().as_secs_f64() * speed;
        let at = move |t: f64| real_start + bounded((t - start_t) / speed, 0.0, MAX_SECONDS);
        let mut recorded = recorded_ticks.into_iter().filter(|&t| t >= start_t).peekable();
        let mut grid = start_t;
        let mut ended = false;
        loop {
            self.pump();
            if self.flight.finished() {
                return;
            }
            let frame_t =
                frames.front().map(|f| f.received.saturating_sub(origin).as_secs_f64() * recorded_speed);
            let tick_t = match recorded.peek() {
                Some(&t) => t,
                None => grid,
            };
            if frame_t.is_none() && !ended {
                // The recording is over: whatever still flies lands.
                ended = true;
                self.output.event(now(), "end of the recording: landing every drone");
                self.flight.stop(tick_t);
            }
            let (t, is_frame) = match frame_t {
                Some(f) if f <= tick_t => (f, true),
                _ => (tick_t, false),
            };
            tokio::select! {
                () = tokio::time::sleep_until(at(t)) => {
                    if is_frame {
                        if let Some(frame) = frames.pop_front() {
                            self.on_frame(t, frame);
                        }
                    } else {
                        self.on_tick(t);
                        if recorded.peek() == Some(&t) {
                            recorded.next();
                        }
                        grid = t + period;
                    }
                }
                Some((i, report)) = self.reports.recv() => self.on_report(now(), i, report),
                Some(Signal::Stop) = signals.recv() => self.on_signal(now()),
            }
        }
    }
}
