//! The simulated Motive on tokio sockets.

use std::net::{IpAddr, SocketAddr};
use std::sync::{Arc, Mutex};

use tokio::net::UdpSocket;
use tokio::task::JoinHandle;
use tokio::time::{Instant, MissedTickBehavior};

use super::{MotiveConfig, MotiveCore, MotiveCounters, Scene};
use crate::net::socket_error;
use crate::{Error, Mode};

/// A running simulated Motive; stops when dropped.
pub struct SimMotive {
    command_addr: SocketAddr,
    counters: Arc<Mutex<MotiveCounters>>,
    task: JoinHandle<()>,
}

impl SimMotive {
    /// Starts a server streaming `scene`, its command socket bound to `command` (port 0 for
    /// a free one). Frames go from a second socket on the same IP; in multicast mode they
    /// leave through the interface of `command`'s IP with multicast loopback on, so clients
    /// on the same host (127.0.0.1 in tests) receive them.
    pub async fn spawn(config: MotiveConfig, scene: impl Scene, command: SocketAddr) -> Result<Self, Error> {
        let mut core = MotiveCore::new(config, Box::new(scene))?;
        let cmd =
            UdpSocket::bind(command).await.map_err(|e| socket_error("bind command socket", command, e))?;
        let command_addr = cmd.local_addr().map_err(|e| socket_error("local address", command, e))?;
        let data_bind = SocketAddr::new(command_addr.ip(), 0);
        let data =
            UdpSocket::bind(data_bind).await.map_err(|e| socket_error("bind data socket", data_bind, e))?;
        if core.config().mode == Mode::Multicast
            && let IpAddr::V4(ip) = command_addr.ip()
        {
            let what = "set multicast interface and loopback";
            data.set_multicast_loop_v4(true).map_err(|e| socket_error(what, data_bind, e))?;
            socket2::SockRef::from(&data)
                .set_multicast_if_v4(&ip)
                .map_err(|e| socket_error(what, data_bind, e))?;
        }
        let counters = Arc::new(Mutex::new(MotiveCounters::default()));
        let shared = counters.clone();
        let task = tokio::spawn(async move {
            let start = Instant::now();
            let mut ticks = tokio::time::interval(core.period());
            ticks.set_missed_tick_behavior(MissedTickBehavior::Skip);
            let mut buf = vec![0u8; 65_536];
            loop {
                let next_frame = core.poll_frame_timeout().map(|d| start + d);
                tokio::select! {
                    at = ticks.tick() => {
                        if let Err(e) = core.handle_tick(at - start) {
                            tracing::error!("simulated Motive: {e}");
                        }
                    }
                    got = cmd.recv_from(&mut buf) => match got {
                        Ok((n, from)) => {
                            if let Err(e) = core.handle_datagram(start.elapsed(), from, &buf[..n]) {
                                tracing::debug!("simulated Motive: request from {from}: {e}");
                            }
                        }
                        Err(e) => tracing::debug!("simulated Motive: receive: {e}"),
                    },
                    () = sleep_until(next_frame) => {}
                }
                while let Some(reply) = core.poll_reply() {
                    if let Err(e) = cmd.send_to(&reply.payload, reply.destination).await {
                        tracing::debug!("simulated Motive: reply to {}: {e}", reply.destination);
                    }
                }
                while let Some((bytes, destinations)) = core.poll_frame(start.elapsed()) {
                    for to in destinations {
                        if let Err(e) = data.send_to(&bytes, to).await {
                            tracing::debug!("simulated Motive: frame to {to}: {e}");
                        }
                    }
                }
                if let Ok(mut c) = shared.lock() {
                    c.clone_from(core.counters());
                }
            }
        });
        Ok(Self { command_addr, counters, task })
    }

    /// The command address clients connect to.
    pub fn command_addr(&self) -> SocketAddr {
        self.command_addr
    }

    /// What the server did so far.
    pub fn counters(&self) -> MotiveCounters {
        self.counters.lock().map(|c| c.clone()).unwrap_or_default()
    }
}

impl Drop for SimMotive {
    fn drop(&mut self) {
        self.task.abort();
    }
}

async fn sleep_until(at: Option<Instant>) {
    match at {
        Some(at) => tokio::time::sleep_until(at).await,
        None => std::future::pending().await,
    }
}
