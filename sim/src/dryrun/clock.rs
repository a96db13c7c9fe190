//! The dry run's clock: simulated time, one for the simulated Motive, the radios, the
//! drones' firmware and the station.
//!
//! A dry run runs on tokio's paused clock (a current-thread runtime started paused), which
//! moves only when every task is waiting on a timer: the time of the next one is then the
//! time now. So the world and the station take as long as the work due at each instant
//! needs, and simulated time never passes because the machine was busy. The same fleet
//! file, seed and flags give the same flight, event for event, on an idle machine or a
//! loaded one, at any `--speed` (the runtime's pacing only decides how much wall time each
//! simulated second takes; it never changes what happens in it).

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use crate::loopback::connection::ClockFn;

/// The clock of the dry run's world, shared by the simulated Motive, the radios, the
/// drones' firmware and the station: time since the UNIX epoch, starting from the system's
/// at the start of the run (so recordings carry real dates), then advancing with tokio's
/// clock, which in a dry run is simulated time.
#[derive(Clone, Debug)]
pub struct DryRunClock(Option<Arc<Simulated>>);

#[derive(Debug)]
struct Simulated {
    epoch: Duration,
    start: tokio::time::Instant,
    /// The last reading, ns since `epoch`: what a thread outside the runtime (which cannot
    /// read tokio's simulated clock) is given.
    last_ns: AtomicU64,
}

impl DryRunClock {
    /// Simulated time: tokio's clock from now on, which a runtime started paused moves only
    /// when all its tasks wait on timers. Call inside the runtime whose clock it is.
    pub fn simulated() -> Self {
        let start = tokio::time::Instant::now();
        DryRunClock(Some(Arc::new(Simulated { epoch: rpf_mocap::now(), start, last_ns: AtomicU64::new(0) })))
    }

    /// The system clock itself, stalls and all (`rpf sim --bench`, whose latency probe
    /// compares receive times with the system clock, and `rpf replay --radio real`).
    pub fn system() -> Self {
        DryRunClock(None)
    }

    /// Whether this clock is simulated time.
    pub fn is_simulated(&self) -> bool {
        self.0.is_some()
    }

    /// The time now, since the UNIX epoch; never goes backwards.
    pub fn now(&self) -> Duration {
        let Some(s) = &self.0 else { return rpf_mocap::now() };
        if tokio::runtime::Handle::try_current().is_err() {
            // Another thread (a recorder's, a live client's): the runtime's last reading.
            return s.epoch.saturating_add(Duration::from_nanos(s.last_ns.load(Ordering::Relaxed)));
        }
        let elapsed = s.start.elapsed();
        let ns = u64::try_from(elapsed.as_nanos()).unwrap_or(u64::MAX);
        s.last_ns.fetch_max(ns, Ordering::Relaxed);
        s.epoch.saturating_add(elapsed)
    }

    /// Waits until `at` seconds of this clock have passed since `start` (a reading of it).
    pub async fn sleep_until(&self, start: Duration, at: f64) {
        loop {
            let passed = self.now().saturating_sub(start).as_secs_f64();
            if passed >= at {
                return;
            }
            tokio::time::sleep(Duration::try_from_secs_f64(at - passed).unwrap_or(Duration::MAX)).await;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test(start_paused = true)]
    async fn simulated_time_moves_only_with_tokio_s_clock() {
        let clock = DryRunClock::simulated();
        let t0 = clock.now();
        // Wall time passes; simulated time does not.
        std::thread::sleep(Duration::from_millis(20));
        assert_eq!(clock.now(), t0);
        tokio::time::sleep(Duration::from_millis(1500)).await;
        assert_eq!(clock.now() - t0, Duration::from_millis(1500));
        // A thread outside the runtime reads the runtime's last reading.
        let other = clock.clone();
        let read = std::thread::spawn(move || other.now()).join().unwrap();
        assert_eq!(read - t0, Duration::from_millis(1500));
    }

    #[tokio::test(start_paused = true)]
    async fn sleep_until_wakes_at_the_simulated_instant() {
        let clock = DryRunClock::simulated();
        let start = clock.now();
        clock.sleep_until(start, 2.25).await;
        assert_eq!(clock.now() - start, Duration::from_millis(2250));
    }
}
