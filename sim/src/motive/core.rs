//! The simulated Motive's sans-IO core: requests in, datagrams out, time passed in.

use std::collections::{HashMap, VecDeque};
use std::net::{Ipv4Addr, SocketAddr, SocketAddrV4};
use std::time::Duration;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rpf_mocap::natnet::{
    self, ConnectionInfo, DataSet, FrameOfData, FrameTiming, ModelDef, RawSection, RigidBody, RigidBodyDef,
    ServerInfo, Version,
};
use rpf_mocap::{MocapError, Mode, Transmit, UpAxis};

use super::{Scene, SceneBody};

/// A body hidden from the cameras from `from` to `until` (server time since start): it stays
/// in the frame with tracking-valid clear and NaN pose, as Motive and AirStack's emulator
/// send lost bodies.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Occlusion {
    /// Streaming ID of the hidden body.
    pub id: i32,
    /// Start of the occlusion.
    pub from: Duration,
    /// End of the occlusion (exclusive).
    pub until: Duration,
}

/// The slowest server clock, in server seconds per real second.
pub const MIN_SPEED: f64 = 0.01;
/// The fastest server clock: 360 Hz at 100× is 36 000 datagrams a second, about what a
/// loopback socket and one decoding client sustain.
pub const MAX_SPEED: f64 = 100.0;

/// What goes wrong between the true scene and the client, all off by default.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Impairments {
    /// Standard deviation of Gaussian noise on each position axis, metres.
    pub position_noise: f32,
    /// Bodies hidden from the cameras for a while.
    pub occlusions: Vec<Occlusion>,
    /// Probability that a frame's datagram is not sent (its frame number is used anyway,
    /// so the client sees the gap).
    pub loss: f64,
    /// Mid-exposure → transmit delay; frames are sent this late and say so in their
    /// timestamps (what the client reports as server latency).
    pub latency: Duration,
    /// Seed of the noise and loss draws: the same seed gives the same stream.
    pub seed: u64,
}

/// How the simulated Motive streams.
#[derive(Debug, Clone, PartialEq)]
pub struct MotiveConfig {
    /// Bitstream version: 3.0 (Motive 2.x) or 4.1 (Motive 3.1+).
    pub version: Version,
    /// Frames per second, 100–360 Hz (OptiTrack camera rates the labs fly at).
    pub rate_hz: f64,
    /// Multicast to a group, or unicast to the clients that connected.
    pub mode: Mode,
    /// Multicast group and data port announced in SERVERINFO (port 1511 in Motive; tests use
    /// a free port).
    pub multicast_group: Ipv4Addr,
    /// The data port announced in SERVERINFO; the multicast destination port.
    pub data_port: u16,
    /// Up axis of the stream (Motive's "Up Axis"): the scene is Z-up, converted if Y.
    pub up_axis: UpAxis,
    /// HighResClockFrequency in SERVERINFO, ticks per second.
    pub clock_hz: u64,
    /// Unicast clients silent for this long are dropped, as Motive stops streaming to a
    /// client whose keepalives stop.
    pub client_timeout: Duration,
    /// Noise, occlusion, loss and latency.
    pub impairments: Impairments,
    /// Server seconds per real second: 1 for a live stand-in for Motive, more for a
    /// sped-up dry run, whose simulated drones live on a clock that many times faster. The
    /// server keeps `rate_hz` frames per second of *its* clock (so `rate_hz × speed` a
    /// real second: a sped-up flight sees the same pose rate as a real one), and every
    /// time above (occlusions, latency, frame timestamps) is server time. Only
    /// `client_timeout` stays real time, as clients send their keepalives on theirs.
    pub speed: f64,
}

impl MotiveConfig {
    /// NatNet `version` at `rate_hz` in `mode`, with Motive's default group and port.
    pub fn new(version: Version, rate_hz: f64, mode: Mode) -> Self {
        Self {
            version,
            rate_hz,
            mode,
            multicast_group: Ipv4Addr::new(239, 255, 42, 99),
            data_port: 1511,
            up_axis: UpAxis::Z,
            clock_hz: 10_000_000,
            client_timeout: Duration::from_secs(3),
            impairments: Impairments::default(),
            speed: 1.0,
        }
    }

    fn validate(&self) -> Result<(), MocapError> {
        if !(100.0..=360.0).contains(&self.rate_hz) {
            return Err(MocapError::Config(format!("rate {} Hz is outside 100–360 Hz", self.rate_hz)));
        }
        if !matches!((self.version.major, self.version.minor), (3, 0) | (4, 1)) {
            return Err(MocapError::Config(format!(
                "simulated Motive streams NatNet 3.0 or 4.1, not {}",
                self.version
            )));
        }
        if !(self.speed.is_finite() && (MIN_SPEED..=MAX_SPEED).contains(&self.speed)) {
            return Err(MocapError::Config(format!(
                "speed {} is outside {MIN_SPEED}–{MAX_SPEED} (server seconds per real second)",
                self.speed
            )));
        }
        let i = &self.impairments;
        if !(0.0..=1.0).contains(&i.loss)
            || i.position_noise.is_nan()
            || i.position_noise < 0.0
            || self.clock_hz == 0
        {
            return Err(MocapError::Config("loss must be in [0, 1], noise ≥ 0 and the clock > 0".into()));
        }
        Ok(())
    }
}

/// What the simulated Motive did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct MotiveCounters {
    /// Frames produced (including lost ones).
    pub frames: u64,
    /// Frames not sent because of simulated loss.
    pub lost: u64,
    /// Frame datagrams sent (one per destination).
    pub sent: u64,
    /// NAT_CONNECT answered.
    pub connects: u64,
    /// NAT_REQUEST_MODELDEF answered.
    pub modeldefs: u64,
    /// Unicast clients dropped for silence.
    pub clients_timed_out: u64,
}

/// The sans-IO simulated Motive (see the module docs).
pub struct MotiveCore {
    config: MotiveConfig,
    scene: Box<dyn Scene>,
    names: Vec<(i32, String)>,
    rng: ChaCha8Rng,
    noise: Option<Normal<f32>>,
    frame_number: i32,
    clients: HashMap<SocketAddr, Duration>,
    replies: VecDeque<Transmit>,
    frames: VecDeque<(Duration, Vec<u8>)>,
    scratch: Vec<SceneBody>,
    counters: MotiveCounters,
}

impl MotiveCore {
    /// A server streaming `scene` as configured.
    pub fn new(config: MotiveConfig, mut scene: Box<dyn Scene>) -> Result<Self, MocapError> {
        config.validate()?;
        let mut scratch = Vec::new();
        scene.poses(Duration::ZERO, &mut scratch);
        let names = scratch.iter().map(|b| (b.id, b.name.clone())).collect();
        let i = &config.impairments;
        let noise = (i.position_noise > 0.0).then(|| Normal::new(0.0, i.position_noise)).transpose();
        let noise = noise.map_err(|e| MocapError::Config(format!("position noise: {e}")))?;
        Ok(Self {
            rng: ChaCha8Rng::seed_from_u64(i.seed),
            noise,
            config,
            scene,
            names,
            frame_number: 0,
            clients: HashMap::new(),
            replies: VecDeque::new(),
            frames: VecDeque::new(),
            scratch,
            counters: MotiveCounters::default(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &MotiveConfig {
        &self.config
    }

    /// What happened so far.
    pub fn counters(&self) -> &MotiveCounters {
        &self.counters
    }

    /// The time between frames.
    pub fn period(&self) -> Duration {
        Duration::from_secs_f64(1.0 / self.config.rate_hz)
    }

    /// SERVERINFO as this server sends it.
    pub fn server_info(&self) -> ServerInfo {
        ServerInfo {
            application_name: "rpf simulated Motive".into(),
            server_version: Version::new(3, 1, 0, 0),
            protocol_version: self.config.version,
            high_res_clock_frequency: self.config.clock_hz,
            connection: ConnectionInfo {
                data_port: self.config.data_port,
                multicast: self.config.mode == Mode::Multicast,
                multicast_group: self.config.multicast_group.octets(),
            },
        }
    }

    /// MODELDEF: one rigid-body description per scene body, no markers.
    pub fn model_def(&self) -> ModelDef {
        let datasets = self
            .names
            .iter()
            .map(|(id, name)| {
                // The marker description after the offset: nMarkers = 0 (same bytes in 3.0
                // and 4.1; 4.0+ would follow with the marker names, of which there are none).
                let tail = 0i32.to_le_bytes().to_vec();
                DataSet::RigidBody(RigidBodyDef {
                    name: name.clone(),
                    id: *id,
                    parent_id: -1,
                    offset: [0.0; 3],
                    tail,
                })
            })
            .collect();
        ModelDef { datasets }
    }

    /// Handles one request received at `now` (server time since start) from `from`.
    pub fn handle_datagram(
        &mut self,
        now: Duration,
        from: SocketAddr,
        datagram: &[u8],
    ) -> Result<(), MocapError> {
        let header = natnet::MessageHeader::parse(datagram).map_err(|source| MocapError::Decode {
            id: None,
            len: datagram.len(),
            source,
        })?;
        let reply = match header.message_id {
            natnet::NAT_CONNECT => {
                self.counters.connects += 1;
                if self.config.mode == Mode::Unicast {
                    self.clients.insert(from, now);
                }
                Some(self.server_info().to_datagram().map_err(MocapError::Encode)?)
            }
            natnet::NAT_REQUEST_MODELDEF => {
                self.counters.modeldefs += 1;
                Some(self.model_def().to_datagram(self.config.version).map_err(MocapError::Encode)?)
            }
            natnet::NAT_KEEPALIVE => {
                if let Some(seen) = self.clients.get_mut(&from) {
                    *seen = now;
                }
                None
            }
            natnet::NAT_DISCONNECT => {
                self.clients.remove(&from);
                None
            }
            natnet::NAT_REQUEST => {
                let payload = &datagram[natnet::HEADER_LEN..];
                if payload.starts_with(b"FrameRate") {
                    let rate = (self.config.rate_hz as f32).to_le_bytes();
                    Some([&[natnet::NAT_RESPONSE as u8, 0, 4, 0][..], &rate].concat())
                } else {
                    Some(vec![natnet::NAT_UNRECOGNIZED_REQUEST as u8, 0, 0, 0])
                }
            }
            _ => None,
        };
        if let Some(payload) = reply {
            self.replies.push_back(Transmit { destination: from, payload });
        }
        Ok(())
    }

    /// Produces the frame whose cameras exposed at `now` (server time since start). It is
    /// sent `latency` later: [`Self::poll_frame`] releases it then.
    pub fn handle_tick(&mut self, now: Duration) -> Result<(), MocapError> {
        self.frame_number = self.frame_number.wrapping_add(1);
        self.counters.frames += 1;
        // Keepalives come on the client's clock, which is real time: in server time the
        // silence allowed is `speed` times as long.
        let timeout =
            Duration::try_from_secs_f64(self.config.client_timeout.as_secs_f64() * self.config.speed)
                .unwrap_or(Duration::MAX);
        let before = self.clients.len();
        self.clients.retain(|_, seen| now.saturating_sub(*seen) <= timeout);
        self.counters.clients_timed_out += (before - self.clients.len()) as u64;

        self.scratch.clear();
        self.scene.poses(now, &mut self.scratch);
        let up = self.config.up_axis;
        let imp = &self.config.impairments;
        let mut rigid_bodies = Vec::with_capacity(self.scratch.len());
        for body in &self.scratch {
            let hidden = imp.occlusions.iter().any(|o| o.id == body.id && (o.from..o.until).contains(&now));
            let mut position = body.position;
            if let Some(noise) = &self.noise {
                for c in &mut position {
                    *c += noise.sample(&mut self.rng);
                }
            }
            rigid_bodies.push(if hidden {
                RigidBody {
                    id: body.id,
                    position: [f32::NAN; 3],
                    orientation: [f32::NAN; 4],
                    mean_marker_error: 0.0,
                    params: 0,
                }
            } else {
                RigidBody {
                    id: body.id,
                    position: up.position_to_stream(position),
                    orientation: up.orientation_to_stream(body.orientation),
                    mean_marker_error: 0.0002,
                    params: 0x01,
                }
            });
        }
        if imp.loss > 0.0 && self.rng.random_bool(imp.loss) {
            self.counters.lost += 1;
            return Ok(());
        }
        let latency = imp.latency;
        let ticks = |d: Duration| (d.as_secs_f64() * self.config.clock_hz as f64) as u64;
        let mid = ticks(now);
        let empty = || RawSection { count: 0, payload: Vec::new() };
        let frame = FrameOfData {
            frame_number: self.frame_number,
            marker_sets: Vec::new(),
            other_markers: Vec::new(),
            rigid_bodies,
            skeletons: empty(),
            assets: empty(),
            labeled_markers: Vec::new(),
            force_plates: empty(),
            devices: empty(),
            timing: FrameTiming {
                timecode: 0,
                timecode_subframe: 0,
                timestamp: now.as_secs_f64(),
                camera_mid_exposure: mid,
                // The camera share of Motive's latency in the real capture (natnet.md §6).
                camera_data_received: mid + ticks(latency.mul_f64(0.85)),
                transmit: mid + ticks(latency),
                precision_timestamp_secs: 0,
                precision_timestamp_fractional_secs: 0,
            },
            params: 0,
        };
        let bytes = frame.to_datagram(self.config.version).map_err(MocapError::Encode)?;
        self.frames.push_back((now + latency, bytes));
        Ok(())
    }

    /// A reply to a request, to be sent now from the command socket.
    pub fn poll_reply(&mut self) -> Option<Transmit> {
        self.replies.pop_front()
    }

    /// The next frame due at `now`, with its destinations (the multicast group, or each live
    /// unicast client), to be sent from the data socket.
    pub fn poll_frame(&mut self, now: Duration) -> Option<(Vec<u8>, Vec<SocketAddr>)> {
        if self.frames.front().is_none_or(|(due, _)| *due > now) {
            return None;
        }
        let (_, bytes) = self.frames.pop_front()?;
        let destinations: Vec<SocketAddr> = match self.config.mode {
            Mode::Multicast => {
                vec![SocketAddr::V4(SocketAddrV4::new(self.config.multicast_group, self.config.data_port))]
            }
            Mode::Unicast => self.clients.keys().copied().collect(),
        };
        self.counters.sent += destinations.len() as u64;
        Some((bytes, destinations))
    }

    /// When the next queued frame is due, if any.
    pub fn poll_frame_timeout(&self) -> Option<Duration> {
        self.frames.front().map(|(due, _)| *due)
    }
}
