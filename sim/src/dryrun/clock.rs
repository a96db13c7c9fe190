//! The dry run's clock: one for the simulated Motive, the radios, the drones' firmware and
//! the station, which follows the system clock but stands still while the machine stalls.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use crate::loopback::connection::ClockFn;

/// The largest step the dry run's clock takes between two readings, s of simulated time.
/// Every part of the world reads the clock at least every frame (a millisecond or less of
/// real time), so a longer gap means the machine stalled: the world stands still for it
/// instead of jumping ahead, and no stall shows as a Motive gap (`pose_stale_s`, 0.1 s), a
/// late setpoint (the firmware's 0.5 s watchdog) or a late tick.
pub const MAX_CLOCK_STEP_S: f64 = 0.05;

/// The clock of the dry run's world, shared by the simulated Motive, the radios, the
/// drones' firmware and the station: time since the UNIX epoch like the system clock, and
/// advancing with it, except that it takes no step longer than [`MAX_CLOCK_STEP_S`] of
/// simulated time. A sped-up run maps a real millisecond to `speed` simulated ones, so the
/// hundred milliseconds a busy, shared machine sometimes freezes a process for would
/// otherwise be two simulated seconds in which every drone lost its poses and setpoints.
#[derive(Clone)]
pub struct DryRunClock(Option<Arc<Mutex<ClockState>>>);

struct ClockState {
    real: std::time::Instant,
    time: Duration,
    max_step: Duration,
}

impl DryRunClock {
    /// A clock for a world `speed` times faster than real time (positive and finite).
    pub fn new(speed: f64) -> Self {
        let max_step =
            Duration::try_from_secs_f64(MAX_CLOCK_STEP_S / speed).unwrap_or(Duration::from_millis(50));
        let state = ClockState { real: std::time::Instant::now(), time: rpf_mocap::now(), max_step };
        DryRunClock(Some(Arc::new(Mutex::new(state))))
    }

    /// The system clock itself, stalls and all (`rpf sim --bench`, whose latency probe
    /// compares receive times with the system clock).
    pub fn system() -> Self {
        DryRunClock(None)
    }

    /// The time now, since the UNIX epoch; never goes backwards.
    pub fn now(&self) -> Duration {
        let Some(state) = &self.0 else { return rpf_mocap::now() };
        let mut s = state.lock().unwrap_or_else(|p| p.into_inner());
        let real = std::time::Instant::now();
        let step = real.saturating_duration_since(s.real).min(s.max_step);
        s.real = real;
        s.time = s.time.saturating_add(step);
        s.time
    }

    /// Waits until `at` simulated seconds have passed since `start` (a reading of this
    /// clock) in a world `speed` times faster than real time.
    pub async fn sleep_until(&self, start: Duration, at: f64, speed: f64) {
        loop {
            let passed = self.now().saturating_sub(start).as_secs_f64() * speed;
            if passed >= at {
                return;
            }
            let wait = Duration::try_from_secs_f64((at - passed) / speed).unwrap_or(Duration::MAX);
            tokio::time::sleep(wait).await;
        }
    }

    /// The clock for the NatNet client, the simulated Motive and the station.
    pub fn mocap(&self) -> rpf_mocap::Clock {
        let clock = self.clone();
        rpf_mocap::Clock::from_fn(move || clock.now())
    }

    /// The clock for the loopback radios.
    pub fn radio(&self) -> ClockFn {
        let clock = self.clone();
        Arc::new(move || clock.now())
    }
}
