//! Crazyflies over UDP, framed as cflib's `udp://` driver frames them: one raw CRTP packet
//! (header first) per datagram, no safelink, no checksum. CrazySim's firmware-in-the-loop
//! and `rpf sim --serve` serve drones this way, one port each.
//!
//! [`open`] gives a crazyflie-link `Connection`, so crazyflie-lib (and so
//! [`crate::DroneLink`]) drives a UDP drone exactly as a radio one. What a radio link does
//! below crazyflie-lib (acks, retries, the link timeout) is the sans-IO [`UdpLinkState`],
//! over what the firmware answers ([`requests`]); this module is its thin tokio adapter (a
//! driver behind a [`ChannelConnection`]): one task per link owns a connected socket (so
//! the OS reports a closed peer port), sends what crazyflie-lib queues and what the state
//! adds, delivers what the state lets through, marks the link disconnected when the state
//! says it is lost, and sends CrazySim's disconnect byte when it ends.

mod requests;
mod state;

use std::io;
use std::net::{Ipv4Addr, Ipv6Addr, SocketAddr};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use crazyflie_lib::crazyflie_link::{self, ConnectionStatus, ConnectionTrait, Packet, RadioLinkStatistics};
use tokio::net::UdpSocket;
use tokio::time::Instant;

pub use state::{
    CRAZYSIM_CONNECT, CRAZYSIM_DISCONNECT, Datagram, KEEPALIVE, KEEPALIVE_MARKER, LINK_TIMEOUT, MAX_DATAGRAM,
    MAX_RETRANSMISSIONS, PROBE_PERIOD, RETRANSMIT_AFTER, RETRANSMIT_SPACING, UdpCounters, UdpLinkState,
    UdpStatistics,
};

use crate::channel::{ChannelConnection, DriverEnds, channels};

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
        "udp://{addr}: no answer to the connection probe (link-service source request) within \
         {after:?}{refused} (is `rpf sim --serve` or CrazySim serving this drone on that port?)"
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

/// Opens a UDP link to `addr` and waits, up to `timeout`, for the peer to send anything:
/// the answer to the probe (repeated every [`PROBE_PERIOD`]) or whatever a drone that is
/// already logging sends.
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
            avg_retries: s.avg_retries,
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

impl Drop for Driver {
    /// However the link ends (closed, dropped, lost, its task aborted), tell CrazySim's
    /// plugin the client has gone; a lone byte on a UDP socket does not block.
    fn drop(&mut self) {
        let _ = self.socket.try_send(&[CRAZYSIM_DISCONNECT]);
    }
}

impl Driver {
    fn state(&self) -> std::sync::MutexGuard<'_, UdpLinkState> {
        lock(&self.state)
    }

    fn now(&self) -> Duration {
        self.epoch.elapsed()
    }

    async fn send(&self, bytes: &[u8]) {
        match self.socket.send(bytes).await {
            Ok(_) => {}
            // Kept to explain a loss: the peer's silence decides it.
            Err(e) if e.kind() == io::ErrorKind::ConnectionRefused => self.state().on_refused(refusal(&e)),
            Err(e) => tracing::debug!(error = %e, "UDP link: send failed"),
        }
    }

    /// Sends what the state has queued of its own.
    async fn flush(&self) {
        loop {
            let next = {
                let now = self.now();
                self.state().poll_transmit(now)
            };
            match next {
                Some(datagram) => self.send(&datagram).await,
                None => break,
            }
        }
    }

    async fn run(mut self) {
        let mut buf = [0u8; 2048];
        let reason = loop {
            self.flush().await;
            let due = {
                let state = self.state();
                if let Some(reason) = state.lost() {
                    break reason.to_owned();
                }
                state.poll_timeout()
            };
            tokio::select! {
                packet = self.ends.up.recv() => match packet {
                    Some(bytes) => {
                        let now = self.now();
                        self.state().handle_outgoing(now, &bytes);
                        self.send(&bytes).await;
                    }
                    None => break "closed by the host".to_owned(),
                },
                received = self.socket.recv(&mut buf) => match received {
                    Ok(len) => {
                        let datagram = buf.get(..len).unwrap_or(&[]);
                        if self.receive(datagram).is_err() {
                            break "closed by the host".to_owned();
                        }
                    }
                    Err(e) if e.kind() == io::ErrorKind::ConnectionRefused => self.state().on_refused(refusal(&e)),
                    Err(e) => tracing::debug!(error = %e, "UDP link: receive failed"),
                },
                () = sleep_until(due.map(|d| self.epoch + d)) => {
                    let now = self.now();
                    self.state().handle_timeout(now);
                }
            }
        };
        self.ends.status.send_replace(ConnectionStatus::Disconnected(reason));
    }

    /// Hands a datagram to the state and delivers what it lets through; `Err` once
    /// crazyflie-lib is gone.
    fn receive(&self, datagram: &[u8]) -> Result<(), ()> {
        let now = self.now();
        let (first, delivered, too_long) = {
            let mut state = self.state();
            let first = !state.answered();
            let before = state.counters().too_long;
            let delivered = state.handle_datagram(now, datagram);
            let too_long = state.counters().too_long;
            (first, delivered, (too_long > before).then_some(too_long))
        };
        if first {
            self.ends.status.send_replace(ConnectionStatus::Connected);
        }
        if let Some(count) = too_long
            && count.is_power_of_two()
        {
            tracing::warn!(
                len = datagram.len(),
                count,
                "UDP link: dropped datagrams too long for a CRTP packet"
            );
        }
        match delivered {
            Some(packet) => self.ends.down.send(Packet::from(packet.to_vec())).map_err(|_| ()),
            None => Ok(()),
        }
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
