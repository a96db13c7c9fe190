//! Simulated Crazyflies over UDP, framed as cflib's `udp://` driver expects: one raw CRTP
//! packet (header first) per datagram, drone n on 127.0.0.1 port `base_port + n`. cflib
//! probes a UDP link with a single `0xFF` null packet and waits for an answer; each drone
//! answers a null packet with one.
//!
//! Each drone talks to one client: the first address that sends it a datagram (cflib's
//! connection probe) owns it while it keeps sending; answers and log samples go only
//! there. Datagrams from any other address are dropped unread (counted in
//! [`UdpStats::foreign_dropped`], warned about at most once a second) until the owner has
//! been quiet for [`ServeConfig::client_timeout`] ([`DEFAULT_CLIENT_TIMEOUT`], 5 s); then
//! the next address to send takes the drone over. Until someone does, the quiet owner
//! still gets the log samples and may resume.

use std::io;
use std::net::{Ipv4Addr, SocketAddr};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use rpf_mocap::WarnLimiter;
use tokio::net::UdpSocket;
use tokio::task::JoinHandle;
use tokio::time::Instant;

use crate::crazyflie::firmware::SimFirmware;
use rpf_link::codec::is_null;

/// Port of drone 0 in `rpf sim --serve`; drone n listens on `DEFAULT_BASE_PORT + n`.
pub const DEFAULT_BASE_PORT: u16 = 19850;

/// How long a drone's client may stay silent before another address may take the drone
/// over: a client that sends anything (a setpoint, a null probe) at least every 5 s keeps
/// it; one that only listens for longer keeps its log samples until another client sends.
pub const DEFAULT_CLIENT_TIMEOUT: Duration = Duration::from_secs(5);

/// Settings of [`serve_with`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ServeConfig {
    /// Silence of a drone's client after which another address may take the drone over.
    pub client_timeout: Duration,
}

impl Default for ServeConfig {
    fn default() -> Self {
        Self { client_timeout: DEFAULT_CLIENT_TIMEOUT }
    }
}

/// What one served drone received, as counted by its task.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct UdpStats {
    /// Datagrams from the drone's client, handed to its firmware.
    pub received: u64,
    /// Datagrams from other addresses while the client owned the drone, dropped unread.
    pub foreign_dropped: u64,
    /// Clients that took the drone over: the first one, then one per change after a
    /// client went quiet.
    pub clients: u64,
}

#[derive(Default)]
struct Counters {
    received: AtomicU64,
    foreign_dropped: AtomicU64,
    clients: AtomicU64,
}

impl Counters {
    fn snapshot(&self) -> UdpStats {
        UdpStats {
            received: self.received.load(Ordering::Relaxed),
            foreign_dropped: self.foreign_dropped.load(Ordering::Relaxed),
            clients: self.clients.load(Ordering::Relaxed),
        }
    }
}

/// Running UDP drones; dropping it stops them.
pub struct UdpServer {
    drones: Vec<Arc<Mutex<SimFirmware>>>,
    counters: Vec<Arc<Counters>>,
    addresses: Vec<SocketAddr>,
    tasks: Vec<JoinHandle<()>>,
}

/// Binds one socket per drone on 127.0.0.1 from `base_port` up and starts serving them,
/// each to one client at a time with the [`DEFAULT_CLIENT_TIMEOUT`].
/// A `base_port` of 0 lets the OS pick every port (see [`UdpServer::addresses`]), for
/// tests. Fails, naming the port, if any port is taken; nothing keeps running then.
pub async fn serve(drones: Vec<SimFirmware>, base_port: u16) -> io::Result<UdpServer> {
    serve_with(drones, base_port, ServeConfig::default()).await
}

/// [`serve`] with explicit settings (tests use a short client timeout).
pub async fn serve_with(
    drones: Vec<SimFirmware>,
    base_port: u16,
    config: ServeConfig,
) -> io::Result<UdpServer> {
    let mut sockets = Vec::with_capacity(drones.len());
    for n in 0..drones.len() {
        let offset = if base_port == 0 { Some(0) } else { u16::try_from(n).ok() };
        let port = offset.and_then(|n| base_port.checked_add(n)).ok_or_else(|| {
            io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("drone {n}: port {base_port} + {n} exceeds 65535"),
            )
        })?;
        let socket = UdpSocket::bind((Ipv4Addr::LOCALHOST, port))
            .await
            .map_err(|e| io::Error::new(e.kind(), format!("drone {n}: cannot bind 127.0.0.1:{port}: {e}")))?;
        sockets.push(socket);
    }
    let epoch = Instant::now();
    let mut server =
        UdpServer { drones: Vec::new(), counters: Vec::new(), addresses: Vec::new(), tasks: Vec::new() };
    for (firmware, socket) in drones.into_iter().zip(sockets) {
        let firmware = Arc::new(Mutex::new(firmware));
        let counters = Arc::new(Counters::default());
        server.addresses.push(socket.local_addr()?);
        server.drones.push(firmware.clone());
        server.counters.push(counters.clone());
        let client = Client::new(config.client_timeout);
        server.tasks.push(tokio::spawn(drive(socket, firmware, counters, client, epoch)));
    }
    Ok(server)
}

impl UdpServer {
    /// Where each drone listens.
    pub fn addresses(&self) -> &[SocketAddr] {
        &self.addresses
    }

    /// Runs `f` on drone `n`'s firmware; `None` if there is no such drone.
    pub fn with_drone<R>(&self, n: usize, f: impl FnOnce(&mut SimFirmware) -> R) -> Option<R> {
        let drone = self.drones.get(n)?;
        Some(f(&mut drone.lock().unwrap_or_else(|p| p.into_inner())))
    }

    /// What drone `n` received so far; `None` if there is no such drone.
    pub fn stats(&self, n: usize) -> Option<UdpStats> {
        Some(self.counters.get(n)?.snapshot())
    }

    /// Stops every drone.
    pub fn shutdown(self) {}
}

impl Drop for UdpServer {
    fn drop(&mut self) {
        for task in &self.tasks {
            task.abort();
        }
    }
}

/// Who a drone talks to, and what to do with a datagram from an address.
struct Client {
    timeout: Duration,
    owner: Option<(SocketAddr, Instant)>,
    /// Warnings about foreign datagrams, one a second; times count from the first one.
    warnings: WarnLimiter,
    first_foreign: Option<Instant>,
}

/// What [`Client::admit`] decided.
#[derive(Debug, PartialEq, Eq)]
enum Admission {
    /// From the owner: handle it.
    Owner,
    /// A new owner (the first client, or one after the last went quiet): handle it.
    NewOwner { previous: Option<SocketAddr> },
    /// From someone else while the owner talks: drop it.
    Foreign,
}

impl Client {
    fn new(timeout: Duration) -> Self {
        Self { timeout, owner: None, warnings: WarnLimiter::default(), first_foreign: None }
    }

    fn admit(&mut self, from: SocketAddr, now: Instant) -> Admission {
        let admission = match self.owner {
            Some((owner, _)) if owner == from => Admission::Owner,
            Some((_, heard)) if now.saturating_duration_since(heard) < self.timeout => {
                return Admission::Foreign;
            }
            previous => Admission::NewOwner { previous: previous.map(|(owner, _)| owner) },
        };
        self.owner = Some((from, now));
        admission
    }

    fn peer(&self) -> Option<SocketAddr> {
        self.owner.map(|(owner, _)| owner)
    }

    /// Counts a dropped datagram; returns how many to warn about now (this one and those
    /// held back since the last warning), at most once a second.
    fn foreign(&mut self, now: Instant) -> Option<u64> {
        let since = now.saturating_duration_since(*self.first_foreign.get_or_insert(now));
        self.warnings.allow("foreign datagram", since).map(|held| held.saturating_add(1))
    }
}

async fn drive(
    socket: UdpSocket,
    firmware: Arc<Mutex<SimFirmware>>,
    counters: Arc<Counters>,
    mut client: Client,
    epoch: Instant,
) {
    let port = socket.local_addr().map(|a| a.port()).unwrap_or(0);
    let mut buf = [0u8; 64];
    loop {
        let due = firmware.lock().unwrap_or_else(|p| p.into_inner()).poll_timeout();
        let received = tokio::select! {
            r = socket.recv_from(&mut buf) => Some(r),
            _ = sleep_until(due.map(|d| epoch + d)) => None,
        };
        let now = epoch.elapsed();
        let mut out = Vec::new();
        {
            let mut fw = firmware.lock().unwrap_or_else(|p| p.into_inner());
            match received {
                Some(Ok((len, from))) => match client.admit(from, Instant::now()) {
                    Admission::Foreign => {
                        counters.foreign_dropped.fetch_add(1, Ordering::Relaxed);
                        if let Some(dropped) = client.foreign(Instant::now()) {
                            tracing::warn!(
                                port,
                                %from,
                                client = ?client.peer(),
                                dropped,
                                "simulated Crazyflie: dropping datagrams from another address while its client talks"
                            );
                        }
                        fw.handle_timeout(now);
                    }
                    admission => {
                        if let Admission::NewOwner { previous } = admission {
                            counters.clients.fetch_add(1, Ordering::Relaxed);
                            tracing::info!(port, client = %from, ?previous, "simulated Crazyflie: new client");
                        }
                        counters.received.fetch_add(1, Ordering::Relaxed);
                        let datagram = buf.get(..len).unwrap_or(&[]);
                        fw.handle_packet(now, datagram);
                        if let [only] = datagram
                            && is_null(*only)
                        {
                            out.push(vec![0xFF]);
                        }
                    }
                },
                Some(Err(error)) => {
                    // ICMP port-unreachable from a client that left shows up here; keep serving.
                    tracing::debug!(%error, "simulated Crazyflie: UDP receive error");
                }
                None => fw.handle_timeout(now),
            }
            out.extend(std::iter::from_fn(|| fw.poll_transmit()));
        }
        if let Some(peer) = client.peer() {
            for packet in out {
                if let Err(error) = socket.send_to(&packet, peer).await {
                    tracing::debug!(%error, %peer, "simulated Crazyflie: UDP send error");
                }
            }
        }
    }
}

async fn sleep_until(at: Option<Instant>) {
    match at {
        Some(at) => tokio::time::sleep_until(at).await,
        None => std::future::pending().await,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn addr(port: u16) -> SocketAddr {
        SocketAddr::from((Ipv4Addr::LOCALHOST, port))
    }

    #[test]
    fn the_first_address_owns_the_drone_until_it_goes_quiet() {
        let t0 = Instant::now();
        let s = Duration::from_secs;
        let mut client = Client::new(s(5));
        assert_eq!(client.admit(addr(1), t0), Admission::NewOwner { previous: None });
        assert_eq!(client.admit(addr(2), t0 + s(1)), Admission::Foreign);
        assert_eq!(client.admit(addr(1), t0 + s(4)), Admission::Owner);
        assert_eq!(client.admit(addr(2), t0 + s(8)), Admission::Foreign, "heard 4 s ago");
        assert_eq!(client.peer(), Some(addr(1)));
        assert_eq!(client.admit(addr(2), t0 + s(9)), Admission::NewOwner { previous: Some(addr(1)) });
        assert_eq!(client.admit(addr(1), t0 + s(10)), Admission::Foreign);
        assert_eq!(client.peer(), Some(addr(2)));
    }

    #[test]
    fn warnings_about_foreign_datagrams_come_at_most_once_a_second() {
        let t0 = Instant::now();
        let mut client = Client::new(Duration::from_secs(5));
        assert_eq!(client.foreign(t0), Some(1));
        for ms in 1..1000 {
            assert_eq!(client.foreign(t0 + Duration::from_millis(ms)), None);
        }
        assert_eq!(client.foreign(t0 + Duration::from_secs(1)), Some(1000), "with the count since");
    }
}
