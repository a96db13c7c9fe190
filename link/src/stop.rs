//! An emergency stop that counts only when the drone says so, sans-IO.
//!
//! Sending a stop is not stopping: a packet can be lost (UDP does not retransmit; a radio
//! gives up after its retries), and a drone can ignore the port it came by (the supervisor
//! port does not exist before protocol 12). So the stop is confirmed by the drone's own
//! `supervisor.info` (locked, 0x0040, which the firmware enters from an emergency stop; or
//! its motors no longer allowed to run, can-fly 0x0008 clear), and until then it is sent
//! again by the next means the release has ([`StopMeans::of`]) every
//! [`StopConfig::retry_after`]. Once every means has been tried without a confirmation the
//! stop is reported unconfirmed, once, and it goes on being retried: the operator is told
//! what the drone reports, never that motors are off because a packet went out.

use std::time::Duration;

use crate::compat::FirmwareInfo;
use crate::telemetry::Telemetry;

/// A way to stop a drone's motors; a release has several ([`StopMeans::of`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopMeans {
    /// The supervisor port's emergency stop (port 9 ch 1 `[0x03]`, protocol 12 on).
    SupervisorPort,
    /// The localization port's emergency stop (port 6 ch 1 type 3), in every release.
    LocalizationPort,
    /// The param `stabilizer.stop` set to 1, in every release.
    Param,
}

/// The means of a drone on protocol 12 or later, in the order they are tried.
pub const SUPERVISOR_PORT_MEANS: &[StopMeans] =
    &[StopMeans::SupervisorPort, StopMeans::LocalizationPort, StopMeans::Param];
/// The means of a drone before protocol 12, which has no supervisor port.
pub const LEGACY_MEANS: &[StopMeans] = &[StopMeans::LocalizationPort, StopMeans::Param];

impl StopMeans {
    /// The means a drone with `firmware` has, in the order they are tried.
    pub fn of(firmware: &FirmwareInfo) -> &'static [StopMeans] {
        if firmware.has_supervisor_port() { SUPERVISOR_PORT_MEANS } else { LEGACY_MEANS }
    }

    /// How the operator is told which means was used.
    pub fn label(self) -> &'static str {
        match self {
            StopMeans::SupervisorPort => "the supervisor port",
            StopMeans::LocalizationPort => "the localization port",
            StopMeans::Param => "the param stabilizer.stop",
        }
    }
}

/// Settings of the confirmation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StopConfig {
    /// The means to try, in order.
    pub means: &'static [StopMeans],
    /// How long a stop waits for the drone's word before the next means is tried: three
    /// telemetry samples at the station's 10 Hz, so one lost sample does not count as a
    /// refusal.
    pub retry_after: Duration,
}

impl Default for StopConfig {
    fn default() -> Self {
        Self { means: SUPERVISOR_PORT_MEANS, retry_after: Duration::from_millis(300) }
    }
}

/// What the drone said of the stop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopOutcome {
    /// It reports its motors stopped (locked, or no longer allowed to run).
    Confirmed {
        /// The means sent last before its report.
        means: StopMeans,
        /// How long after the first stop it reported it.
        after: Duration,
        /// It reports itself locked (the firmware's state after an emergency stop).
        locked: bool,
    },
    /// Every means was tried and it still reports its motors allowed to run; the stop goes
    /// on being retried.
    Unconfirmed {
        /// The `supervisor.info` it last reported.
        supervisor_bits: u16,
    },
}

/// One drone's emergency stop, from the first request to the drone's word.
#[derive(Clone, Debug)]
pub struct StopConfirmation {
    config: StopConfig,
    started: Duration,
    /// Index into `config.means` of the means sent last.
    tried: usize,
    sent_at: Duration,
    pending: Option<StopMeans>,
    outcome: Option<StopOutcome>,
    reported: bool,
    last_bits: u16,
}

impl StopConfirmation {
    /// A stop asked for at `now`: its first means is due at once.
    pub fn new(config: StopConfig, now: Duration) -> Self {
        let first = config.means.first().copied();
        Self {
            config,
            started: now,
            tried: 0,
            sent_at: now,
            pending: first,
            outcome: None,
            reported: false,
            last_bits: 0,
        }
    }

    /// Whether the drone has confirmed the stop.
    pub fn confirmed(&self) -> bool {
        matches!(self.outcome, Some(StopOutcome::Confirmed { .. }))
    }

    /// A telemetry sample arrived at `now`.
    pub fn handle_telemetry(&mut self, now: Duration, sample: &Telemetry) {
        if self.confirmed() {
            return;
        }
        self.last_bits = sample.supervisor_bits;
        let supervisor = sample.supervisor();
        if supervisor.locked || !supervisor.can_fly {
            let means = self.config.means.get(self.tried).copied().unwrap_or(StopMeans::SupervisorPort);
            let after = now.saturating_sub(self.started);
            self.outcome = Some(StopOutcome::Confirmed { means, after, locked: supervisor.locked });
            self.reported = false;
            self.pending = None;
        }
    }

    /// Time passed: an unconfirmed stop is sent again by the next means.
    pub fn handle_timeout(&mut self, now: Duration) {
        if self.confirmed() || now < self.sent_at.saturating_add(self.config.retry_after) {
            return;
        }
        let n = self.config.means.len();
        if n == 0 {
            return;
        }
        if self.tried + 1 >= n && self.outcome.is_none() {
            self.outcome = Some(StopOutcome::Unconfirmed { supervisor_bits: self.last_bits });
        }
        self.tried = (self.tried + 1) % n;
        self.pending = Some(self.config.means[self.tried]);
        self.sent_at = now;
    }

    /// The means to send now, if one is due.
    pub fn poll_send(&mut self) -> Option<StopMeans> {
        self.pending.take()
    }

    /// What the drone said, once (a confirmation after an unconfirmed report is reported
    /// too).
    pub fn poll_outcome(&mut self) -> Option<StopOutcome> {
        if self.reported {
            return None;
        }
        let outcome = self.outcome?;
        self.reported = true;
        Some(outcome)
    }

    /// When [`StopConfirmation::handle_timeout`] next has work.
    pub fn poll_timeout(&self) -> Option<Duration> {
        (!self.confirmed()).then(|| self.sent_at.saturating_add(self.config.retry_after))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codec::supervisor_bits as b;

    fn ms(t: u64) -> Duration {
        Duration::from_millis(t)
    }

    fn sample(bits: u16) -> Telemetry {
        Telemetry {
            timestamp_ms: 0,
            battery_v: 4.0,
            power_state: 0,
            supervisor_bits: bits,
            estimate_m: [0.0; 3],
            position_variance_m2: [0.0; 3],
        }
    }

    const FLYING: u16 = b::IS_ARMED | b::IS_AUTO_ARMED | b::CAN_FLY | b::IS_FLYING;

    #[test]
    fn a_stop_the_drone_reports_is_confirmed_by_its_word_only() {
        let mut s = StopConfirmation::new(StopConfig::default(), ms(1000));
        assert_eq!(s.poll_send(), Some(StopMeans::SupervisorPort));
        assert_eq!(s.poll_send(), None);
        s.handle_telemetry(ms(1100), &sample(FLYING));
        assert_eq!(s.poll_outcome(), None, "sent is not stopped");
        s.handle_telemetry(ms(1200), &sample(b::IS_AUTO_ARMED | b::IS_LOCKED));
        let outcome = s.poll_outcome();
        let confirmed =
            StopOutcome::Confirmed { means: StopMeans::SupervisorPort, after: ms(200), locked: true };
        assert_eq!(outcome, Some(confirmed));
        assert_eq!(s.poll_outcome(), None, "reported once");
        s.handle_timeout(ms(5000));
        assert_eq!((s.poll_send(), s.poll_timeout()), (None, None), "nothing more to do");
    }

    #[test]
    fn an_ignored_stop_is_retried_by_each_means_then_reported_unconfirmed_and_retried_on() {
        let mut s = StopConfirmation::new(StopConfig::default(), ms(0));
        let mut sent = vec![s.poll_send().unwrap()];
        let mut t = 0;
        while s.poll_outcome().is_none() {
            s.handle_telemetry(ms(t), &sample(FLYING));
            t += 100;
            s.handle_timeout(ms(t));
            sent.extend(s.poll_send());
            assert!(t < 2000, "{sent:?}");
        }
        assert_eq!(
            sent,
            [
                StopMeans::SupervisorPort,
                StopMeans::LocalizationPort,
                StopMeans::Param,
                StopMeans::SupervisorPort
            ]
        );
        assert_eq!(t, 900, "after every means had its 300 ms");
        // It goes on, and a late confirmation is still reported.
        s.handle_timeout(ms(1200));
        assert_eq!(s.poll_send(), Some(StopMeans::LocalizationPort));
        s.handle_telemetry(ms(1250), &sample(b::IS_AUTO_ARMED));
        assert!(matches!(
            s.poll_outcome(),
            Some(StopOutcome::Confirmed { means: StopMeans::LocalizationPort, locked: false, .. })
        ));
    }

    #[test]
    fn a_release_without_the_supervisor_port_is_stopped_by_its_own_ports() {
        let legacy = FirmwareInfo { protocol: 10, release: Some("2025.09".into()) };
        let config = StopConfig { means: StopMeans::of(&legacy), ..StopConfig::default() };
        let mut s = StopConfirmation::new(config, ms(0));
        assert_eq!(s.poll_send(), Some(StopMeans::LocalizationPort));
        s.handle_timeout(ms(300));
        assert_eq!(s.poll_send(), Some(StopMeans::Param));
        s.handle_timeout(ms(600));
        assert_eq!(s.poll_outcome(), Some(StopOutcome::Unconfirmed { supervisor_bits: 0 }));
    }
}
