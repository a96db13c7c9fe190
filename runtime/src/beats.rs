//! The timeline's beats as the station loop takes them: a mocap frame, then what it caused
//! sent before the frame is shown and recorded (the datagram-to-CRTP path is the
//! tightest); a planner tick, with the loop's own watch over its ticks and the injected
//! faults of a dry run around it.

use rpf_mocap::PoseFrame;
use rpf_station::BodySample;

use crate::Station;
use crate::record::RecordItem;

impl Station {
    pub(crate) fn on_frame(&mut self, t: f64, frame: PoseFrame) {
        self.frames += 1;
        self.received = frame.received;
        let bodies = frame.bodies.iter().map(|b| BodySample {
            id: b.id,
            name: b.name.as_deref(),
            position: b.position,
            orientation: b.orientation,
            valid: b.valid,
        });
        self.flight.handle_frame(t, bodies);
        self.pump();
        if let Some(live) = &self.live {
            live.view.frame(self.clock.now(), &frame);
        }
        if let Some(r) = &self.records {
            r.send(RecordItem::Frame(frame));
        }
    }

    pub(crate) async fn on_tick(&mut self, t: f64) {
        self.watch_tick(t);
        self.inject_stalls(t).await;
        self.inject_panics(t);
        self.flight.tick(t);
        if let Some(r) = &self.records {
            r.send(RecordItem::Tick { t, frames: self.frames });
        }
        self.ticks_run += 1;
        self.pump();
        self.output.tick(t, &self.flight);
        if let Some(live) = &mut self.live {
            live.view.tick(self.clock.now(), t, &self.flight);
        }
    }

    /// Fires the injected panics that are due (`rpf sim --panic-task`).
    fn inject_panics(&mut self, t: f64) {
        let drones = &mut self.drones;
        self.panic_tasks.retain(|&(i, at)| {
            if t < at {
                return true;
            }
            if let Some(Some(d)) = drones.get_mut(i)
                && let Some(trigger) = d.inject_panic.take()
            {
                let _ = trigger.send(());
            }
            false
        });
    }
}
