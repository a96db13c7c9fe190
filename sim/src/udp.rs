//! Simulated Crazyflies over UDP, framed as cflib's `udp://` driver expects: one raw CRTP
//! packet (header first) per datagram, drone n on 127.0.0.1 port `base_port + n`.
//!
//! The firmware never answers a null packet (`0xFF`: port 15 channel 3 has no handler), and
//! the simulated firmware does not either. The server in front of it answers a lone `0xFF`
//! with `0xFF` itself ([`ServeConfig::answer_null_probes`], on by default), as CrazySim's
//! current Gazebo plugin does for stock cflib's `scan_interfaces()`, which finds only a
//! peer that answers its probe (its `udpdriver.py` docstring asks servers for it); off
//! (`rpf sim --serve --silent-nulls`, and always with the CrazySim handshake) nothing
//! answers a null, as with the bare host firmware or CrazySim's 2024 plugin. Who a drone talks to is
//! [`admission`]: plain (the last address that sent a real packet while no other client
//! was live; nulls never claim a drone) or CrazySim's 2024 handshake (`0xF3` connects,
//! `0xF4` disconnects). [`loss`] loses the first request of chosen kinds, a fault for
//! testing a client's retries. Answers and log samples go to the client alone.

pub mod admission;
pub mod loss;
#[cfg(feature = "clap")]
mod serve_flags;
#[cfg(feature = "clap")]
pub use serve_flags::ServeFlags;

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
use admission::{AdmissionVerdict, UdpAdmission};
use loss::{LoseFirst, RequestLoss};

/// Port of drone 0 in `rpf sim --serve`; drone n listens on `DEFAULT_BASE_PORT + n`.
pub const DEFAULT_BASE_PORT: u16 = 19850;

/// How long a drone's client may stay silent and still hold the drone against another
/// address: crazyflie-link's radio link counts a drone lost after 1 s without an answer,
/// and a live client (rpf's link, cflib polling its logs or parameters) sends more often.
/// One that only listens for longer keeps its log samples until another client sends.
pub const DEFAULT_CLIENT_TIMEOUT: Duration = Duration::from_secs(1);

/// Settings of [`serve_with`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ServeConfig {
    /// Silence of a drone's client after which another address may take the drone over.
    pub client_timeout: Duration,
    /// Answer a lone `0xFF` with `0xFF` (the server's answer, not the firmware's), as
    /// CrazySim's current plugin does for cflib's `scan_interfaces()`; on by default. Off,
    /// no null is answered, as the firmware answers none.
    pub answer_null_probes: bool,
    /// CrazySim's 2024 handshake: relay a client only after its lone `0xF3`; a lone `0xF4`
    /// disconnects it.
    pub crazysim_handshake: bool,
    /// Lose the first request of each of these kinds (`--lose-first`).
    pub lose_first: LoseFirst,
}

impl Default for ServeConfig {
    fn default() -> Self {
        Self {
            client_timeout: DEFAULT_CLIENT_TIMEOUT,
            answer_null_probes: true,
            crazysim_handshake: false,
            lose_first: LoseFirst::default(),
        }
    }
}

/// What one served drone received, as counted by its task.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct UdpStats {
    /// Datagrams from the drone's client (its nulls included, which the firmware ignores).
    pub received: u64,
    /// Datagrams from other addresses while the client was live, or (CrazySim handshake)
    /// from addresses that had not connected, dropped unread.
    pub foreign_dropped: u64,
    /// Clients that took the drone over: the first one, then one per change.
    pub clients: u64,
    /// Requests lost on purpose (`--lose-first`).
    pub lost: u64,
}

#[derive(Default)]
struct Counters {
    received: AtomicU64,
    foreign_dropped: AtomicU64,
    clients: AtomicU64,
    lost: AtomicU64,
}

impl Counters {
    fn snapshot(&self) -> UdpStats {
        UdpStats {
            received: self.received.load(Ordering::Relaxed),
            foreign_dropped: self.foreign_dropped.load(Ordering::Relaxed),
            clients: self.clients.load(Ordering::Relaxed),
            lost: self.lost.load(Ordering::Relaxed),
        }
    }
}

/// Running UDP drones; dropping it stops them.
pub struct UdpServer {
    drones: Vec<Arc<Mutex<SimFirmware>>>,
    counters: Vec<Arc<Counters>>,
    addresses: Vec<SocketAddr>,
    tasks: Vec<JoinHandle<()>>,
    /// The drones' boot: their firmware's time counts from it.
    epoch: Instant,
    /// Per drone, until when its link carries nothing ([`UdpServer::stall`]).
    stalls: Vec<Arc<Mutex<Option<Instant>>>>,
}

/// Binds one socket per drone on 127.0.0.1 from `base_port` up and starts serving them
/// with the default [`ServeConfig`]. A `base_port` of 0 lets the OS pick every port (see
/// [`UdpServer::addresses`]), for tests. Fails, naming the port, if any port is taken;
/// nothing keeps running then.
pub async fn serve(drones: Vec<SimFirmware>, base_port: u16) -> io::Result<UdpServer> {
    serve_with(drones, base_port, ServeConfig::default()).await
}

/// [`serve`] with explicit settings.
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
    let mut server = UdpServer {
        drones: Vec::new(),
        counters: Vec::new(),
        addresses: Vec::new(),
        tasks: Vec::new(),
        epoch,
        stalls: Vec::new(),
    };
    for (firmware, socket) in drones.into_iter().zip(sockets) {
        let firmware = Arc::new(Mutex::new(firmware));
        let counters = Arc::new(Counters::default());
        server.addresses.push(socket.local_addr()?);
        server.drones.push(firmware.clone());
        server.counters.push(counters.clone());
        let served = Served {
            admission: UdpAdmission::new(config.client_timeout, config.crazysim_handshake),
            loss: RequestLoss::new(config.lose_first.clone()),
            answer_null_probes: config.answer_null_probes && !config.crazysim_handshake,
            warnings: WarnLimiter::default(),
            counters,
        };
        let stall = Arc::new(Mutex::new(None));
        server.stalls.push(Arc::clone(&stall));
        server.tasks.push(tokio::spawn(drive(socket, firmware, served, epoch, stall)));
    }
    Ok(server)
}

impl UdpServer {
    /// Stalls drone `n`'s link for `duration` from now (`rpf sim --serve --link-pause`):
    /// datagrams either way are dropped while its firmware flies on, as in a network that
    /// stalls. Nothing is done for a drone that does not exist.
    pub fn stall(&self, n: usize, duration: Duration) {
        if let Some(stall) = self.stalls.get(n) {
            *stall.lock().unwrap_or_else(|p| p.into_inner()) = Instant::now().checked_add(duration);
        }
    }

    /// Where each drone listens.
    pub fn addresses(&self) -> &[SocketAddr] {
        &self.addresses
    }

    /// Runs `f` on drone `n`'s firmware, brought up to the present first (a drone nobody
    /// talks to is only integrated when looked at); `None` if there is no such drone.
    pub fn with_drone<R>(&self, n: usize, f: impl FnOnce(&mut SimFirmware) -> R) -> Option<R> {
        let drone = self.drones.get(n)?;
        let mut firmware = drone.lock().unwrap_or_else(|p| p.into_inner());
        firmware.handle_timeout(self.epoch.elapsed());
        Some(f(&mut firmware))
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

/// One drone's side of the server: who it talks to, what it loses, what it counts.
struct Served {
    admission: UdpAdmission,
    loss: RequestLoss,
    answer_null_probes: bool,
    /// Warnings about dropped datagrams, one a second; times count from the epoch.
    warnings: WarnLimiter,
    counters: Arc<Counters>,
}

impl Served {
    /// Handles one datagram at `now`: feeds the firmware or not, and returns a datagram
    /// for the sender that the server itself answers (a null probe), if any.
    fn datagram(
        &mut self,
        port: u16,
        from: SocketAddr,
        datagram: &[u8],
        now: Duration,
        fw: &mut SimFirmware,
    ) -> Option<u8> {
        let verdict = self.admission.admit(from, datagram, now);
        let count = |c: &AtomicU64| c.fetch_add(1, Ordering::Relaxed);
        match verdict {
            AdmissionVerdict::Foreign | AdmissionVerdict::NotConnected => {
                count(&self.counters.foreign_dropped);
                if let Some(held) = self.warnings.allow("dropped datagram", now) {
                    let client = self.admission.client();
                    tracing::warn!(
                        port,
                        %from,
                        ?client,
                        dropped = held.saturating_add(1),
                        "simulated Crazyflie: dropping datagrams from an address that is not its client ({verdict:?})"
                    );
                }
                fw.handle_timeout(now);
                return None;
            }
            AdmissionVerdict::NewClient { previous } | AdmissionVerdict::Connected { previous }
                if previous != Some(from) =>
            {
                count(&self.counters.clients);
                tracing::info!(port, client = %from, ?previous, "simulated Crazyflie: new client");
            }
            AdmissionVerdict::Disconnected => {
                tracing::info!(port, client = %from, "simulated Crazyflie: client disconnected")
            }
            _ => {}
        }
        if self.admission.client() == Some(from) || verdict == AdmissionVerdict::Disconnected {
            count(&self.counters.received);
        }
        match verdict {
            AdmissionVerdict::Deliver | AdmissionVerdict::NewClient { .. } => {
                if let Some(kind) = self.loss.lose(datagram) {
                    count(&self.counters.lost);
                    tracing::info!(port, %kind, "simulated Crazyflie: losing the first request of its kind");
                    fw.handle_timeout(now);
                } else {
                    fw.handle_packet(now, datagram);
                }
                None
            }
            AdmissionVerdict::Null => {
                fw.handle_timeout(now);
                (self.answer_null_probes && datagram == [0xFF]).then_some(0xFF)
            }
            _ => {
                fw.handle_timeout(now);
                None
            }
        }
    }
}

async fn drive(
    socket: UdpSocket,
    firmware: Arc<Mutex<SimFirmware>>,
    mut served: Served,
    epoch: Instant,
    stall: Arc<Mutex<Option<Instant>>>,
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
        let stalled =
            stall.lock().unwrap_or_else(|p| p.into_inner()).is_some_and(|until| Instant::now() < until);
        // A stalled link loses what comes in; the firmware only runs on.
        let received = received.filter(|_| !stalled);
        let mut out = Vec::new();
        let mut answer = None;
        {
            let mut fw = firmware.lock().unwrap_or_else(|p| p.into_inner());
            match received {
                Some(Ok((len, from))) => {
                    let datagram = buf.get(..len).unwrap_or(&[]);
                    answer = served.datagram(port, from, datagram, now, &mut fw).map(|b| (from, b));
                }
                Some(Err(error)) => {
                    // ICMP port-unreachable from a client that left shows up here; keep serving.
                    tracing::debug!(%error, "simulated Crazyflie: UDP receive error");
                }
                None => fw.handle_timeout(now),
            }
            out.extend(std::iter::from_fn(|| fw.poll_transmit()));
        }
        if stalled {
            out.clear();
        }
        if let Some((to, byte)) = answer
            && let Err(error) = socket.send_to(&[byte], to).await
        {
            tracing::debug!(%error, %to, "simulated Crazyflie: UDP send error");
        }
        if let Some(peer) = served.admission.client() {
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
