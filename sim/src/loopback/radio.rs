//! A model of one Crazyradio's airtime, shared by every loopback drone on it, so an
//! overloaded radio fails in simulation the way it fails in the lab.
//!
//! Each packet, up or down, takes one radio transaction of `1 / packets_per_second`
//! (a Crazyradio PA manages about 1000 acknowledged transactions a second; downlink data
//! rides on acks, which we count as transactions of their own, a conservative choice).
//! A transaction is lost with probability `loss` and retried, as the Crazyradio and
//! safelink do, up to `max_retries` times; then the packet is dropped. Packets queue
//! for the radio in order; one that would wait longer than `max_queue_delay` is dropped
//! as overload (a real host queue grows instead, until the link times out). Delivery adds
//! `latency` plus a uniform `jitter`, never reordering packets. Deterministic per seed.

use std::collections::VecDeque;
use std::time::Duration;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Radio model settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RadioConfig {
    /// Transactions per second the radio sustains.
    pub packets_per_second: f64,
    /// Probability that one transaction is lost, 0..1.
    pub loss: f64,
    /// Retries of a lost transaction before the packet is dropped.
    pub max_retries: u32,
    /// Longest wait for the radio before a packet is dropped as overload.
    pub max_queue_delay: Duration,
    /// Fixed one-way latency (USB and firmware queues).
    pub latency: Duration,
    /// Extra latency drawn uniformly from `0..jitter`.
    pub jitter: Duration,
    /// Seed of the loss and jitter draws.
    pub seed: u64,
}

impl Default for RadioConfig {
    fn default() -> Self {
        Self {
            packets_per_second: 1000.0,
            loss: 0.0,
            max_retries: 10,
            max_queue_delay: Duration::from_millis(100),
            latency: Duration::from_millis(1),
            jitter: Duration::ZERO,
            seed: 0,
        }
    }
}

/// Which way a packet travels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    /// Station to drone.
    Up,
    /// Drone to station.
    Down,
}

/// Cumulative counters of one radio.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RadioCounters {
    /// Packets offered to the radio.
    pub offered: u64,
    /// Packets delivered.
    pub delivered: u64,
    /// Transactions attempted (first tries and retries).
    pub attempts: u64,
    /// Retries of lost transactions.
    pub retries: u64,
    /// Packets dropped after `max_retries` lost retries.
    pub dropped_lost: u64,
    /// Packets dropped because the radio was booked beyond `max_queue_delay`.
    pub dropped_overload: u64,
}

/// Rates over the last second and the counters, as link statistics report them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RadioStats {
    /// Cumulative counters.
    pub counters: RadioCounters,
    /// Share of transactions acknowledged over the last second (1 when idle).
    pub link_quality: f32,
    /// Delivered uplink packets per second.
    pub uplink_rate: f32,
    /// Delivered downlink packets per second.
    pub downlink_rate: f32,
    /// Transactions per second.
    pub radio_send_rate: f32,
    /// Mean retries per delivered packet over the last second.
    pub avg_retries: f32,
}

#[derive(Clone, Copy, Debug)]
struct Event {
    at: Duration,
    direction: Direction,
    attempts: u32,
    delivered: bool,
}

/// The airtime schedule and loss draws of one radio.
#[derive(Debug)]
pub struct RadioModel {
    config: RadioConfig,
    rng: ChaCha8Rng,
    free_at: Duration,
    last_delivery: Duration,
    counters: RadioCounters,
    recent: VecDeque<Event>,
}

const WINDOW: Duration = Duration::from_secs(1);

impl RadioModel {
    /// An idle radio.
    pub fn new(config: RadioConfig) -> Self {
        Self {
            config,
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            free_at: Duration::ZERO,
            last_delivery: Duration::ZERO,
            counters: RadioCounters::default(),
            recent: VecDeque::new(),
        }
    }

    /// The settings.
    pub fn config(&self) -> &RadioConfig {
        &self.config
    }

    /// When the radio is next free: a packet offered then waits for no other.
    pub fn free_at(&self) -> Duration {
        self.free_at
    }

    /// Books airtime for one packet offered at `now`; returns when it arrives, or `None`
    /// if it is dropped.
    pub fn transmit(&mut self, now: Duration, direction: Direction) -> Option<Duration> {
        self.counters.offered += 1;
        let start = self.free_at.max(now);
        if start - now > self.config.max_queue_delay {
            self.counters.dropped_overload += 1;
            self.record(now, direction, 0, false);
            return None;
        }
        let slot = Duration::from_secs_f64(1.0 / self.config.packets_per_second.max(1e-3));
        let mut attempts = 0;
        let mut acked = false;
        while attempts <= self.config.max_retries {
            attempts += 1;
            if !self.rng.random_bool(self.config.loss.clamp(0.0, 1.0)) {
                acked = true;
                break;
            }
        }
        self.free_at = start + slot * attempts;
        self.counters.attempts += u64::from(attempts);
        self.counters.retries += u64::from(attempts - 1);
        self.record(now, direction, attempts, acked);
        if !acked {
            self.counters.dropped_lost += 1;
            return None;
        }
        self.counters.delivered += 1;
        let jitter = self.config.jitter.mul_f64(self.rng.random::<f64>());
        let at = (self.free_at + self.config.latency + jitter).max(self.last_delivery);
        self.last_delivery = at;
        Some(at)
    }

    fn record(&mut self, now: Duration, direction: Direction, attempts: u32, delivered: bool) {
        self.recent.push_back(Event { at: now, direction, attempts, delivered });
        while self.recent.front().is_some_and(|e| e.at + WINDOW < now) {
            self.recent.pop_front();
        }
    }

    /// Statistics at `now`: counters, and rates over the last second.
    pub fn stats(&self, now: Duration) -> RadioStats {
        let window: Vec<&Event> = self.recent.iter().filter(|e| e.at + WINDOW >= now).collect();
        let attempts: u32 = window.iter().map(|e| e.attempts).sum();
        let acked = window.iter().filter(|e| e.delivered).count() as u32;
        let delivered =
            |d: Direction| window.iter().filter(|e| e.delivered && e.direction == d).count() as f32;
        RadioStats {
            counters: self.counters,
            link_quality: if attempts == 0 { 1.0 } else { acked as f32 / attempts as f32 },
            uplink_rate: delivered(Direction::Up),
            downlink_rate: delivered(Direction::Down),
            radio_send_rate: attempts as f32,
            avg_retries: if acked == 0 {
                0.0
            } else {
                (attempts - acked.min(attempts)) as f32 / acked as f32
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ms(t: u64) -> Duration {
        Duration::from_millis(t)
    }

    #[test]
    fn an_idle_radio_delivers_after_one_slot_and_the_latency() {
        let mut radio = RadioModel::new(RadioConfig::default());
        assert_eq!(radio.transmit(ms(10), Direction::Up), Some(ms(12)));
        let stats = radio.stats(ms(10));
        assert_eq!(stats.link_quality, 1.0);
        assert_eq!(stats.uplink_rate, 1.0);
    }

    #[test]
    fn beyond_the_budget_packets_queue_then_drop() {
        let mut radio = RadioModel::new(RadioConfig { packets_per_second: 100.0, ..Default::default() });
        // 100 pkt/s = 10 ms each; 100 ms of queue holds about ten.
        let outcomes: Vec<_> = (0..20).map(|_| radio.transmit(ms(0), Direction::Up)).collect();
        let delivered = outcomes.iter().filter(|o| o.is_some()).count();
        assert_eq!(delivered, 11);
        assert_eq!(radio.stats(ms(0)).counters.dropped_overload, 9);
        assert_eq!(outcomes[10], Some(ms(111)), "the last one waited its turn");
    }

    #[test]
    fn loss_shows_as_retries_and_link_quality() {
        let mut radio = RadioModel::new(RadioConfig { loss: 0.3, seed: 7, ..Default::default() });
        for i in 0..500 {
            radio.transmit(ms(2 * i), Direction::Up);
        }
        let stats = radio.stats(ms(1000));
        assert!((0.6..0.8).contains(&stats.link_quality), "{}", stats.link_quality);
        assert!(stats.avg_retries > 0.3, "{}", stats.avg_retries);
        assert_eq!(stats.counters.dropped_lost, 0, "ten retries at 30 % loss practically never all fail");
    }

    #[test]
    fn total_loss_drops_after_the_retries() {
        let mut radio = RadioModel::new(RadioConfig { loss: 1.0, ..Default::default() });
        assert_eq!(radio.transmit(ms(0), Direction::Down), None);
        let stats = radio.stats(ms(0));
        assert_eq!(stats.counters.dropped_lost, 1);
        assert_eq!(stats.counters.attempts, 11);
        assert_eq!(stats.link_quality, 0.0);
    }

    #[test]
    fn jitter_never_reorders() {
        let mut radio = RadioModel::new(RadioConfig { jitter: ms(20), seed: 3, ..Default::default() });
        let times: Vec<_> = (0..50).filter_map(|i| radio.transmit(ms(i), Direction::Up)).collect();
        assert!(times.windows(2).all(|w| w[0] <= w[1]));
    }
}
