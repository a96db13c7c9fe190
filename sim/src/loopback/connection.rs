//! The async adapter: a crazyflie-link connection (rpf-link's [`ChannelConnection`]) whose
//! far end is a [`SimFirmware`] behind a shared [`RadioModel`], for
//! `Crazyflie::connect_from_link`.
//!
//! One tokio task per drone runs a bounded driver loop: take packets from crazyflie-lib,
//! book them on the radio, hand them to the firmware when they arrive, book the firmware's
//! answers and log samples, and deliver those to crazyflie-lib when they arrive. Time is
//! tokio's clock (so tests may pause it), measured from the connection's creation, which
//! is the simulated drone's boot. A radio made [`LoopbackRadio::with_speed`] runs its drones'
//! firmware and its own airtime that many times faster than tokio's clock (a sped-up dry
//! run): a packet takes the same share of a simulated second as of a real one, so a
//! sped-up flight loads its radio as the real-time one does.

use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use crazyflie_lib::crazyflie_link::{self, ConnectionStatus, Packet, RadioLinkStatistics};
use rpf_link::channel::{ChannelConnection, DriverEnds, channels};
use tokio::sync::watch;
use tokio::time::Instant;

use super::radio::{Direction, RadioConfig, RadioModel, RadioStats};
use crate::crazyflie::firmware::SimFirmware;

/// How long without any delivered packet before the link is declared lost, as
/// crazyflie-link's default `timeout` (1000 ms without an ack).
pub const LINK_TIMEOUT: Duration = Duration::from_millis(1000);

/// Where a loopback radio reads the time: as time since some epoch, never going backwards.
/// A dry run passes its simulated world's clock, which stands still while the machine
/// stalls ([`LoopbackRadio::with_clock`]).
pub type ClockFn = Arc<dyn Fn() -> Duration + Send + Sync>;

/// One simulated Crazyradio shared by several loopback drones.
#[derive(Clone)]
pub struct LoopbackRadio {
    model: Arc<Mutex<RadioModel>>,
    clock: Clock,
}

/// A radio's time source and speed: tokio's clock by default, so tests may pause it.
#[derive(Clone)]
struct Clock {
    epoch: Instant,
    source: Option<(ClockFn, Duration)>,
    speed: f64,
}

impl Clock {
    /// Source time since the radio's creation, unscaled.
    fn raw(&self) -> Duration {
        match &self.source {
            Some((f, base)) => f().saturating_sub(*base),
            None => self.epoch.elapsed(),
        }
    }

    /// Simulated time since raw time `start`.
    fn since(&self, start: Duration) -> Duration {
        faster(self.raw().saturating_sub(start), self.speed)
    }

    /// The tokio instant at which [`Self::since`]`(start)` reaches `at`, as the clock runs
    /// now; a year ahead (never, for a simulation) if it cannot be told. Computed anew after
    /// every wake-up, so a source that stood still moves it on.
    fn instant(&self, start: Duration, at: Duration) -> Instant {
        const FAR: Duration = Duration::from_secs(86_400 * 365);
        let ahead = at.saturating_sub(self.since(start));
        let real = if self.speed == 1.0 {
            ahead
        } else {
            Duration::try_from_secs_f64(ahead.as_secs_f64() / self.speed).unwrap_or(FAR)
        };
        Instant::now().checked_add(real).unwrap_or_else(|| Instant::now() + FAR)
    }
}

impl LoopbackRadio {
    /// A radio with the given airtime model.
    pub fn new(config: RadioConfig) -> Self {
        let clock = Clock { epoch: Instant::now(), source: None, speed: 1.0 };
        Self { model: Arc::new(Mutex::new(RadioModel::new(config))), clock }
    }

    /// The drones this radio connects run their firmware, and the radio its airtime,
    /// latency and link timeout, `speed` times faster than real time (positive and finite;
    /// anything else is taken as 1).
    pub fn with_speed(mut self, speed: f64) -> Self {
        self.clock.speed = if speed.is_finite() && speed > 0.0 { speed } else { 1.0 };
        self
    }

    /// The radio and its drones read `clock` instead of tokio's (then scaled by the speed):
    /// a dry run's world shares one clock, so its simulated Motive, radios and drones agree
    /// on the time, and a stall of the machine stops them all alike.
    pub fn with_clock(mut self, clock: ClockFn) -> Self {
        let base = clock();
        self.clock.source = Some((clock, base));
        self
    }

    fn model(&self) -> MutexGuard<'_, RadioModel> {
        // A panic while holding the lock leaves the plain counters usable.
        self.model.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The radio's clock: simulated time since its creation.
    fn now(&self) -> Duration {
        self.clock.since(Duration::ZERO)
    }

    /// The radio's statistics now.
    pub fn stats(&self) -> RadioStats {
        let now = self.now();
        self.model().stats(now)
    }

    /// Powers on `firmware` behind this radio and opens a connection to it. Call inside a
    /// tokio runtime: the driver task is spawned here.
    pub fn connect(&self, firmware: SimFirmware) -> (crazyflie_link::Connection, LoopbackDrone) {
        let firmware = Arc::new(Mutex::new(firmware));
        let boot = self.clock.raw();
        let (ends, connection_ends) = channels(ConnectionStatus::Connected);
        let (power_tx, power_rx) = watch::channel(true);
        let (stall_tx, stall_rx) = watch::channel(None);
        let driver = Driver {
            radio: self.clone(),
            firmware: firmware.clone(),
            boot,
            ends,
            power: power_rx,
            stall: stall_rx,
        };
        let task = tokio::spawn(driver.run());
        let radio = self.clone();
        let statistics = Box::new(move || {
            let s = radio.stats();
            RadioLinkStatistics {
                link_quality: s.link_quality,
                uplink_rate: s.uplink_rate,
                downlink_rate: s.downlink_rate,
                radio_send_rate: s.radio_send_rate,
                avg_retries: s.avg_retries,
                power_detector_rate: 0.0,
                rssi: None,
            }
        });
        let connection = ChannelConnection::new(connection_ends, task, statistics);
        let drone = LoopbackDrone {
            firmware,
            power: Arc::new(power_tx),
            stall: Arc::new(stall_tx),
            boot,
            clock: self.clock.clone(),
        };
        (crazyflie_link::Connection::new(Box::new(connection)), drone)
    }
}

/// The test's and simulator's handle on a loopback drone.
#[derive(Clone)]
pub struct LoopbackDrone {
    firmware: Arc<Mutex<SimFirmware>>,
    power: Arc<watch::Sender<bool>>,
    /// Until when (simulated time since boot) the link carries nothing.
    stall: Arc<watch::Sender<Option<Duration>>>,
    boot: Duration,
    clock: Clock,
}

impl LoopbackDrone {
    /// Runs `f` on the simulated firmware, its drone brought up to the present first
    /// (the driver only advances it when packets or log samples are due).
    pub fn with<R>(&self, f: impl FnOnce(&mut SimFirmware) -> R) -> R {
        let mut fw = self.firmware.lock().unwrap_or_else(|p| p.into_inner());
        fw.drone_mut().advance(self.clock.since(self.boot));
        f(&mut fw)
    }

    /// Cuts the drone's power: it stops answering, and the link reports itself
    /// disconnected after [`LINK_TIMEOUT`], as a radio link does.
    pub fn power_off(&self) {
        let _ = self.power.send(false);
    }

    /// Stalls the link for `duration` of simulated time from now (a jammed channel): no
    /// packet gets through either way, while the firmware flies on. What the host sends
    /// meanwhile waits and goes out, in order, when the stall ends, as crazyflie-link
    /// resends a packet until it is acknowledged and queues the rest behind it; what the
    /// firmware sends meanwhile is lost (its transmit queue overflows). The connection
    /// itself stays up: the station opens its radio links with crazyflie-link's `timeout`
    /// above its recovery window (docs/failsafes.md, "Link silent in flight").
    pub fn stall(&self, duration: Duration) {
        let until = self.clock.since(self.boot).saturating_add(duration);
        let _ = self.stall.send(Some(until));
    }
}

struct Driver {
    radio: LoopbackRadio,
    firmware: Arc<Mutex<SimFirmware>>,
    boot: Duration,
    ends: DriverEnds,
    power: watch::Receiver<bool>,
    stall: watch::Receiver<Option<Duration>>,
}

impl Driver {
    async fn run(mut self) {
        let mut uplink: std::collections::VecDeque<(Duration, Vec<u8>)> = Default::default();
        let mut downlink: std::collections::VecDeque<(Duration, Vec<u8>)> = Default::default();
        let mut power_switch = true;
        let mut stall_switch = true;
        // What the host sent during a stall, sent when it ends.
        let mut held: std::collections::VecDeque<Vec<u8>> = Default::default();
        let reason = loop {
            if !*self.power.borrow() {
                let off = self.radio.clock.since(self.boot);
                while self.radio.clock.since(self.boot) < off + LINK_TIMEOUT {
                    tokio::time::sleep_until(self.radio.clock.instant(self.boot, off + LINK_TIMEOUT)).await;
                }
                break format!(
                    "no acknowledgement for {} ms: the simulated Crazyflie is off",
                    LINK_TIMEOUT.as_millis()
                );
            }
            let now = self.radio.clock.since(self.boot);
            let radio_now = self.radio.now();
            let stalled_until = (*self.stall.borrow()).filter(|until| now < *until);
            if stalled_until.is_none() {
                // After a stall, crazyflie-link sends what waited in order, one packet each
                // time the radio is free (it drops none), sharing the radio with the other
                // drones' links.
                while !held.is_empty() && self.radio.model().free_at() <= radio_now {
                    if let Some(bytes) = held.pop_front()
                        && let Some(at) = self.radio.model().transmit(radio_now, Direction::Up)
                    {
                        uplink.push_back((at, bytes));
                    }
                }
            }
            // Deliver what has arrived, run the firmware, book its answers.
            {
                let mut fw = self.firmware.lock().unwrap_or_else(|p| p.into_inner());
                while uplink.front().is_some_and(|(at, _)| *at <= radio_now) {
                    if let Some((_, bytes)) = uplink.pop_front() {
                        fw.handle_packet(now, &bytes);
                    }
                }
                fw.handle_timeout(now);
                while let Some(bytes) = fw.poll_transmit() {
                    if stalled_until.is_some() {
                        continue;
                    }
                    if let Some(at) = self.radio.model().transmit(radio_now, Direction::Down) {
                        downlink.push_back((at, bytes));
                    }
                }
            }
            while downlink.front().is_some_and(|(at, _)| *at <= radio_now) {
                if let Some((_, bytes)) = downlink.pop_front()
                    && stalled_until.is_none()
                    && !bytes.is_empty()
                    && self.ends.down.send(Packet::from(bytes)).is_err()
                {
                    return self.finish("closed by the host".into());
                }
            }
            let firmware_due = self.firmware.lock().unwrap_or_else(|p| p.into_inner()).poll_timeout();
            let next = [
                uplink.front().map(|(at, _)| self.radio.clock.instant(Duration::ZERO, *at)),
                downlink.front().map(|(at, _)| self.radio.clock.instant(Duration::ZERO, *at)),
                firmware_due.map(|at| self.radio.clock.instant(self.boot, at)),
                stalled_until.map(|at| self.radio.clock.instant(self.boot, at)),
                (!held.is_empty() && stalled_until.is_none())
                    .then(|| self.radio.clock.instant(Duration::ZERO, self.radio.model().free_at())),
            ]
            .into_iter()
            .flatten()
            .min();
            // Biased: at one instant, the same order every run (a dry run is deterministic).
            tokio::select! {
                biased;
                packet = self.ends.up.recv() => match packet {
                    // During a stall, and after it until what waited has gone, behind the rest.
                    Some(bytes) if stalled_until.is_some() || !held.is_empty() => held.push_back(bytes),
                    Some(bytes) => {
                        let radio_now = self.radio.now();
                        if let Some(at) = self.radio.model().transmit(radio_now, Direction::Up) {
                            uplink.push_back((at, bytes));
                        }
                    }
                    None => break "closed by the host".to_owned(),
                },
                _ = sleep_until(next) => {}
                // With every `LoopbackDrone` handle dropped nobody can cut the power; stop
                // watching, or the closed channel would wake this loop forever.
                changed = self.power.changed(), if power_switch => power_switch = changed.is_ok(),
                changed = self.stall.changed(), if stall_switch => stall_switch = changed.is_ok(),
            }
        };
        self.finish(reason);
    }

    fn finish(self, reason: String) {
        let _ = self.ends.status.send(ConnectionStatus::Disconnected(reason));
    }
}

/// Tokio's `elapsed` on a clock `speed` times faster (saturating: a clock cannot overflow);
/// exact at 1, where a float round trip could come out a nanosecond short of a deadline.
fn faster(elapsed: Duration, speed: f64) -> Duration {
    if speed == 1.0 {
        return elapsed;
    }
    Duration::try_from_secs_f64(elapsed.as_secs_f64() * speed).unwrap_or(Duration::MAX)
}

async fn sleep_until(at: Option<Instant>) {
    match at {
        Some(at) => tokio::time::sleep_until(at).await,
        None => std::future::pending().await,
    }
}
