//! The sans-IO state of a UDP link: the probe, the keep-alive, the lost-link timer, the
//! retransmission of requests and the statistics, from the datagrams that went and came
//! (time passed in).
//!
//! UDP has no acknowledgements and no retransmission, unlike the radio (an ack for every
//! packet and up to 10 retries in crazyflie-link), and the firmware answers only what it is
//! asked: never a null (port 15 channel 3 has no handler), nothing at all after connecting
//! unless asked or logging (firmware.md, "Seen with the firmware run as a host process").
//! So this link:
//!
//! - **opens** with the link-service source request (cflib's first packet, answered with
//!   "Bitcraze Crazyflie"), preceded by CrazySim's connect byte `0xF3` and followed by a
//!   `0xFF` null, every [`PROBE_PERIOD`] until any datagram arrives; the source answer is
//!   kept from crazyflie-lib, which did not ask for it;
//! - **keeps alive** on anything the peer sends: after [`KEEPALIVE`] of silence it sends a
//!   link-service echo carrying [`KEEPALIVE_MARKER`] (answered by the firmware, kept from
//!   crazyflie-lib) and a null (for peers that answer those), and is lost after
//!   [`LINK_TIMEOUT`] of silence, crazyflie-link's radio timeout;
//! - **retransmits** each request the firmware answers ([`super::requests`]) when no answer
//!   with its key came within [`RETRANSMIT_AFTER`], up to [`MAX_RETRANSMISSIONS`] times.
//!
//! Duplicates: a copy goes out only when no answer came in time, so two answers to one
//! request arrive only when the first was late, not lost. The later one is dropped here
//! (crazyflie-lib takes the next answer on a channel as the answer to its next request, so
//! a stray TOC item or protocol version would be taken for another). A request whose first
//! copy arrived but whose answer was lost is applied twice: harmless for every repeated
//! request except a log-block append (the variable is appended twice); a creation or
//! deletion answering EEXIST / ENOENT for that reason is reported as the success it was.

use std::time::Duration;

use super::requests::{self, AnswerKey, Kind};
use crate::codec::{Uplink, is_null, port, split_header};

/// Silence after which the link is lost: crazyflie-link's default radio `timeout`.
pub const LINK_TIMEOUT: Duration = Duration::from_millis(1000);

/// Silence after which the link asks the peer for an answer. Three keep-alives fit in
/// [`LINK_TIMEOUT`], so one lost datagram (or two) does not lose a live link.
pub const KEEPALIVE: Duration = Duration::from_millis(250);

/// The period of the probe until the first answer; cflib's UDP scan waits 100 ms too.
pub const PROBE_PERIOD: Duration = Duration::from_millis(100);

/// How long a request waits for its answer before it is sent again. The firmware answers
/// every request the link repeats at once (a few ms through CrazySim's plugin and the host
/// firmware's CRTP tasks; well under 1 ms from `rpf sim --serve`), so 150 ms is far above a
/// live answer's delay (a copy sent too early would only cost a dropped duplicate) and small
/// enough that the last copy goes out inside [`LINK_TIMEOUT`].
pub const RETRANSMIT_AFTER: Duration = Duration::from_millis(150);

/// Copies after the first: six sends, the last at 750 ms, given up at 900 ms, before the link
/// itself would be lost. With independent losses of one in ten a request is lost for good
/// once in a million.
pub const MAX_RETRANSMISSIONS: u8 = 5;

/// Least time between two copies: the host firmware's receive queue is 5 packets deep and
/// drops when full, so copies of several requests do not go out in one burst.
pub const RETRANSMIT_SPACING: Duration = Duration::from_millis(5);

/// The payload of the link's keep-alive echo ("rpfk"); crazyflie-lib's echoes carry `[0x01]`
/// (ping), `[0x00]` or `0xAA` fill (bandwidth tests).
pub const KEEPALIVE_MARKER: [u8; 4] = *b"rpfk";

/// CrazySim's 2024 plugin relays a client only after this lone byte; anywhere else it is a
/// null (port 15 channel 3), which the firmware ignores.
pub const CRAZYSIM_CONNECT: u8 = 0xF3;

/// CrazySim's 2024 plugin forgets its client on this lone byte; anywhere else it is an empty
/// echo request (port 15 channel 0 with bits 3..2 `01`), answered with an empty echo.
pub const CRAZYSIM_DISCONNECT: u8 = 0xF4;

/// The largest datagram that is a CRTP packet: a header and 30 bytes of payload, with one
/// byte to spare for peers that pad to the 32-byte radio payload.
pub const MAX_DATAGRAM: usize = 32;

/// One datagram's bytes.
pub type Datagram = heapless::Vec<u8, MAX_DATAGRAM>;

/// Width of one statistics window; [`WINDOWS`] of them make the last second.
const WINDOW: Duration = Duration::from_millis(100);
const WINDOWS: usize = 10;
/// Requests tracked at once; crazyflie-lib waits for each answer, so a handful at most.
const MAX_PENDING: usize = 32;
/// Answered requests whose late duplicates are still expected.
const MAX_SETTLED: usize = 16;
/// Datagrams of the link's own (probe, keep-alive, copies) waiting to be sent.
const MAX_QUEUED: usize = 8;

/// Counts since the link opened.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct UdpCounters {
    /// Probe rounds sent before the first answer.
    pub probes: u64,
    /// Keep-alives sent after a silence.
    pub keepalives: u64,
    /// Copies of requests sent because no answer came.
    pub retransmitted: u64,
    /// Requests given up after [`MAX_RETRANSMISSIONS`] copies without an answer.
    pub gave_up: u64,
    /// Late duplicate answers kept from crazyflie-lib.
    pub duplicates: u64,
    /// Requests no longer tracked because too many were waiting.
    pub untracked: u64,
    /// Datagrams longer than a CRTP packet, dropped.
    pub too_long: u64,
}

/// The link's figures over the last second, in crazyflie-link's terms.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UdpStatistics {
    /// Share of the last second's windows in which the peer was heard, 0..=1: the UDP
    /// stand-in for the radio's ack rate.
    pub link_quality: f32,
    /// Data packets (crazyflie-lib's) sent per second.
    pub uplink_rate: f32,
    /// Datagrams received per second.
    pub downlink_rate: f32,
    /// Datagrams sent per second, the link's own included.
    pub send_rate: f32,
    /// Copies per data packet sent: the UDP stand-in for the radio's mean retries.
    pub avg_retries: f32,
    /// Counts since the link opened.
    pub counters: UdpCounters,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct Window {
    index: u64,
    data_sent: u32,
    sent: u32,
    received: u32,
    retransmitted: u32,
}

#[derive(Clone, Debug)]
struct Pending {
    key: AnswerKey,
    kind: Kind,
    repeatable: bool,
    packet: Datagram,
    sends: u8,
    due: Duration,
}

#[derive(Clone, Debug)]
struct Settled {
    key: AnswerKey,
    extra: u8,
    until: Duration,
}

/// One UDP link's timers, requests and counters. Times are since any fixed epoch, never
/// decreasing.
#[derive(Clone, Debug)]
pub struct UdpLinkState {
    opened: Duration,
    last_heard: Option<Duration>,
    last_probe: Option<Duration>,
    last_keepalive: Option<Duration>,
    /// Probe answers still to keep from crazyflie-lib, until the time given.
    probe_answers: (u32, Duration),
    pending: heapless::Vec<Pending, MAX_PENDING>,
    settled: heapless::Vec<Settled, MAX_SETTLED>,
    queued: heapless::Deque<Datagram, MAX_QUEUED>,
    next_copy: Duration,
    /// Why the port refused the last datagram (ICMP port unreachable), until one arrives.
    refused: Option<String>,
    lost: Option<String>,
    windows: [Window; WINDOWS],
    counters: UdpCounters,
}

impl UdpLinkState {
    /// A link opened at `now`; its first due action is the probe.
    pub fn new(now: Duration) -> Self {
        Self {
            opened: now,
            last_heard: None,
            last_probe: None,
            last_keepalive: None,
            probe_answers: (0, now),
            pending: heapless::Vec::new(),
            settled: heapless::Vec::new(),
            queued: heapless::Deque::new(),
            next_copy: now,
            refused: None,
            lost: None,
            windows: [Window::default(); WINDOWS],
            counters: UdpCounters::default(),
        }
    }

    /// Whether the peer has sent anything yet.
    pub fn answered(&self) -> bool {
        self.last_heard.is_some()
    }

    /// Why the link is lost, once it is.
    pub fn lost(&self) -> Option<&str> {
        self.lost.as_deref()
    }

    /// Counts since the link opened.
    pub fn counters(&self) -> UdpCounters {
        self.counters
    }

    /// crazyflie-lib sends `packet` at `now`: remembered until answered if the firmware
    /// answers it. The caller sends it.
    pub fn handle_outgoing(&mut self, now: Duration, packet: &[u8]) {
        let w = self.window(now);
        w.sent = w.sent.saturating_add(1);
        w.data_sent = w.data_sent.saturating_add(1);
        if requests::replaces_motion(packet) {
            self.pending.retain(|p| p.kind != Kind::Motion);
        }
        let (Some(request), Ok(copy)) = (requests::classify(packet), Datagram::from_slice(packet)) else {
            return;
        };
        if self.pending.is_full() {
            self.pending.remove(0);
            self.counters.untracked = self.counters.untracked.saturating_add(1);
        }
        // A request that may not be repeated is still tracked, so its answer is told from
        // a late duplicate of an earlier one with the same key.
        let wait = if request.repeatable { RETRANSMIT_AFTER } else { LINK_TIMEOUT };
        let pending = Pending {
            key: request.key,
            kind: request.kind,
            repeatable: request.repeatable,
            packet: copy,
            sends: 1,
            due: now.saturating_add(wait),
        };
        let _ = self.pending.push(pending);
    }

    /// The next datagram of the link's own to send at `now` (probe, keep-alive, copy).
    pub fn poll_transmit(&mut self, now: Duration) -> Option<Datagram> {
        let datagram = self.queued.pop_front()?;
        let w = self.window(now);
        w.sent = w.sent.saturating_add(1);
        Some(datagram)
    }

    /// A datagram came in at `now`: what to deliver to crazyflie-lib, if anything.
    pub fn handle_datagram(&mut self, now: Duration, datagram: &[u8]) -> Option<Datagram> {
        self.last_heard = Some(now);
        self.refused = None;
        let w = self.window(now);
        w.received = w.received.saturating_add(1);
        let Ok(mut packet) = Datagram::from_slice(datagram) else {
            self.counters.too_long = self.counters.too_long.saturating_add(1);
            return None;
        };
        let (&header, data) = datagram.split_first()?;
        if is_null(header) {
            return None;
        }
        match split_header(header) {
            (port::LINK, 1) if self.probe_answers.0 > 0 && now < self.probe_answers.1 => {
                self.probe_answers.0 -= 1;
                return None;
            }
            (port::LINK, 0) if data.starts_with(&KEEPALIVE_MARKER) => return None,
            _ => {}
        }
        if let Some(i) = self.pending.iter().position(|p| p.key.matches(datagram)) {
            let answered = self.pending.remove(i);
            if answered.sends > 1 {
                self.settle(now, &answered);
                requests::settle_repeated(answered.kind, &mut packet);
            }
            return Some(packet);
        }
        self.settled.retain(|s| s.until > now);
        if let Some(i) = self.settled.iter().position(|s| s.key.matches(datagram)) {
            let s = &mut self.settled[i];
            s.extra = s.extra.saturating_sub(1);
            let (key, extra) = (s.key.clone(), s.extra);
            if extra == 0 {
                self.settled.remove(i);
            }
            self.counters.duplicates = self.counters.duplicates.saturating_add(1);
            tracing::debug!(
                port_channel = ?key.port_channel(),
                key = ?key.prefix(),
                "UDP link: dropped a late duplicate answer"
            );
            return None;
        }
        Some(packet)
    }

    /// Remembers that `answered`, sent more than once, may still be answered again.
    fn settle(&mut self, now: Duration, answered: &Pending) {
        self.settled.retain(|s| s.until > now);
        if self.settled.is_full() {
            self.settled.remove(0);
        }
        let extra = answered.sends.saturating_sub(1);
        let _ = self.settled.push(Settled { key: answered.key.clone(), extra, until: now + LINK_TIMEOUT });
    }

    /// The OS reported the peer's port closed (ICMP port unreachable): kept to explain a
    /// loss, not a loss itself, since a restarting peer may come back in time.
    pub fn on_refused(&mut self, reason: String) {
        self.refused = Some(reason);
    }

    /// Why the peer's port refused datagrams, if it did since the last answer.
    pub fn refused(&self) -> Option<&str> {
        self.refused.as_deref()
    }

    /// When [`UdpLinkState::handle_timeout`] next has something to do; `None` once lost.
    pub fn poll_timeout(&self) -> Option<Duration> {
        if self.lost.is_some() {
            return None;
        }
        let Some(heard) = self.last_heard else {
            return Some(self.last_probe.map_or(self.opened, |t| t.saturating_add(PROBE_PERIOD)));
        };
        let quiet_since = self.last_keepalive.map_or(heard, |k| k.max(heard));
        let mut next = quiet_since.saturating_add(KEEPALIVE).min(heard.saturating_add(LINK_TIMEOUT));
        for p in &self.pending {
            let copy_ok = if p.repeatable { p.due.max(self.next_copy) } else { p.due };
            next = next.min(copy_ok);
        }
        Some(next)
    }

    /// Does what is due at `now`: a probe before the first answer (no loss is declared
    /// before it: the bound on that wait is the caller's connect timeout), then keep-alives,
    /// copies of unanswered requests, and the loss after [`LINK_TIMEOUT`] of silence.
    pub fn handle_timeout(&mut self, now: Duration) {
        if self.lost.is_some() {
            return;
        }
        let Some(heard) = self.last_heard else {
            if self.last_probe.is_none_or(|t| now.saturating_sub(t) >= PROBE_PERIOD) {
                self.probe(now);
            }
            return;
        };
        if now.saturating_sub(heard) >= LINK_TIMEOUT {
            let why = self.refused.as_deref().map_or(String::new(), |r| format!(" ({r})"));
            self.lost = Some(format!("no datagram for {} ms{why}", LINK_TIMEOUT.as_millis()));
            self.pending.clear();
            return;
        }
        let quiet_since = self.last_keepalive.map_or(heard, |k| k.max(heard));
        if now.saturating_sub(quiet_since) >= KEEPALIVE {
            self.keepalive(now);
        }
        self.retransmit(now);
    }

    fn probe(&mut self, now: Duration) {
        self.last_probe = Some(now);
        self.counters.probes = self.counters.probes.saturating_add(1);
        self.probe_answers = (self.probe_answers.0.saturating_add(1), now.saturating_add(LINK_TIMEOUT));
        let mut source = Vec::with_capacity(2);
        Uplink::LinkServiceSource.encode(&mut source);
        self.queue(&[CRAZYSIM_CONNECT]);
        self.queue(&source);
        self.queue(&[0xFF]);
    }

    fn keepalive(&mut self, now: Duration) {
        self.last_keepalive = Some(now);
        self.counters.keepalives = self.counters.keepalives.saturating_add(1);
        let mut echo = Vec::with_capacity(1 + KEEPALIVE_MARKER.len());
        Uplink::Echo(heapless::Vec::from_slice(&KEEPALIVE_MARKER).unwrap_or_default()).encode(&mut echo);
        self.queue(&echo);
        self.queue(&[0xFF]);
    }

    fn retransmit(&mut self, now: Duration) {
        let mut i = 0;
        while let Some(p) = self.pending.get_mut(i) {
            if p.due > now {
                i += 1;
                continue;
            }
            if !p.repeatable || p.sends > MAX_RETRANSMISSIONS {
                let p = self.pending.remove(i);
                if p.repeatable {
                    self.counters.gave_up = self.counters.gave_up.saturating_add(1);
                    tracing::warn!(
                        port_channel = ?p.key.port_channel(),
                        key = ?p.key.prefix(),
                        sends = p.sends,
                        "UDP link: no answer to a request sent {} times; given up",
                        p.sends
                    );
                }
                continue;
            }
            if now < self.next_copy {
                return;
            }
            p.sends += 1;
            p.due = now.saturating_add(RETRANSMIT_AFTER);
            let (packet, sends, key) = (p.packet.clone(), p.sends, p.key.clone());
            tracing::debug!(
                port_channel = ?key.port_channel(),
                key = ?key.prefix(),
                sends,
                "UDP link: no answer within {} ms; sending the request again",
                RETRANSMIT_AFTER.as_millis()
            );
            self.next_copy = now.saturating_add(RETRANSMIT_SPACING);
            self.counters.retransmitted = self.counters.retransmitted.saturating_add(1);
            let w = self.window(now);
            w.retransmitted = w.retransmitted.saturating_add(1);
            w.data_sent = w.data_sent.saturating_add(1);
            self.queue(&packet);
            i += 1;
        }
    }

    fn queue(&mut self, bytes: &[u8]) {
        if let Ok(d) = Datagram::from_slice(bytes)
            && self.queued.push_back(d).is_err()
        {
            tracing::debug!("UDP link: send queue full, a datagram of the link's own dropped");
        }
    }

    /// The figures over the last second up to `now`.
    pub fn statistics(&self, now: Duration) -> UdpStatistics {
        let current = window_index(now);
        let recent = self
            .windows
            .iter()
            .filter(|w| w.index.saturating_add(WINDOWS as u64) > current && w.index <= current);
        let (mut heard, mut data, mut sent, mut received, mut copies) = (0u32, 0u32, 0u32, 0u32, 0u32);
        for w in recent {
            heard += u32::from(w.received > 0);
            data = data.saturating_add(w.data_sent);
            sent = sent.saturating_add(w.sent);
            received = received.saturating_add(w.received);
            copies = copies.saturating_add(w.retransmitted);
        }
        // A link younger than a second is judged on the windows it has lived.
        let lived = (current.saturating_sub(window_index(self.opened)) + 1).min(WINDOWS as u64) as f32;
        let per_s = 1.0 / (lived * WINDOW.as_secs_f32());
        let originals = data.saturating_sub(copies);
        UdpStatistics {
            link_quality: heard as f32 / lived,
            uplink_rate: data as f32 * per_s,
            downlink_rate: received as f32 * per_s,
            send_rate: sent as f32 * per_s,
            avg_retries: if originals == 0 { 0.0 } else { copies as f32 / originals as f32 },
            counters: self.counters,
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
    u64::try_from(t.as_nanos() / WINDOW.as_nanos()).unwrap_or(u64::MAX)
}

#[cfg(test)]
#[path = "state_tests.rs"]
mod tests;
