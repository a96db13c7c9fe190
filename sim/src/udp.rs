//! Simulated Crazyflies over UDP, framed as cflib's `udp://` driver expects: one raw CRTP
//! packet (header first) per datagram, drone n on 127.0.0.1 port `base_port + n`. cflib
//! probes a UDP link with a single `0xFF` null packet and waits for an answer; each drone
//! answers a null packet with one. Answers and log samples go to the address of the last
//! datagram received, so a client that reconnects from a new port is followed.

use std::io;
use std::net::{Ipv4Addr, SocketAddr};
use std::sync::{Arc, Mutex};

use tokio::net::UdpSocket;
use tokio::task::JoinHandle;
use tokio::time::Instant;

use crate::crazyflie::firmware::SimFirmware;
use rpf_link::codec::is_null;

/// Port of drone 0 in `rpf sim --serve`; drone n listens on `DEFAULT_BASE_PORT + n`.
pub const DEFAULT_BASE_PORT: u16 = 19850;

/// Running UDP drones; dropping it stops them.
pub struct UdpServer {
    drones: Vec<Arc<Mutex<SimFirmware>>>,
    addresses: Vec<SocketAddr>,
    tasks: Vec<JoinHandle<()>>,
}

/// Binds one socket per drone on 127.0.0.1 from `base_port` up and starts serving them.
/// A `base_port` of 0 lets the OS pick every port (see [`UdpServer::addresses`]), for
/// tests. Fails, naming the port, if any port is taken; nothing keeps running then.
pub async fn serve(drones: Vec<SimFirmware>, base_port: u16) -> io::Result<UdpServer> {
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
    let mut server = UdpServer { drones: Vec::new(), addresses: Vec::new(), tasks: Vec::new() };
    for (firmware, socket) in drones.into_iter().zip(sockets) {
        let firmware = Arc::new(Mutex::new(firmware));
        server.addresses.push(socket.local_addr()?);
        server.drones.push(firmware.clone());
        server.tasks.push(tokio::spawn(drive(socket, firmware, epoch)));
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

async fn drive(socket: UdpSocket, firmware: Arc<Mutex<SimFirmware>>, epoch: Instant) {
    let mut peer: Option<SocketAddr> = None;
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
                Some(Ok((len, from))) => {
                    peer = Some(from);
                    let datagram = &buf[..len];
                    fw.handle_packet(now, datagram);
                    if datagram.len() == 1 && is_null(datagram[0]) {
                        out.push(vec![0xFF]);
                    }
                }
                Some(Err(error)) => {
                    // ICMP port-unreachable from a client that left shows up here; keep serving.
                    tracing::debug!(%error, "simulated Crazyflie: UDP receive error");
                }
                None => fw.handle_timeout(now),
            }
            out.extend(std::iter::from_fn(|| fw.poll_transmit()));
        }
        if let Some(peer) = peer {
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
