//! The NatNet client as a sans-IO state machine.
//!
//! [`NatNetSession`] holds everything a NatNet client decides: when to send NAT_CONNECT and
//! NAT_REQUEST_MODELDEF, when a unicast keepalive is due, which bitstream version decodes
//! frames, which Streaming ID has which name, and which datagrams to drop. It never touches
//! a socket or a clock: input is pushed with the time as an argument (`handle_*`), output is
//! pulled (`poll_*`), as in quinn-proto. [`crate::LiveClient`] drives it over tokio sockets;
//! replay drives it from recorded datagrams ([`NatNetSession::passive`]); tests drive it in
//! virtual time.
//!
//! Polling order after any `handle_*` call: drain [`NatNetSession::poll_transmit`], then
//! [`NatNetSession::poll_event`], then sleep until [`NatNetSession::poll_timeout`] and call
//! [`NatNetSession::handle_timeout`].

use std::collections::{HashMap, VecDeque};
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use natnet::{DataSet, Decoder, Message, ModelDef, ParsePolicy, ServerInfo, Version};

use crate::{FrameStats, MocapError, PoseFrame, UpAxis};

/// How Motive transmits frames ("Transmission Type" in its streaming settings).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Mode {
    /// Frames go to a multicast group (Motive's default); any number of clients listen.
    #[default]
    Multicast,
    /// Frames go to the socket that sent NAT_CONNECT, for as long as it sends keepalives.
    Unicast,
}

/// What a [`NatNetSession`] needs to know; every interval has a default that works with Motive.
#[derive(Debug, Clone)]
pub struct NatNetConfig {
    /// Motive's command address (port 1510 by default).
    pub server: SocketAddr,
    /// Multicast or unicast.
    pub mode: Mode,
    /// The stream's up axis; poses come out Z-up either way.
    pub up_axis: UpAxis,
    /// Resend NAT_CONNECT this often until SERVERINFO arrives (UDP may lose it).
    pub connect_retry: Duration,
    /// Unicast keepalive period. The natnet.md rule is "≤ 1 s"; 500 ms leaves room for one
    /// lost keepalive before the SDK's 1 s cadence would have sent its second.
    pub keepalive_interval: Duration,
    /// Least time between two NAT_REQUEST_MODELDEF, so a stream full of unknown ids (a body
    /// added in Motive but whose description is slow to come) does not flood the server.
    pub modeldef_retry: Duration,
    /// The server port frames must come from (Motive's Data Port, 1511, on a real Motive);
    /// `None` accepts frames from any port of the server's address on the data path (the
    /// simulated Motive streams from a free port).
    pub frame_port: Option<u16>,
    /// A frame whose number is not above the last one passed on is dropped as a duplicate
    /// or older frame, unless this long has passed since the last frame passed on: then
    /// Motive is taken to have restarted its numbering and the stream resyncs on it.
    pub resync_after: Duration,
    /// A frame number this many frames or more below the last one passed on resyncs at once
    /// (a restart of Motive, a wrapped counter, or a stray far-ahead number before it): no
    /// switch or second path delays a frame by that much.
    pub resync_frames: u32,
}

impl NatNetConfig {
    /// Defaults for a server at `server` (its command address).
    pub fn new(server: SocketAddr, mode: Mode) -> Self {
        Self {
            server,
            mode,
            up_axis: UpAxis::Z,
            connect_retry: Duration::from_secs(1),
            keepalive_interval: Duration::from_millis(500),
            modeldef_retry: Duration::from_secs(1),
            frame_port: None,
            resync_after: Duration::from_secs(1),
            resync_frames: 1000,
        }
    }
}

/// A datagram for the server's command port.
#[derive(Debug, Clone, PartialEq, Eq)]
#[must_use]
pub struct Transmit {
    /// Where to send it.
    pub destination: SocketAddr,
    /// The whole NatNet datagram.
    pub payload: Vec<u8>,
}

/// The local socket a datagram arrived on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Inbound {
    /// The socket that sent NAT_CONNECT: command responses, and the frames in unicast.
    Command,
    /// The multicast data socket (the group's port): the frames in multicast.
    Data,
}

/// What became of one datagram.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum DatagramVerdict {
    /// Used: a server message, or a frame passed on as [`Event::Frame`].
    Accepted,
    /// A frame that resynced the stream on a restarted frame numbering (and passed on).
    Resynced,
    /// Dropped, for this reason (and counted in [`Counters`]).
    Dropped(DropReason),
}

/// Why a datagram was dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum DropReason {
    /// From another IP address than the server's.
    Foreign,
    /// From the server's address but not on its path: a command response not from the
    /// command port or not on the command socket, a frame not on the data path.
    Untrusted,
    /// A frame whose number was already passed on.
    Duplicate,
    /// A frame older than the last one passed on.
    Older,
    /// A frame before SERVERINFO.
    Early,
}

impl DropReason {
    /// A short name of the reason, for logs and rate limits.
    pub fn cause(self) -> &'static str {
        match self {
            Self::Foreign => "datagram from a foreign address",
            Self::Untrusted => "datagram from the server's address off its path",
            Self::Duplicate => "duplicate frame",
            Self::Older => "frame older than the last one",
            Self::Early => "frame before SERVERINFO",
        }
    }
}

/// What the session learned from a datagram.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Event {
    /// SERVERINFO arrived: the server's name, versions and clock.
    Connected(ServerInfo),
    /// MODELDEF arrived and now names this many rigid bodies.
    Models(usize),
    /// A frame of data, decoded.
    Frame(PoseFrame),
}

/// Counts of what the session received and did; nothing is dropped without being counted.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Counters {
    /// Datagrams handed to the session.
    pub datagrams: u64,
    /// Datagrams dropped because they came from an address other than the server's.
    pub foreign: u64,
    /// Datagrams from the server's address dropped because they were off its path: command
    /// responses (SERVERINFO, MODELDEF, …) not from its command port or not on the command
    /// socket, frames not on the configured data path.
    pub untrusted: u64,
    /// Frames dropped because their number was already passed on (the same frame by two
    /// paths, a duplicating switch).
    pub duplicates: u64,
    /// Frames dropped because their number is below the last one passed on (reordered).
    pub older: u64,
    /// Frames that resynced the stream on a new frame numbering (see
    /// [`NatNetConfig::resync_after`]); passed on, and counted in `frames` too.
    pub resyncs: u64,
    /// Datagrams that did not decode.
    pub decode_errors: u64,
    /// Frames dropped because they came before SERVERINFO (bitstream version unknown).
    pub early_frames: u64,
    /// Frames decoded.
    pub frames: u64,
    /// Messages of other ids (responses, echoes, client requests seen in a capture).
    pub other: u64,
    /// NAT_CONNECT sent.
    pub connects_sent: u64,
    /// NAT_REQUEST_MODELDEF sent.
    pub modeldef_requests: u64,
    /// NAT_KEEPALIVE sent.
    pub keepalives_sent: u64,
}

/// The client's state machine (see the module docs).
#[derive(Debug)]
pub struct NatNetSession {
    config: NatNetConfig,
    passive: bool,
    info: Option<ServerInfo>,
    decoder: Option<Decoder>,
    names: HashMap<i32, Arc<str>>,
    transmits: VecDeque<Transmit>,
    events: VecDeque<Event>,
    next_connect: Option<Duration>,
    next_keepalive: Option<Duration>,
    last_modeldef_request: Option<Duration>,
    /// Number and receive time of the last frame passed on.
    last_frame: Option<(i32, Duration)>,
    counters: Counters,
    stats: FrameStats,
}

impl NatNetSession {
    /// A client of the server in `config`; call [`Self::handle_timeout`] once to start the
    /// handshake.
    pub fn new(config: NatNetConfig) -> Self {
        Self {
            config,
            passive: false,
            info: None,
            decoder: None,
            names: HashMap::new(),
            transmits: VecDeque::new(),
            events: VecDeque::new(),
            next_connect: Some(Duration::ZERO),
            next_keepalive: None,
            last_modeldef_request: None,
            last_frame: None,
            counters: Counters::default(),
            stats: FrameStats::default(),
        }
    }

    /// A listener that only decodes (replaying a recording or a capture): it sends nothing,
    /// accepts datagrams from any address and, until a SERVERINFO is seen, decodes frames
    /// with `version` if given.
    pub fn passive(up_axis: UpAxis, version: Option<Version>) -> Result<Self, MocapError> {
        let unspecified = SocketAddr::from(([0, 0, 0, 0], 0));
        let mut s = Self::new(NatNetConfig { up_axis, ..NatNetConfig::new(unspecified, Mode::Multicast) });
        s.passive = true;
        s.next_connect = None;
        if let Some(v) = version {
            s.decoder = Some(decoder_for(v)?);
        }
        Ok(s)
    }

    /// SERVERINFO, once it arrived.
    pub fn server_info(&self) -> Option<&ServerInfo> {
        self.info.as_ref()
    }

    /// Streaming ID → rigid-body name, from the latest MODELDEF.
    pub fn names(&self) -> &HashMap<i32, Arc<str>> {
        &self.names
    }

    /// What was received and sent so far.
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// Gap, rate and latency statistics of the frames so far.
    pub fn stats(&self) -> &FrameStats {
        &self.stats
    }

    /// The configuration this session runs with.
    pub fn config(&self) -> &NatNetConfig {
        &self.config
    }

    /// Handles one datagram received at `now` from `from`, on a socket not told (in memory,
    /// or a recording): only the addresses are checked, as by [`Self::handle_datagram_on`].
    /// Errors are counted; the caller decides whether to log them.
    pub fn handle_datagram(
        &mut self,
        now: Duration,
        from: SocketAddr,
        datagram: &[u8],
    ) -> Result<(), MocapError> {
        self.handle(now, None, from, datagram).map(|_| ())
    }

    /// Handles one datagram received at `now` from `from` on the local socket `via`, and
    /// says what became of it. Trust (not in a passive session):
    /// - from another IP address than the server's: dropped ([`Counters::foreign`]);
    /// - SERVERINFO, MODELDEF and every other response only from the server's command
    ///   address (IP and port) on the command socket, frames only on the data path (the
    ///   data socket in multicast, the command socket in unicast) and from the server's
    ///   data source (`is_its_data_source`: [`NatNetConfig::frame_port`] if set, else the
    ///   data port SERVERINFO announced or the command port): anything else from the
    ///   server's address is dropped ([`Counters::untrusted`]), a second Motive on the same
    ///   host and group among it;
    /// - each frame number is passed on once: duplicates and older frames are dropped
    ///   ([`Counters::duplicates`], [`Counters::older`]) unless the numbering restarted
    ///   (a new SERVERINFO, [`NatNetConfig::resync_after`] without a frame passed on, or a
    ///   number [`NatNetConfig::resync_frames`] below the last).
    pub fn handle_datagram_on(
        &mut self,
        now: Duration,
        via: Inbound,
        from: SocketAddr,
        datagram: &[u8],
    ) -> Result<DatagramVerdict, MocapError> {
        self.handle(now, Some(via), from, datagram)
    }

    fn handle(
        &mut self,
        now: Duration,
        via: Option<Inbound>,
        from: SocketAddr,
        datagram: &[u8],
    ) -> Result<DatagramVerdict, MocapError> {
        self.counters.datagrams += 1;
        let result = match self.screen(via, from, datagram) {
            Some(reason) => Ok(DatagramVerdict::Dropped(reason)),
            None => self.decode(now, datagram),
        };
        match result {
            Ok(DatagramVerdict::Dropped(reason)) => {
                let c = &mut self.counters;
                match reason {
                    DropReason::Foreign => c.foreign += 1,
                    DropReason::Untrusted => c.untrusted += 1,
                    DropReason::Duplicate => c.duplicates += 1,
                    DropReason::Older => c.older += 1,
                    DropReason::Early => c.early_frames += 1,
                }
            }
            Ok(_) => {}
            Err(_) => self.counters.decode_errors += 1,
        }
        result
    }

    /// Why a datagram is not to be trusted, if it is not (see [`Self::handle_datagram_on`]).
    fn screen(&self, via: Option<Inbound>, from: SocketAddr, datagram: &[u8]) -> Option<DropReason> {
        if self.passive {
            return None;
        }
        let server = self.config.server;
        if from.ip() != server.ip() {
            return Some(DropReason::Foreign);
        }
        // An undecodable header is left to `decode`, which counts it.
        let id = natnet::MessageHeader::parse(datagram).ok()?.message_id;
        let trusted = if id == natnet::NAT_FRAMEOFDATA {
            let data_path = match self.config.mode {
                Mode::Multicast => Inbound::Data,
                Mode::Unicast => Inbound::Command,
            };
            via.is_none_or(|v| v == data_path) && self.is_its_data_source(from)
        } else {
            via.is_none_or(|v| v == Inbound::Command) && from == server
        };
        (!trusted).then_some(DropReason::Untrusted)
    }

    /// Whether a frame from `from` (the server's IP) comes from this server's stream:
    /// [`NatNetConfig::frame_port`] if set; else, once SERVERINFO told it, the data port
    /// the server announced (Motive streams from it: 1511 → 1511 in a capture of Motive
    /// 2.1) or its command port (a server that streams from its command socket, as rpf's
    /// simulated Motive does). Another Motive on the same host and multicast group (two
    /// simulated ones) streams from its own command port and is dropped as untrusted.
    /// Before SERVERINFO no frame is decoded anyway ([`DropReason::Early`]).
    fn is_its_data_source(&self, from: SocketAddr) -> bool {
        if let Some(port) = self.config.frame_port {
            return port == from.port();
        }
        match &self.info {
            Some(info) => {
                from.port() == info.connection.data_port || from.port() == self.config.server.port()
            }
            None => true,
        }
    }

    /// Whether frame `number`, received at `now`, is passed on (see
    /// [`NatNetConfig::resync_after`]).
    fn admit(&mut self, number: i32, now: Duration) -> Result<DatagramVerdict, DropReason> {
        let verdict = match self.last_frame {
            None => DatagramVerdict::Accepted,
            Some((last, at)) => {
                let delta = i64::from(number) - i64::from(last);
                if delta > 0 {
                    DatagramVerdict::Accepted
                } else if delta <= -i64::from(self.config.resync_frames)
                    || now.saturating_sub(at) >= self.config.resync_after
                {
                    DatagramVerdict::Resynced
                } else if delta == 0 {
                    return Err(DropReason::Duplicate);
                } else {
                    return Err(DropReason::Older);
                }
            }
        };
        if verdict == DatagramVerdict::Resynced {
            self.counters.resyncs += 1;
        }
        self.last_frame = Some((number, now));
        Ok(verdict)
    }

    fn decode(&mut self, now: Duration, datagram: &[u8]) -> Result<DatagramVerdict, MocapError> {
        let header = natnet::MessageHeader::parse(datagram).map_err(|e| MocapError::decode(datagram, e))?;
        match header.message_id {
            natnet::NAT_SERVERINFO => {
                let info = ServerInfo::parse(datagram).map_err(|e| MocapError::decode(datagram, e))?;
                self.decoder = Some(decoder_for(info.protocol_version)?);
                self.next_connect = None;
                // A (re)started server numbers its frames anew.
                self.last_frame = None;
                if !self.passive {
                    if self.config.mode == Mode::Unicast {
                        self.next_keepalive = Some(now.saturating_add(self.config.keepalive_interval));
                    }
                    self.request_modeldef(now);
                }
                self.info = Some(info.clone());
                self.events.push_back(Event::Connected(info));
            }
            natnet::NAT_MODELDEF => {
                let Some(decoder) = self.decoder else { return Err(MocapError::VersionUnknown) };
                // Compatible: only names and ids are needed, and it keeps descriptions of a
                // newer layout (4.2's rotation offset) as opaque bytes instead of failing.
                let model = ModelDef::parse(datagram, decoder.version())
                    .map_err(|e| MocapError::decode(datagram, e))?;
                self.names = rigid_body_names(&model);
                self.events.push_back(Event::Models(self.names.len()));
            }
            natnet::NAT_FRAMEOFDATA => {
                let Some(decoder) = self.decoder else {
                    return Ok(DatagramVerdict::Dropped(DropReason::Early));
                };
                let decoded = decoder.parse(datagram).map_err(|e| MocapError::decode(datagram, e))?;
                let Message::FrameOfData(frame) = decoded.message() else {
                    return Ok(DatagramVerdict::Accepted);
                };
                let verdict = match self.admit(frame.frame_number, now) {
                    Ok(v) => v,
                    Err(reason) => return Ok(DatagramVerdict::Dropped(reason)),
                };
                let clock_hz = self.info.as_ref().map_or(0, |i| i.high_res_clock_frequency);
                let mut unknown = false;
                let pose = PoseFrame::from_natnet(frame, now, clock_hz, self.config.up_axis, |id| {
                    let name = self.names.get(&id).cloned();
                    unknown |= name.is_none();
                    name
                });
                if (unknown || pose.models_changed) && !self.passive {
                    self.request_modeldef(now);
                }
                self.counters.frames += 1;
                self.stats.observe(&pose);
                self.events.push_back(Event::Frame(pose));
                return Ok(verdict);
            }
            _ => self.counters.other += 1,
        }
        Ok(DatagramVerdict::Accepted)
    }

    fn request_modeldef(&mut self, now: Duration) {
        let due =
            self.last_modeldef_request.is_none_or(|t| now >= t.saturating_add(self.config.modeldef_retry));
        if due {
            self.last_modeldef_request = Some(now);
            self.counters.modeldef_requests += 1;
            self.send(vec![natnet::NAT_REQUEST_MODELDEF as u8, 0, 0, 0]);
        }
    }

    fn send(&mut self, payload: Vec<u8>) {
        self.transmits.push_back(Transmit { destination: self.config.server, payload });
    }

    /// Runs the timers due at `now`: NAT_CONNECT retries and unicast keepalives. Extra calls
    /// are no-ops.
    pub fn handle_timeout(&mut self, now: Duration) {
        if let Some(at) = self.next_connect
            && now >= at
        {
            self.counters.connects_sent += 1;
            self.send(connect_datagram());
            self.next_connect = Some(now.saturating_add(self.config.connect_retry));
        }
        if let Some(at) = self.next_keepalive
            && now >= at
        {
            self.counters.keepalives_sent += 1;
            self.send(natnet::command::keepalive_datagram().to_vec());
            self.next_keepalive = Some(now.saturating_add(self.config.keepalive_interval));
        }
    }

    /// When [`Self::handle_timeout`] should next be called.
    pub fn poll_timeout(&self) -> Option<Duration> {
        [self.next_connect, self.next_keepalive].into_iter().flatten().min()
    }

    /// The next datagram to send to the server.
    pub fn poll_transmit(&mut self) -> Option<Transmit> {
        self.transmits.pop_front()
    }

    /// The next thing learned.
    pub fn poll_event(&mut self) -> Option<Event> {
        self.events.pop_front()
    }
}

/// NAT_CONNECT in the NatNet 4.x form (sender block, then "bitstream 0.0.0.0": stream the
/// server's current version), which NatNet 3.x servers also accept.
fn connect_datagram() -> Vec<u8> {
    natnet::command::connect_request_with(natnet::command::ConnectOptions::default())
        .map(|r| r.as_bytes().to_vec())
        .unwrap_or_else(|_| vec![natnet::NAT_CONNECT as u8, 0, 0, 0])
}

/// The decoder for a server's bitstream version. NatNet 4.2 and later keep the 4.1 frame
/// layout (only MODELDEF gained a rigid-body rotation offset, which we do not need), so they
/// decode with the 4.1 layout; before 3.0 the frame layout differs and is rejected.
fn decoder_for(version: Version) -> Result<Decoder, MocapError> {
    let layout = if version.at_least(4, 2) { Version::V4_1 } else { version };
    Decoder::new(layout)
        .map(|d| d.with_policy(ParsePolicy::Strict))
        .map_err(|_| MocapError::UnsupportedVersion(version))
}

fn rigid_body_names(model: &ModelDef) -> HashMap<i32, Arc<str>> {
    model
        .datasets
        .iter()
        .filter_map(|d| match d {
            DataSet::RigidBody(rb) => Some((rb.id, Arc::from(rb.name.as_str()))),
            _ => None,
        })
        .collect()
}

#[cfg(test)]
mod tests;
