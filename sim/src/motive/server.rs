//! The simulated Motive on tokio sockets.

use std::net::{IpAddr, SocketAddr};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use rpf_mocap::{Clock, MocapError, Mode};
use tokio::net::UdpSocket;
use tokio::task::JoinHandle;
use tokio::time::Instant;

use super::{MotiveConfig, MotiveCore, MotiveCounters, Scene};

/// A running simulated Motive; stops when dropped.
pub struct SimMotive {
    command_addr: SocketAddr,
    counters: Arc<Mutex<MotiveCounters>>,
    task: JoinHandle<()>,
}

impl SimMotive {
    /// Starts a server streaming `scene`, its command socket bound to `command` (port 0 for
    /// a free one). Frames go from the command socket too (its port tells this server's
    /// frames from another's on the same host); in multicast mode they leave through the
    /// interface of `command`'s IP with multicast loopback on, so clients on the same host
    /// (127.0.0.1 in tests) receive them.
    pub async fn spawn(
        config: MotiveConfig,
        scene: impl Scene,
        command: SocketAddr,
    ) -> Result<Self, MocapError> {
        Self::spawn_with_clock(config, scene, command, Clock::system()).await
    }

    /// As [`Self::spawn`], its time read from `clock`: server time is `clock`'s time since
    /// the start, times `config.speed`. A dry run passes its simulated world's clock, which
    /// every part of that world reads, so they all see the same time.
    pub async fn spawn_with_clock(
        config: MotiveConfig,
        scene: impl Scene,
        command: SocketAddr,
        clock: Clock,
    ) -> Result<Self, MocapError> {
        let mut core = MotiveCore::new(config, Box::new(scene))?;
        let cmd =
            UdpSocket::bind(command).await.map_err(|e| socket_error("bind command socket", command, e))?;
        let command_addr = cmd.local_addr().map_err(|e| socket_error("local address", command, e))?;
        // Frames go from the command socket: its port is this server's alone, so a client
        // tells this server's frames from another simulated Motive's on the same host and
        // multicast group (Motive itself streams from its data port, on its own host).
        if core.config().mode == Mode::Multicast
            && let IpAddr::V4(ip) = command_addr.ip()
        {
            let what = "set multicast interface and loopback";
            cmd.set_multicast_loop_v4(true).map_err(|e| socket_error(what, command_addr, e))?;
            socket2::SockRef::from(&cmd)
                .set_multicast_if_v4(&ip)
                .map_err(|e| socket_error(what, command_addr, e))?;
        }
        let counters = Arc::new(Mutex::new(MotiveCounters::default()));
        let shared = counters.clone();
        let task = tokio::spawn(async move {
            let clock = ServerClock { start: clock.now(), clock, speed: core.config().speed };
            let period = core.period();
            // Server time of the next frame: frames are produced on the server's clock, in
            // bursts when the real period is shorter than the timer's millisecond.
            let mut next = Duration::ZERO;
            let mut buf = vec![0u8; 65_536];
            loop {
                let next_frame = core.poll_frame_timeout().map(|d| clock.instant(d));
                // Biased: at one instant, the same order every run (a dry run is deterministic).
                tokio::select! {
                    biased;
                    () = tokio::time::sleep_until(clock.instant(next)) => {
                        let now = clock.now();
                        let mut burst = 0;
                        while next <= now {
                            // A server that fell behind (the machine stalled) skips frames
                            // rather than flooding the client with old ones, as Motive does.
                            if burst < MAX_BURST
                                && let Err(e) = core.handle_tick(next)
                            {
                                tracing::error!("simulated Motive: {e}");
                            }
                            burst += 1;
                            next += period;
                        }
                    }
                    got = cmd.recv_from(&mut buf) => match got {
                        Ok((n, from)) => {
                            if let Err(e) = core.handle_datagram(clock.now(), from, &buf[..n]) {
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
                while let Some((bytes, destinations)) = core.poll_frame(clock.now()) {
                    for to in destinations {
                        if let Err(e) = cmd.send_to(&bytes, to).await {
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

/// Frames produced at most per wake-up: a burst covers the timer's granularity (a
/// millisecond, several frames at a high speed), not a stall of the whole machine.
const MAX_BURST: u32 = 16;

/// The server's clock: its source's time since the start, times the configured speed.
struct ServerClock {
    clock: Clock,
    start: Duration,
    speed: f64,
}

impl ServerClock {
    /// Server time now.
    fn now(&self) -> Duration {
        let elapsed = self.clock.now().saturating_sub(self.start);
        // Exact at 1: a float round trip could come out a nanosecond short of a deadline.
        if self.speed == 1.0 {
            return elapsed;
        }
        Duration::try_from_secs_f64(elapsed.as_secs_f64() * self.speed).unwrap_or(Duration::MAX)
    }

    /// The tokio instant at which server time reaches `at`, as the clock runs now (far in
    /// the future if it cannot be told). Read again after each wake-up: a source that
    /// stood still (a dry run's clock during a stall) moves the instant on.
    fn instant(&self, at: Duration) -> Instant {
        let ahead = at.saturating_sub(self.now());
        let real = if self.speed == 1.0 {
            ahead
        } else {
            Duration::try_from_secs_f64(ahead.as_secs_f64() / self.speed).unwrap_or(FAR)
        };
        Instant::now().checked_add(real).unwrap_or_else(|| Instant::now() + FAR)
    }
}

/// Far enough ahead to mean never, near enough for every platform's `Instant`.
const FAR: Duration = Duration::from_secs(86_400 * 365);

async fn sleep_until(at: Option<Instant>) {
    match at {
        Some(at) => tokio::time::sleep_until(at).await,
        None => std::future::pending().await,
    }
}

fn socket_error(what: &str, addr: SocketAddr, source: std::io::Error) -> MocapError {
    MocapError::Socket { what: what.to_string(), addr, source }
}
