//! Crazyflies over UDP, framed as cflib's `udp://` driver frames them: one raw CRTP packet
//! (header first) per datagram, no safelink, no checksum. CrazySim's firmware-in-the-loop
//! and `rpf sim --serve` serve drones this way, one port each.
//!
//! [`open`] gives a crazyflie-link `Connection`, so crazyflie-lib (and so
//! [`crate::DroneLink`]) drives a UDP drone exactly as a radio one. The timers and counters
//! are the sans-IO [`UdpLinkState`]; this module is its thin tokio adapter (a driver behind a
//! [`ChannelConnection`]): one task per
//! link owns a connected socket (so the OS reports a closed peer port), sends what
//! crazyflie-lib queues, delivers what arrives, and marks the link disconnected when the
//! state says it is lost.

mod state;

use std::io;
use std::net::{Ipv4Addr, Ipv6Addr, SocketAddr};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use crazyflie_lib::crazyflie_link::{self, ConnectionStatus, ConnectionTrait, Packet, RadioLinkStatistics};
use tokio::net::UdpSocket;
use tokio::time::Instant;

pub use state::{Due, KEEPALIVE, LINK_TIMEOUT, UdpLinkState, UdpStatistics};

use crate::channel::{ChannelConnection, DriverEnds, channels};
use crate::codec::is_null;

/// The largest datagram that is a CRTP packet: a header and 30 bytes of payload, with one
/// byte to spare for peers that pad to the 32-byte radio payload.
pub const MAX_DATAGRAM: usize = 32;

/// Why a UDP link could not be opened.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum UdpError {
    /// The local socket could not be made.
    #[error("udp://{addr}: cannot open a socket to it: {source}")]
    Socket {
        /// The drone's address.
        addr: SocketAddr,
        /// What the OS said.
        source: io::Error,
    },
    /// Nothing answered the probe in time.
    #[error(
        "udp://{addr}: no answer to the connection probe within {after:?}{refused} \
         (is `rpf sim --serve` or CrazySim serving this drone on that port?)"
    )]
    NoAnswer {
        /// The drone's address.
        addr: SocketAddr,
        /// The bound that passed.
        after: Duration,
        /// What the OS reported about the port, if anything.
        refused: String,
    },
}

/// Opens a UDP link to `addr` and waits, up to `timeout`, for the peer to answer its probe
/// (a null packet, repeated every [`KEEPALIVE`]), as cflib's driver waits before it
/// connects.
pub async fn open(addr: SocketAddr, timeout: Duration) -> Result<crazyflie_link::Connection, UdpError> {
    let local: SocketAddr = match addr {
        SocketAddr::V4(_) => (Ipv4Addr::UNSPECIFIED, 0).into(),
        SocketAddr::V6(_) => (Ipv6Addr::UNSPECIFIED, 0).into(),
    };
    let socket = UdpSocket::bind(local).await.map_err(|source| UdpError::Socket { addr, source })?;
    socket.connect(addr).await.map_err(|source| UdpError::Socket { addr, source })?;
    let epoch = Instant::now();
    let state = Arc::new(Mutex::new(UdpLinkState::new(Duration::ZERO)));
    let (driver_ends, ends) = channels(ConnectionStatus::Connecting);
    let mut status = ends.status();
    let driver = Driver { socket, state: Arc::clone(&state), epoch, ends: driver_ends };
    let task = tokio::spawn(driver.run());
    let shared = Arc::clone(&state);
    let statistics = Box::new(move || {
        let s = lock(&shared).statistics(epoch.elapsed());
        RadioLinkStatistics {
            link_quality: s.link_quality,
            uplink_rate: s.uplink_rate,
            downlink_rate: s.downlink_rate,
            radio_send_rate: s.send_rate,
            avg_retries: 0.0,
            power_detector_rate: 0.0,
            rssi: None,
        }
    });
    let connection = ChannelConnection::new(ends, task, statistics);
    let answered = async {
        let settled = status.wait_for(|s| !matches!(s, ConnectionStatus::Connecting)).await;
        settled.is_ok_and(|s| matches!(*s, ConnectionStatus::Connected))
    };
    if tokio::time::timeout(timeout, answered).await.unwrap_or(false) {
        return Ok(crazyflie_link::Connection::new(Box::new(connection)));
    }
    let refused = lock(&state).refused().map_or(String::new(), |r| format!(" ({r})"));
    connection.close().await;
    Err(UdpError::NoAnswer { addr, after: timeout, refused })
}

fn lock(state: &Mutex<UdpLinkState>) -> std::sync::MutexGuard<'_, UdpLinkState> {
    state.lock().unwrap_or_else(|p| p.into_inner())
}

struct Driver {
    socket: UdpSocket,
    state: Arc<Mutex<UdpLinkState>>,
    epoch: Instant,
    ends: DriverEnds,
}

impl Driver {
    fn state(&self) -> std::sync::MutexGuard<'_, UdpLinkState> {
        lock(&self.state)
    }

    fn now(&self) -> Duration {
        self.epoch.elapsed()
    }

    async fn send(&self, bytes: &[u8]) {
        let null = matches!(bytes, [only] if is_null(*only));
        match self.socket.send(bytes).await {
            Ok(_) => {}
            Err(e) if e.kind() == io::ErrorKind::ConnectionRefused => self.state().on_refused(refusal(&e)),
            Err(e) => tracing::debug!(error = %e, "UDP link: send failed"),
        }
        // Counted as sent even when the OS refused it: the peer's silence decides the loss.
        let now = self.now();
        self.state().on_sent(now, null);
    }

    async fn run(mut self) {
        let mut buf = [0u8; 2048];
        let mut malformed: u64 = 0;
        let reason = loop {
            let due = self.state().poll_timeout();
            tokio::select! {
                packet = self.ends.up.recv() => match packet {
                    Some(bytes) => self.send(&bytes).await,
                    None => break "closed by the host".to_owned(),
                },
                received = self.socket.recv(&mut buf) => match received {
                    Ok(len) => {
                        let now = self.now();
                        let first = {
                            let mut state = self.state();
                            let first = !state.answered();
                            state.on_received(now);
                            first
                        };
                        if first {
                            self.ends.status.send_replace(ConnectionStatus::Connected);
                        }
                        let datagram = buf.get(..len).unwrap_or(&[]);
                        match datagram {
                            [] => {}
                            [header, ..] if is_null(*header) => {}
                            d if d.len() > MAX_DATAGRAM => {
                                malformed = malformed.saturating_add(1);
                                if malformed.is_power_of_two() {
                                    tracing::warn!(len, malformed, "UDP link: dropped datagrams too long for a CRTP packet");
                                }
                            }
                            d => {
                                if self.ends.down.send(Packet::from(d.to_vec())).is_err() {
                                    break "closed by the host".to_owned();
                                }
                            }
                        }
                    }
                    Err(e) if e.kind() == io::ErrorKind::ConnectionRefused => self.state().on_refused(refusal(&e)),
                    Err(e) => tracing::debug!(error = %e, "UDP link: receive failed"),
                },
                () = sleep_until(due.map(|d| self.epoch + d)) => {
                    let now = self.now();
                    let due = self.state().handle_timeout(now);
                    match due {
                        Due::Nothing => {}
                        Due::Null => self.send(&[0xFF]).await,
                        Due::Lost(reason) => break reason,
                    }
                }
            }
        };
        self.ends.status.send_replace(ConnectionStatus::Disconnected(reason));
    }
}

fn refusal(e: &io::Error) -> String {
    format!("the port refuses datagrams: {e}")
}

async fn sleep_until(at: Option<Instant>) {
    match at {
        Some(at) => tokio::time::sleep_until(at).await,
        None => std::future::pending().await,
    }
}

#[cfg(test)]
mod tests;
