//! How the station loop stops a flight on its own account: the operator's signals, and its
//! own ticks when they come too late for the drones' firmware (docs/failsafes.md).

use rpf_station::duration::{MAX_SECONDS, bounded};

use crate::record::RecordItem;
use crate::{Station, StopSignal, tick_watch};

impl Station {
    /// Measures the gap since the last tick (docs/failsafes.md, "The station loop stalls"):
    /// a late tick is counted and told; a stall as long as the firmware's watchdog, or a run
    /// of late ticks, while drones were streamed setpoints lands the fleet.
    pub(crate) fn watch_tick(&mut self, t: f64) {
        let streaming = self.flight.actions().iter().any(|a| a.setpoint().is_some());
        let (gap, landing) = match self.ticks.tick(t, streaming) {
            tick_watch::TickVerdict::OnTime | tick_watch::TickVerdict::Late { tell: false, .. } => return,
            tick_watch::TickVerdict::Late { gap, tell: true } => (gap, None),
            tick_watch::TickVerdict::Stalled { gap } => {
                (gap, Some("the drones went without a setpoint as long as their firmware's watchdog allows"))
            }
            tick_watch::TickVerdict::Slow { gap } => (gap, Some("the station cannot keep its tick rate")),
        };
        let period = self.period;
        let late = self.ticks.late;
        let mut text = format!(
            "station loop: tick {gap:.2} s after the last one (period {period:.2} s; {late} late tick{} so far)",
            if late == 1 { "" } else { "s" }
        );
        if let Some(why) = landing {
            text = format!("{text}: {why}: landing every drone");
        }
        if let Some(r) = &self.records {
            r.send(RecordItem::Event { t, kind: "station", drone: None, text: text.clone() });
        }
        self.tell(t, rpf_live::LogLevel::Warning, &text);
        if landing.is_some() {
            self.flight.stop(t);
        }
    }

    /// Stalls the loop as a blocked write would, at the injected times (`rpf sim
    /// --stall-loop`): the loop awaits, so nothing else it would do happens meanwhile.
    pub(crate) async fn inject_stalls(&mut self, t: f64) {
        let mut due = 0.0;
        self.stalls.retain(|&(at, seconds)| {
            if t < at {
                return true;
            }
            due += seconds;
            false
        });
        if due > 0.0 {
            tokio::time::sleep(bounded(due / self.speed, 0.0, MAX_SECONDS)).await;
        }
    }

    /// Ctrl-C, SIGTERM, SIGHUP or SIGQUIT: the flight's to decide (the first lands every
    /// drone, the next is the emergency stop); what it decided is carried out at once.
    pub(crate) fn on_signal(&mut self, t: f64, signal: StopSignal) {
        self.flight.handle_signal(t, signal);
        self.pump();
    }
}
