//! The thin tokio adapter around [`NatNetSession`]: sockets, the clock, and a bounded driver loop.

use std::net::{IpAddr, Ipv4Addr, SocketAddr, SocketAddrV4};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use socket2::{Domain, Protocol, Socket, Type};
use tokio::net::UdpSocket;

use crate::ratelimit::suppressed_note;
use crate::{
    DatagramVerdict, DropReason, Event, Inbound, MocapError, Mode, NatNetConfig, NatNetSession, PoseFrame,
    WarnLimiter,
};

/// NatNet's default command port (`NATNET_DEFAULT_PORT_COMMAND`).
pub const DEFAULT_COMMAND_PORT: u16 = 1510;
/// NatNet's default data port (`NATNET_DEFAULT_PORT_DATA`).
pub const DEFAULT_DATA_PORT: u16 = 1511;
/// NatNet's default multicast group.
pub const DEFAULT_MULTICAST_GROUP: Ipv4Addr = Ipv4Addr::new(239, 255, 42, 99);

/// Largest NatNet datagram (`MAX_PACKETSIZE` is 65503; a UDP payload is at most 65507).
const MAX_DATAGRAM: usize = 65_536;

/// How to reach Motive.
#[derive(Debug, Clone)]
pub struct ClientConfig {
    /// The session: server command address, mode, up axis, intervals.
    pub session: NatNetConfig,
    /// Local interface address: the multicast group is joined on it and the command socket
    /// binds to it (0.0.0.0 = any interface, the OS's default route for multicast).
    pub local: IpAddr,
    /// Multicast data port to listen on (Motive's "Data Port", 1511).
    pub data_port: u16,
    /// Multicast group to join (Motive's "Multicast Interface", 239.255.42.99).
    pub multicast_group: Ipv4Addr,
    /// The clock that stamps receive times and runs the session's timers: the system's,
    /// except in a dry run, whose simulated world keeps its own ([`Clock::from_fn`]).
    pub clock: Clock,
}

impl ClientConfig {
    /// Motive's defaults for a server at `server` (its command address).
    pub fn new(server: SocketAddr, mode: Mode) -> Self {
        Self {
            session: NatNetConfig::new(server, mode),
            local: IpAddr::V4(Ipv4Addr::UNSPECIFIED),
            data_port: DEFAULT_DATA_PORT,
            multicast_group: DEFAULT_MULTICAST_GROUP,
            clock: Clock::system(),
        }
    }
}

/// A source of receive times, as time since the UNIX epoch. The system clock ([`now`]) in
/// the lab; a dry run passes its simulated world's clock, which stands still while the
/// machine stalls, so a stall is not mistaken for a gap in Motive's stream.
#[derive(Clone, Default)]
pub struct Clock(Option<std::sync::Arc<dyn Fn() -> Duration + Send + Sync>>);

impl Clock {
    /// The system clock, [`now`].
    pub fn system() -> Self {
        Clock(None)
    }

    /// A clock that reads `f` (which must never go backwards).
    pub fn from_fn(f: impl Fn() -> Duration + Send + Sync + 'static) -> Self {
        Clock(Some(std::sync::Arc::new(f)))
    }

    /// The time now.
    pub fn now(&self) -> Duration {
        self.0.as_ref().map_or_else(now, |f| f())
    }
}

impl std::fmt::Debug for Clock {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.is_some() { "Clock(custom)" } else { "Clock(system)" })
    }
}

/// A live NatNet client: [`NatNetSession`] over tokio UDP sockets.
///
/// Unicast uses one socket (port 0): NAT_CONNECT, keepalives and the frames all go through
/// it, since a unicast Motive streams to the socket that connected. Multicast adds a data
/// socket bound to `0.0.0.0:data_port` with `SO_REUSEADDR` (several clients on one host can
/// listen), joined to the group on the configured local interface.
#[derive(Debug)]
pub struct LiveClient {
    session: NatNetSession,
    command: UdpSocket,
    data: Option<UdpSocket>,
    multicast: Option<(Ipv4Addr, u16)>,
    buf: Vec<u8>,
    data_buf: Vec<u8>,
    clock: Clock,
    warnings: WarnLimiter,
}

/// The local clock the sessions run on: time since the UNIX epoch, so receive times in
/// recordings are wall-clock times. (A clock step would only shift a keepalive or retry.)
pub fn now() -> Duration {
    SystemTime::now().duration_since(UNIX_EPOCH).unwrap_or_default()
}

pub(crate) fn socket_error(what: &str, addr: SocketAddr, source: std::io::Error) -> MocapError {
    MocapError::Socket { what: what.to_string(), addr, source }
}

impl LiveClient {
    /// Opens the sockets and starts the handshake; the first events tell when it finished.
    pub async fn open(config: ClientConfig) -> Result<Self, MocapError> {
        let bind = SocketAddr::new(config.local, 0);
        let command =
            UdpSocket::bind(bind).await.map_err(|e| socket_error("bind command socket", bind, e))?;
        let data = match config.session.mode {
            Mode::Unicast => None,
            Mode::Multicast => Some(join_multicast(&config)?),
        };
        let multicast = data.is_some().then_some((config.multicast_group, config.data_port));
        Ok(Self {
            session: NatNetSession::new(config.session),
            command,
            data,
            multicast,
            buf: vec![0; MAX_DATAGRAM],
            data_buf: vec![0; MAX_DATAGRAM],
            clock: config.clock,
            warnings: WarnLimiter::default(),
        })
    }

    /// Opens the sockets and waits up to `timeout` for SERVERINFO.
    pub async fn connect(config: ClientConfig, timeout: Duration) -> Result<Self, MocapError> {
        let server = config.session.server;
        let mut client = Self::open(config).await?;
        let handshake = async {
            loop {
                if let Event::Connected(_) = client.next_event().await? {
                    return Ok::<_, MocapError>(());
                }
            }
        };
        match tokio::time::timeout(timeout, handshake).await {
            Ok(r) => r.map(|()| client),
            Err(_) => Err(MocapError::ConnectTimeout { server, waited_ms: timeout.as_millis() as u64 }),
        }
    }

    /// The local address of the command socket (the unicast frames' destination).
    pub fn local_addr(&self) -> Result<SocketAddr, MocapError> {
        let unspecified = SocketAddr::from(([0, 0, 0, 0], 0));
        self.command.local_addr().map_err(|e| socket_error("local address", unspecified, e))
    }

    /// The session: server info, names, counters, statistics.
    pub fn session(&self) -> &NatNetSession {
        &self.session
    }

    /// The next event (SERVERINFO, MODELDEF, a frame). Drives sockets and timers until one
    /// comes; a datagram that does not decode is counted and logged, never fatal.
    pub async fn next_event(&mut self) -> Result<Event, MocapError> {
        self.next_event_tapped(&mut |_, _| {}).await
    }

    /// The next frame, skipping other events.
    pub async fn next_frame(&mut self) -> Result<PoseFrame, MocapError> {
        loop {
            if let Event::Frame(f) = self.next_event().await? {
                return Ok(f);
            }
        }
    }

    /// Like [`Self::next_event`], but also hands every datagram the session trusts (foreign
    /// and off-path ones are not handed on; duplicate frames are, as received) with its
    /// receive time to `tap`, for recording.
    pub async fn next_event_tapped(
        &mut self,
        tap: &mut (dyn FnMut(Duration, &[u8]) + Send),
    ) -> Result<Event, MocapError> {
        loop {
            while let Some(t) = self.session.poll_transmit() {
                // A lost request is retried by the session's timers; log, don't fail.
                if let Err(e) = self.command.send_to(&t.payload, t.destination).await
                    && let Some(held) = self.warnings.allow("send", self.clock.now())
                {
                    tracing::warn!("NatNet send to {}: {e}{}", t.destination, suppressed_note(held));
                }
            }
            if let Some(event) = self.session.poll_event() {
                if let Event::Connected(info) = &event {
                    self.check_announced(info);
                }
                return Ok(event);
            }
            let Some((from, n, on_data)) = self.receive().await else { continue };
            let bytes = if on_data { &self.data_buf[..n] } else { &self.buf[..n] };
            let t = self.clock.now();
            let via = if on_data { Inbound::Data } else { Inbound::Command };
            let result = self.session.handle_datagram_on(t, via, from, bytes);
            let untrusted =
                matches!(result, Ok(DatagramVerdict::Dropped(DropReason::Foreign | DropReason::Untrusted)));
            if !untrusted {
                tap(t, bytes);
            }
            match result {
                Err(e) => {
                    if let Some(held) = self.warnings.allow("decode", t) {
                        tracing::warn!("NatNet datagram from {from}: {e}{}", suppressed_note(held));
                    }
                }
                Ok(DatagramVerdict::Dropped(reason @ (DropReason::Foreign | DropReason::Untrusted))) => {
                    if let Some(held) = self.warnings.allow(reason.cause(), t) {
                        tracing::warn!(
                            "NatNet: dropped a {} ({from}){}",
                            reason.cause(),
                            suppressed_note(held)
                        );
                    }
                }
                Ok(DatagramVerdict::Resynced) => {
                    if let Some(held) = self.warnings.allow("resync", t) {
                        tracing::warn!(
                            "NatNet: frame numbers restarted, resynced on the new numbering{}",
                            suppressed_note(held)
                        );
                    }
                }
                Ok(_) => {}
            }
        }
    }

    /// Warns when SERVERINFO announces another transport than we listen on: the usual cause
    /// of a client that connects but never sees a frame.
    fn check_announced(&mut self, info: &natnet::ServerInfo) {
        let c = &info.connection;
        let mode = self.session.config().mode;
        let warning = if c.multicast != (mode == Mode::Multicast) {
            let streams = if c.multicast { "multicast" } else { "unicast" };
            Some(format!("Motive streams {streams}, but the client is in {mode:?} mode"))
        } else if let Some((group, port)) = self.multicast
            && (info.multicast_group() != group || c.data_port != port)
        {
            Some(format!(
                "Motive streams to {}:{}, but the client listens on {group}:{port}",
                info.multicast_group(),
                c.data_port
            ))
        } else {
            None
        };
        if let Some(warning) = warning
            && let Some(held) = self.warnings.allow("announced transport", self.clock.now())
        {
            tracing::warn!("{warning}{}", suppressed_note(held));
        }
    }

    /// Waits for one datagram (source, length, on the data socket?) or the session's next
    /// deadline, whichever is first; `None` after running the timers or a receive error.
    async fn receive(&mut self) -> Option<(SocketAddr, usize, bool)> {
        let clock = self.clock.clone();
        let wait = self.session.poll_timeout().map(|t| t.saturating_sub(clock.now()));
        let sleep = async {
            match wait {
                Some(d) => tokio::time::sleep(d).await,
                None => std::future::pending().await,
            }
        };
        let data = async {
            match &self.data {
                Some(s) => s.recv_from(&mut self.data_buf).await,
                None => std::future::pending().await,
            }
        };
        // Biased (a due timer first, so a stream of datagrams never starves the keepalive;
        // then command before data): at one instant, the same order every run, so a dry run
        // in simulated time is deterministic.
        let got = tokio::select! {
            biased;
            () = sleep => { self.session.handle_timeout(clock.now()); return None }
            got = self.command.recv_from(&mut self.buf) => got.map(|(n, f)| (f, n, false)),
            got = data => got.map(|(n, f)| (f, n, true)),
        };
        got.map_err(|e| tracing::debug!("NatNet receive: {e}")).ok()
    }
}

fn join_multicast(config: &ClientConfig) -> Result<UdpSocket, MocapError> {
    let bind = SocketAddr::V4(SocketAddrV4::new(Ipv4Addr::UNSPECIFIED, config.data_port));
    let group = config.multicast_group;
    let interface = match config.local {
        IpAddr::V4(ip) => ip,
        IpAddr::V6(_) => {
            return Err(MocapError::Config("NatNet multicast is IPv4: --local must be IPv4".into()));
        }
    };
    let what = |w: &str| format!("{w} (multicast data socket, group {group} on {interface})");
    let socket = Socket::new(Domain::IPV4, Type::DGRAM, Some(Protocol::UDP))
        .map_err(|e| socket_error(&what("create"), bind, e))?;
    socket.set_reuse_address(true).map_err(|e| socket_error(&what("SO_REUSEADDR"), bind, e))?;
    #[cfg(unix)]
    socket.set_reuse_port(true).map_err(|e| socket_error(&what("SO_REUSEPORT"), bind, e))?;
    socket.bind(&bind.into()).map_err(|e| socket_error(&what("bind"), bind, e))?;
    socket.join_multicast_v4(&group, &interface).map_err(|e| socket_error(&what("join"), bind, e))?;
    socket.set_nonblocking(true).map_err(|e| socket_error(&what("non-blocking"), bind, e))?;
    UdpSocket::from_std(socket.into()).map_err(|e| socket_error(&what("register"), bind, e))
}
