//! The live view and live control: the flight as Foxglove draws it, served over the
//! Foxglove WebSocket protocol while `rpf fly`, `rpf sim` and `rpf replay` run, and the
//! operator's goals and commands coming back the same way.
//!
//! [`Live`] owns a Foxglove context and its channels ([`channels`] defines them, `docs/live.md`
//! lists them): `/scene` (`foxglove.SceneUpdate`: arena, geofence, obstacles, each drone with
//! its goal, legs, safety radius, recent path and next setpoint), `/mocap/tf` (`foxglove.FrameTransforms`,
//! the recording's JSON), `/station/drones` (a JSON row per drone to plot: setpoint, gains,
//! battery, link quality, pose age) and `/station/log` (`foxglove.Log`). One logging call
//! feeds every sink of the context: the WebSocket server ([`Live::serve`]) and the flight's
//! recording ([`Live::record_into`]), so a recording opened in Foxglove looks like the view.
//!
//! Control ([`control`]) turns the clients' requests into [`Request`]s for the station loop,
//! which validates them against the flight (rpf-station owns those rules) and answers each.
//! The protocol has no authentication: control is on when the server is bound to loopback,
//! and bound anywhere else only when the operator asks for it. Every connection passes a
//! TCP front first ([`admission`], `front.rs`) that refuses an `Origin` or `Host` not of the
//! operator's tools: a web page in the operator's browser cannot reach the view.
#![forbid(unsafe_code)]

pub mod admission;
pub mod channels;
pub mod control;
mod drones;
mod front;
pub mod layout;
mod scene;
mod sink;

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use foxglove::messages::{Log, SceneUpdate, Timestamp, log::Level};
use foxglove::websocket::Capability;
use foxglove::{Channel, Context, PartialMetadata, RawChannel, WebSocketServerHandle};
use rpf_mocap::PoseFrame;
use rpf_station::{Fleet, Flight, LiveAccess};
use tokio::net::TcpListener;
use tokio::sync::mpsc;

pub use control::{GoalRequest, LiveRequest, Request};
pub use sink::Published;

/// The topic of [`channels::SCENE`].
pub const SCENE_TOPIC: &str = channels::SCENE.topic;
/// The topic of [`channels::DRONES`].
pub const DRONES_TOPIC: &str = channels::DRONES.topic;
/// The topic of [`channels::LOG`].
pub const LOG_TOPIC: &str = channels::LOG.topic;
/// The topic of [`channels::TRANSFORMS`], the recording's.
pub const TRANSFORMS_TOPIC: &str = channels::TRANSFORMS.topic;
/// The recording's world frame: the transforms' parent and the scene's frame.
pub use rpf_record::channels::mocap::WORLD_FRAME;

/// Why the live view could not be served.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LiveError {
    /// The port could not be bound (busy, or an address not of this machine).
    #[error("cannot serve the live view on {addr}: {source}")]
    Bind {
        /// The address asked for.
        addr: SocketAddr,
        /// The operating system's reason.
        #[source]
        source: std::io::Error,
    },
    /// The WebSocket server did not start behind the front.
    #[error("cannot serve the live view on {addr}: {source}")]
    Serve {
        /// The address asked for.
        addr: SocketAddr,
        /// The SDK's error.
        #[source]
        source: foxglove::FoxgloveError,
    },
    /// A channel could not be made (the SDK refused its schema).
    #[error("live channel {topic}: {source}")]
    Channel {
        /// The topic.
        topic: &'static str,
        /// The SDK's error.
        #[source]
        source: foxglove::FoxgloveError,
    },
}

/// A log line's level on `/station/log`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LogLevel {
    /// What happened (phases, legs, take-off, landing).
    Info,
    /// A failsafe or a refused command.
    Warning,
}

/// The live view of one flight (see the crate docs).
pub struct Live {
    context: Arc<Context>,
    scene: Channel<SceneUpdate>,
    transforms: Arc<RawChannel>,
    drones: Arc<RawChannel>,
    log: Channel<Log>,
    view: scene::SceneBuilder,
    rows: drones::Table,
    server: Option<WebSocketServerHandle>,
    /// The front that judges each connection before the server sees it.
    front: Option<front::Front>,
    /// The fleet file's additions to who may connect (`[live]`).
    access: LiveAccess,
    /// The recording's sink, taken off the context when the view ends: the recorder
    /// finishes its file once every sender is gone, whatever the server's tasks still hold.
    recording: Option<foxglove::SinkId>,
}

/// Where the view is served and whether it may be steered.
#[derive(Clone, Copy, Debug)]
pub struct Serving {
    /// The address the server listens on (the port chosen, if 0 was asked).
    pub addr: SocketAddr,
    /// Whether goals and services are taken (loopback, or the operator allowed it).
    pub control: bool,
    /// Where the Foxglove server listens behind the front (127.0.0.1), and whether that port
    /// is one browsers refuse to connect to (else a page that finds it could skip the front:
    /// warn the operator).
    pub internal: (SocketAddr, bool),
}

impl Live {
    /// The live view of `fleet`'s flight; nothing is served or recorded until
    /// [`Live::serve`] or [`Live::record_into`] adds a sink.
    pub fn new(fleet: &Fleet) -> Result<Self, LiveError> {
        let context = Context::new();
        let transforms = channels::json(&context, &channels::TRANSFORMS)?;
        let drones = channels::json(&context, &channels::DRONES)?;
        Ok(Live {
            // Typed channels: the SDK's types hold the encoding and descriptor (a test checks
            // them against the defs).
            scene: context.channel_builder(channels::SCENE.topic).build::<SceneUpdate>(),
            log: context.channel_builder(channels::LOG.topic).build::<Log>(),
            context,
            transforms,
            drones,
            view: scene::SceneBuilder::new(fleet),
            rows: drones::Table::new(fleet),
            server: None,
            front: None,
            access: fleet.live.clone(),
            recording: None,
        })
    }

    /// Serves the view on `addr` (port 0: a free one). Control is on when `addr` is loopback
    /// or `remote_control` is set; otherwise every goal and service is refused with the
    /// reason. Each connection is judged by its `Origin` and `Host` first ([`admission`]).
    /// Returns where it listens and the requests for the station loop.
    pub async fn serve(
        &mut self,
        addr: SocketAddr,
        remote_control: bool,
    ) -> Result<(Serving, mpsc::UnboundedReceiver<LiveRequest>), LiveError> {
        let listener = TcpListener::bind(addr).await.map_err(|source| LiveError::Bind { addr, source })?;
        let served = listener.local_addr().map_err(|source| LiveError::Bind { addr, source })?;
        let control = served.ip().is_loopback() || remote_control;
        let (tx, rx) = mpsc::unbounded_channel();
        let gate = control::Gate::new(tx, control, served);
        let (server, internal) = self.internal_server(&gate, served).await?;
        self.front =
            Some(front::start(listener, internal.0, admission::Admission::new(served, &self.access)));
        self.server = Some(server);
        Ok((Serving { addr: served, control, internal }, rx))
    }

    /// The Foxglove server on 127.0.0.1, on the first free port browsers refuse
    /// ([`front::INTERNAL_PORTS`]), else on any free one.
    async fn internal_server(
        &self,
        gate: &control::Gate,
        served: SocketAddr,
    ) -> Result<(WebSocketServerHandle, (SocketAddr, bool)), LiveError> {
        let loopback = std::net::Ipv4Addr::LOCALHOST;
        let ports = front::INTERNAL_PORTS.iter().map(|p| (*p, true)).chain([(0, false)]);
        let mut last = None;
        for (port, blocked) in ports {
            let started = self
                .context
                .websocket_server()
                .name("rpf")
                .bind(loopback.to_string(), port)
                .capabilities([Capability::ClientPublish, Capability::Services])
                .supported_encodings(["json"])
                .services(control::services(gate))
                .listener(Arc::new(gate.clone()))
                .start()
                .await;
            match started {
                Ok(server) => {
                    let at = SocketAddr::new(loopback.into(), server.port());
                    return Ok((server, (at, blocked)));
                }
                Err(e) => last = Some(e),
            }
        }
        let source = last.unwrap_or(foxglove::FoxgloveError::ServerAlreadyStarted);
        Err(LiveError::Serve { addr: served, source })
    }

    /// Connections the front refused (a foreign `Origin` or `Host`, a malformed or slow
    /// request head), each logged at WARN, the first ten one by one.
    pub fn refused_connections(&self) -> u64 {
        self.front.as_ref().map_or(0, front::Front::refused)
    }

    /// Hands every message the view logs on its own channels ([`channels::OWN`]; the
    /// recording writes the others itself) to `record`: the recorder's way into the same
    /// logging calls.
    pub fn record_into(&mut self, record: impl Fn(Published) + Send + Sync + 'static) {
        let sink = Arc::new(sink::RecordSink::new(record, &channels::OWN, scene::RECORDED_EVERY));
        let id = foxglove::Sink::id(&*sink);
        if let Some(old) = self.recording.replace(id) {
            self.context.remove_sink(old);
        }
        self.context.add_sink(sink);
    }

    /// A mocap frame: its bodies on `/mocap/tf`, stamped with `stamp` (the station clock's
    /// UNIX time).
    pub fn frame(&self, stamp: Duration, frame: &PoseFrame) {
        if self.transforms.has_sinks() {
            let json = rpf_record::channels::mocap::transforms_json(frame);
            self.transforms.log_with_meta(json.as_bytes(), at(stamp));
        }
    }

    /// A planner tick at station time `t`: the scene and the drones' rows.
    pub fn tick(&mut self, stamp: Duration, t: f64, flight: &Flight) {
        self.view.observe(flight);
        if self.scene.has_sinks() {
            let update = self.view.update(timestamp(stamp), flight);
            self.scene.log_with_meta(&update, at(stamp));
        }
        if self.drones.has_sinks() {
            let json = self.rows.json(t, flight);
            self.drones.log_with_meta(json.as_bytes(), at(stamp));
        }
    }

    /// An event for the operator's log.
    pub fn event(&self, stamp: Duration, level: LogLevel, text: &str) {
        let level = match level {
            LogLevel::Info => Level::Info,
            LogLevel::Warning => Level::Warning,
        };
        let log = Log {
            timestamp: Some(timestamp(stamp)),
            level: level as i32,
            message: text.to_owned(),
            name: "rpf".to_owned(),
            file: String::new(),
            line: 0,
        };
        self.log.log_with_meta(&log, at(stamp));
    }

    /// Stops serving (clients are disconnected) and recording.
    pub fn stop(&mut self) {
        self.front = None;
        if let Some(server) = self.server.take() {
            drop(server.stop());
        }
        if let Some(id) = self.recording.take() {
            self.context.remove_sink(id);
        }
    }
}

impl Drop for Live {
    fn drop(&mut self) {
        self.stop();
    }
}

/// A UNIX time as Foxglove's timestamp (saturating past 2106).
fn timestamp(stamp: Duration) -> Timestamp {
    let sec = u32::try_from(stamp.as_secs()).unwrap_or(u32::MAX);
    Timestamp::new(sec, stamp.subsec_nanos())
}

fn at(stamp: Duration) -> PartialMetadata {
    PartialMetadata::with_log_time(u64::try_from(stamp.as_nanos()).unwrap_or(u64::MAX))
}
