//! The sans-IO state of a UDP link: when to probe, when to send a keepalive, when the link
//! is lost, and its statistics, from the times datagrams went and came (time passed in).
//!
//! UDP has no acknowledgements, so unlike the radio (which counts acks) the only sign of a
//! live peer is what it sends. The link keeps one by sending a null packet whenever it has
//! sent nothing for [`KEEPALIVE`] — the simulated firmware answers each null packet, as the
//! radio firmware answers each radio packet — and declares the link lost after
//! [`LINK_TIMEOUT`] without a datagram, crazyflie-link's radio timeout.

use std::time::Duration;

/// Silence after which the link is lost: crazyflie-link's default radio `timeout`.
pub const LINK_TIMEOUT: Duration = Duration::from_millis(1000);

/// Longest the link goes without sending; also the width of one statistics window.
pub const KEEPALIVE: Duration = Duration::from_millis(100);

/// Windows in the statistics: one second of [`KEEPALIVE`] windows.
const WINDOWS: usize = 10;

/// What the link should do now.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Due {
    /// Nothing until [`UdpLinkState::poll_timeout`].
    Nothing,
    /// Send a null packet (`0xFF`): the probe before the first answer, a keepalive after.
    Null,
    /// The link is lost, for this reason.
    Lost(String),
}

/// Counts of one [`KEEPALIVE`] window.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct Window {
    /// Which window (time / KEEPALIVE) the counts are of.
    index: u64,
    data_sent: u32,
    sent: u32,
    received: u32,
}

/// One UDP link's timers and counters. Times are since any fixed epoch, never decreasing.
#[derive(Clone, Debug)]
pub struct UdpLinkState {
    last_sent: Option<Duration>,
    last_heard: Option<Duration>,
    opened: Duration,
    /// Why the port refused the last datagram (ICMP port unreachable), until one arrives.
    refused: Option<String>,
    windows: [Window; WINDOWS],
    lost: bool,
}

/// The link's figures over the last second, in crazyflie-link's terms.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UdpStatistics {
    /// Share of the last second's windows in which the peer was heard, 0..=1: the UDP
    /// stand-in for the radio's ack rate.
    pub link_quality: f32,
    /// Data packets sent per second (not counting nulls).
    pub uplink_rate: f32,
    /// Datagrams received per second.
    pub downlink_rate: f32,
    /// Datagrams sent per second, nulls included.
    pub send_rate: f32,
}

impl UdpLinkState {
    /// A link opened at `now`; its first due action is the probe.
    pub fn new(now: Duration) -> Self {
        Self {
            last_sent: None,
            last_heard: None,
            opened: now,
            refused: None,
            windows: [Window::default(); WINDOWS],
            lost: false,
        }
    }

    /// Whether the peer has answered anything yet (the probe, or anything else).
    pub fn answered(&self) -> bool {
        self.last_heard.is_some()
    }

    /// A datagram went out at `now`; `null` for a probe or keepalive.
    pub fn on_sent(&mut self, now: Duration, null: bool) {
        self.last_sent = Some(now);
        let w = self.window(now);
        w.sent = w.sent.saturating_add(1);
        if !null {
            w.data_sent = w.data_sent.saturating_add(1);
        }
    }

    /// A datagram came in at `now`.
    pub fn on_received(&mut self, now: Duration) {
        self.last_heard = Some(now);
        self.refused = None;
        let w = self.window(now);
        w.received = w.received.saturating_add(1);
    }

    /// The OS reported the peer's port closed (ICMP port unreachable) at `now`: kept to
    /// explain a loss, not a loss itself, since a restarting peer may come back in time.
    pub fn on_refused(&mut self, reason: String) {
        self.refused = Some(reason);
    }

    /// Why the peer's port refused datagrams, if it did since the last answer.
    pub fn refused(&self) -> Option<&str> {
        self.refused.as_deref()
    }

    /// When [`UdpLinkState::handle_timeout`] next has something to do; `None` once lost.
    pub fn poll_timeout(&self) -> Option<Duration> {
        if self.lost {
            return None;
        }
        let keepalive = self.last_sent.map_or(self.opened, |t| t.saturating_add(KEEPALIVE));
        let lost = self.last_heard.unwrap_or(self.opened).saturating_add(LINK_TIMEOUT);
        Some(keepalive.min(lost))
    }

    /// What is due at `now`. Before the first answer the probe repeats every [`KEEPALIVE`];
    /// the bound on that wait is the caller's connect timeout, not [`LINK_TIMEOUT`].
    pub fn handle_timeout(&mut self, now: Duration) -> Due {
        if self.lost {
            return Due::Nothing;
        }
        if let Some(heard) = self.last_heard
            && now.saturating_sub(heard) >= LINK_TIMEOUT
        {
            self.lost = true;
            let why = self.refused.as_deref().map_or(String::new(), |r| format!(" ({r})"));
            return Due::Lost(format!("no datagram for {} ms{why}", LINK_TIMEOUT.as_millis()));
        }
        let idle = self.last_sent.is_none_or(|t| now.saturating_sub(t) >= KEEPALIVE);
        if idle { Due::Null } else { Due::Nothing }
    }

    /// The figures over the last second up to `now`.
    pub fn statistics(&self, now: Duration) -> UdpStatistics {
        let current = window_index(now);
        let recent = self
            .windows
            .iter()
            .filter(|w| w.index.saturating_add(WINDOWS as u64) > current && w.index <= current);
        let (mut heard, mut data, mut sent, mut received) = (0u32, 0u32, 0u32, 0u32);
        for w in recent {
            heard += u32::from(w.received > 0);
            data = data.saturating_add(w.data_sent);
            sent = sent.saturating_add(w.sent);
            received = received.saturating_add(w.received);
        }
        // A link younger than a second is judged on the windows it has lived.
        let lived = (current.saturating_sub(window_index(self.opened)) + 1).min(WINDOWS as u64) as f32;
        let per_s = 1.0 / (lived * KEEPALIVE.as_secs_f32());
        UdpStatistics {
            link_quality: heard as f32 / lived,
            uplink_rate: data as f32 * per_s,
            downlink_rate: received as f32 * per_s,
            send_rate: sent as f32 * per_s,
        }
    }

    fn window(&mut self, now: Duration) -> &mut Window {
        let index = window_index(now);
        let slot = &mut self.windows[(index % WINDOWS as u64) as usize];
        if slot.index != index {
            *slot = Window { index, ..Window::default() };
        }
        slot
    }
}

fn window_index(t: Duration) -> u64 {
    u64::try_from(t.as_nanos() / KEEPALIVE.as_nanos()).unwrap_or(u64::MAX)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ms(n: u64) -> Duration {
        Duration::from_millis(n)
    }

    #[test]
    fn probes_until_answered_then_keeps_the_link_alive_when_idle() {
        let mut s = UdpLinkState::new(ms(0));
        assert_eq!(s.poll_timeout(), Some(ms(0)));
        assert_eq!(s.handle_timeout(ms(0)), Due::Null);
        s.on_sent(ms(0), true);
        assert_eq!(s.poll_timeout(), Some(ms(100)));
        assert_eq!(s.handle_timeout(ms(50)), Due::Nothing);
        // Unanswered probes repeat; no loss is declared before the first answer.
        assert_eq!(s.handle_timeout(ms(5000)), Due::Null);
        s.on_sent(ms(5000), true);
        s.on_received(ms(5001));
        assert!(s.answered());
        s.on_sent(ms(5050), false);
        assert_eq!(s.poll_timeout(), Some(ms(5150)));
        assert_eq!(s.handle_timeout(ms(5150)), Due::Null, "idle for 100 ms: a keepalive");
    }

    #[test]
    fn a_second_of_silence_loses_the_link_once_naming_a_refusal() {
        let mut s = UdpLinkState::new(ms(0));
        s.on_sent(ms(0), true);
        s.on_received(ms(10));
        s.on_refused("connection refused".into());
        for t in (100..1010).step_by(100) {
            assert_ne!(s.handle_timeout(ms(t)), Due::Lost(String::new()));
            s.on_sent(ms(t), true);
        }
        assert_eq!(s.poll_timeout(), Some(ms(1010)));
        let Due::Lost(why) = s.handle_timeout(ms(1010)) else { panic!("lost") };
        assert!(why.contains("1000 ms") && why.contains("connection refused"), "{why}");
        assert_eq!(s.handle_timeout(ms(2000)), Due::Nothing);
        assert_eq!(s.poll_timeout(), None);
    }

    #[test]
    fn statistics_count_the_last_second() {
        let mut s = UdpLinkState::new(ms(0));
        for t in (0..2000).step_by(100) {
            s.on_sent(ms(t), false);
            if t < 1500 {
                s.on_received(ms(t + 1));
            }
        }
        let st = s.statistics(ms(1999));
        assert_eq!(st.uplink_rate, 10.0);
        // Heard in windows 10..=14 of 10..=19.
        assert!((st.link_quality - 0.5).abs() < 1e-6, "{st:?}");
        assert_eq!(st.downlink_rate, 5.0);
        let young = UdpLinkState::new(ms(0)).statistics(ms(0));
        assert_eq!(young.link_quality, 0.0);
    }

    proptest::proptest! {
        #[test]
        fn any_sequence_of_events_is_handled_without_panicking(
            events in proptest::collection::vec((0u8..4, 0u64..3_000_000_000_000), 0..60)
        ) {
            let mut s = UdpLinkState::new(Duration::ZERO);
            let mut now = Duration::ZERO;
            for (kind, dt) in events {
                now = now.saturating_add(Duration::from_nanos(dt));
                match kind {
                    0 => s.on_sent(now, dt % 2 == 0),
                    1 => s.on_received(now),
                    2 => s.on_refused("refused".into()),
                    _ => { let _ = s.handle_timeout(now); }
                }
                let st = s.statistics(now);
                proptest::prop_assert!((0.0..=1.0).contains(&st.link_quality));
            }
        }
    }
}
