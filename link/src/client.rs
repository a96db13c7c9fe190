//! The per-drone link the station uses: crazyflie-lib's `Crazyflie` with every await that
//! could hang bounded, typed errors, telemetry through the log subsystem and a clear
//! disconnected event. The same type drives a real radio link and a loopback one.

use std::time::Duration;

use crazyflie_lib::crazyflie_link::{self, LinkContext};
use crazyflie_lib::subsystems::log::{LogPeriod, LogStream};
use crazyflie_lib::{Crazyflie, TocCache, Value};
use futures::FutureExt;
use nalgebra::{UnitQuaternion, Vector3};

use crate::codec::CrtpSetpoint;
pub use crate::telemetry::{OnboardPose, POSE_VARIABLES, Supervisor, TELEMETRY_VARIABLES, Telemetry};

/// Bounds on the awaits of a [`DroneLink`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Timeouts {
    /// The whole handshake. crazyflie-lib's protocol-version and TOC waits never time out
    /// on their own; over radio an uncached TOC download takes seconds, hence 10 s.
    pub connect: Duration,
    /// One request that waits for an answer (param write, log block set-up). The firmware
    /// answers within milliseconds; 2 s covers a congested radio's retries.
    pub request: Duration,
}

impl Default for Timeouts {
    fn default() -> Self {
        Self { connect: Duration::from_secs(10), request: Duration::from_secs(2) }
    }
}

/// Why a connection could not be made.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ConnectError {
    /// The peer did not finish the handshake in time (a drone that is off, out of range,
    /// or a peer that never answers).
    #[error("{uri}: no complete handshake within {after:?} (is the Crazyflie on and in range?)")]
    Timeout {
        /// The drone.
        uri: String,
        /// The bound that passed.
        after: Duration,
    },
    /// No Crazyradio is plugged in (or it is not accessible).
    #[error(
        "{uri}: no Crazyradio found (looked for USB 1915:7777, radio index {radio}); plug one in, \
         check the udev rules, or fly in simulation"
    )]
    NoRadio {
        /// The drone.
        uri: String,
        /// The radio index the URI named.
        radio: String,
    },
    /// USB could not be used at all (libusb failed to start: no USB bus, no permission);
    /// crazyflie-link panics on this, and the panic is turned into this error.
    #[error("{uri}: USB unavailable, so no Crazyradio can be found (looked for USB 1915:7777): {reason}")]
    Usb {
        /// The drone.
        uri: String,
        /// What libusb or crazyradio reported.
        reason: String,
    },
    /// A UDP link could not be opened, or its peer did not answer.
    #[error(transparent)]
    Udp(#[from] crate::udp::UdpError),
    /// crazyflie-lib or crazyflie-link refused the connection.
    #[error("{uri}: {source}")]
    Link {
        /// The drone.
        uri: String,
        /// What the library said.
        source: crazyflie_lib::Error,
    },
}

/// Why a command failed on a connected drone.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LinkError {
    /// The drone did not answer in time.
    #[error("{uri}: {what}: no answer within {after:?}")]
    Timeout {
        /// The drone.
        uri: String,
        /// The operation.
        what: &'static str,
        /// The bound that passed.
        after: Duration,
    },
    /// The library reported an error (including a lost link).
    #[error("{uri}: {what}: {source}")]
    Lib {
        /// The drone.
        uri: String,
        /// The operation.
        what: &'static str,
        /// What the library said.
        source: crazyflie_lib::Error,
    },
    /// The library panicked on what the drone sent (crazyflie-lib 0.8.2 indexes a log data
    /// packet without checking its length, docs/link.md); the panic was caught here.
    #[error("{uri}: {what}: crazyflie-lib panicked on a malformed packet: {reason}")]
    Malformed {
        /// The drone.
        uri: String,
        /// The operation.
        what: &'static str,
        /// The panic's message.
        reason: String,
    },
}

/// A link statistics snapshot; `None` where the link type has no such measure (USB).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LinkStatistics {
    /// Share of packets acknowledged, 0..1.
    pub link_quality: Option<f32>,
    /// Data packets sent per second.
    pub uplink_rate: Option<f32>,
    /// Packets received per second.
    pub downlink_rate: Option<f32>,
    /// Radio transactions per second, null packets included.
    pub radio_send_rate: Option<f32>,
    /// Mean retries per acknowledged packet.
    pub avg_retries: Option<f32>,
}

/// A connected drone.
pub struct DroneLink {
    cf: Crazyflie,
    uri: String,
    timeouts: Timeouts,
}

impl DroneLink {
    /// Runs crazyflie-lib's handshake over an open link, bounded by `timeouts.connect`.
    pub async fn connect_from_link<T: TocCache>(
        link: crazyflie_link::Connection,
        uri: &str,
        toc_cache: T,
        timeouts: Timeouts,
    ) -> Result<Self, ConnectError> {
        let handshake = Crazyflie::connect_from_link(link, toc_cache);
        match tokio::time::timeout(timeouts.connect, handshake).await {
            Err(_) => Err(ConnectError::Timeout { uri: uri.to_owned(), after: timeouts.connect }),
            Ok(Err(source)) => Err(ConnectError::Link { uri: uri.to_owned(), source }),
            Ok(Ok(cf)) => Ok(Self { cf, uri: uri.to_owned(), timeouts }),
        }
    }

    /// Opens a radio (or USB) link by URI, e.g. `radio://0/80/2M/E7E7E7E701`, and connects.
    /// Opening the link and the handshake together are bounded by `timeouts.connect`.
    pub async fn connect_uri<T: TocCache>(
        context: &LinkContext,
        uri: &str,
        toc_cache: T,
        timeouts: Timeouts,
    ) -> Result<Self, ConnectError> {
        // rusb panics when libusb cannot start (no USB bus, e.g. in a container), and
        // crazyradio unwraps the dead radio thread's channel: catch that at this edge.
        let open = std::panic::AssertUnwindSafe(context.open_link(uri)).catch_unwind();
        let opened = tokio::time::timeout(timeouts.connect, open)
            .await
            .map_err(|_| ConnectError::Timeout { uri: uri.to_owned(), after: timeouts.connect })?;
        let opened =
            opened.map_err(|panic| ConnectError::Usb { uri: uri.to_owned(), reason: panic_text(&panic) })?;
        let link = opened.map_err(|e| link_open_error(uri, e))?;
        Self::connect_from_link(link, uri, toc_cache, timeouts).await
    }

    /// Opens a UDP link (cflib's framing: CrazySim, `rpf sim --serve`) and connects.
    /// The probe's answer and the handshake together are bounded by `timeouts.connect`.
    pub async fn connect_udp<T: TocCache>(
        addr: std::net::SocketAddr,
        toc_cache: T,
        timeouts: Timeouts,
    ) -> Result<Self, ConnectError> {
        let uri = format!("udp://{addr}");
        let start = tokio::time::Instant::now();
        let link = crate::udp::open(addr, timeouts.connect).await?;
        let left = timeouts.connect.saturating_sub(start.elapsed());
        let handshake =
            Self::connect_from_link(link, &uri, toc_cache, Timeouts { connect: left, ..timeouts });
        handshake.await.map_err(|e| match e {
            ConnectError::Timeout { uri, .. } => ConnectError::Timeout { uri, after: timeouts.connect },
            other => other,
        })
    }

    /// The URI this link was opened with.
    pub fn uri(&self) -> &str {
        &self.uri
    }

    /// The underlying crazyflie-lib handle, for what this type does not wrap.
    pub fn crazyflie(&self) -> &Crazyflie {
        &self.cf
    }

    fn lib(&self, what: &'static str) -> impl FnOnce(crazyflie_lib::Error) -> LinkError + '_ {
        move |source| LinkError::Lib { uri: self.uri.clone(), what, source }
    }

    async fn bounded<T>(
        &self,
        what: &'static str,
        future: impl Future<Output = crazyflie_lib::Result<T>>,
    ) -> Result<T, LinkError> {
        match tokio::time::timeout(self.timeouts.request, future).await {
            Err(_) => Err(LinkError::Timeout { uri: self.uri.clone(), what, after: self.timeouts.request }),
            Ok(result) => result.map_err(self.lib(what)),
        }
    }

    /// Streams one setpoint. Returns once queued: setpoints are not acknowledged.
    pub async fn send_setpoint(&self, setpoint: CrtpSetpoint) -> Result<(), LinkError> {
        let c = &self.cf.commander;
        let sent = match setpoint {
            CrtpSetpoint::Position { position_m: [x, y, z], yaw_deg } => {
                c.setpoint_position(x, y, z, yaw_deg).await
            }
            CrtpSetpoint::VelocityWorld { velocity_mps: [vx, vy, vz], yaw_rate_deg_s } => {
                c.setpoint_velocity_world(vx, vy, vz, yaw_rate_deg_s).await
            }
            CrtpSetpoint::Hover { vx_body_mps, vy_body_mps, yaw_rate_deg_s, z_distance_m } => {
                c.setpoint_hover(vx_body_mps, vy_body_mps, yaw_rate_deg_s, z_distance_m).await
            }
            CrtpSetpoint::Stop => c.setpoint_stop().await,
        };
        sent.map_err(self.lib("send setpoint"))
    }

    /// Hands control back to the high-level commander after streamed setpoints; send it
    /// before a high-level land, or the setpoint watchdog locks the drone.
    pub async fn notify_setpoint_stop(&self) -> Result<(), LinkError> {
        self.cf.commander.notify_setpoint_stop(0).await.map_err(self.lib("notify setpoint stop"))
    }

    /// Sends a motion-capture pose to the drone's estimator (port 6, full floats).
    pub async fn send_external_pose(
        &self,
        position: Vector3<f32>,
        attitude: UnitQuaternion<f32>,
    ) -> Result<(), LinkError> {
        let q = attitude.quaternion();
        let pose =
            self.cf.localization.external_pose.send_external_pose(position.into(), [q.i, q.j, q.k, q.w]);
        pose.await.map_err(self.lib("send external pose"))
    }

    /// High-level take-off to an absolute height, keeping the present yaw.
    pub async fn take_off(&self, height_m: f32, duration: Duration) -> Result<(), LinkError> {
        let hl = &self.cf.high_level_commander;
        hl.take_off(height_m, None, duration.as_secs_f32(), None).await.map_err(self.lib("take off"))
    }

    /// High-level landing to an absolute height, keeping the present yaw.
    pub async fn land(&self, height_m: f32, duration: Duration) -> Result<(), LinkError> {
        let hl = &self.cf.high_level_commander;
        hl.land(height_m, None, duration.as_secs_f32(), None).await.map_err(self.lib("land"))
    }

    /// High-level go-to an absolute position and yaw (radians).
    pub async fn go_to(
        &self,
        position_m: Vector3<f32>,
        yaw_rad: f32,
        duration: Duration,
    ) -> Result<(), LinkError> {
        let [x, y, z] = position_m.into();
        let hl = &self.cf.high_level_commander;
        let go = hl.go_to(x, y, z, yaw_rad, duration.as_secs_f32(), false, false, None);
        go.await.map_err(self.lib("go to"))
    }

    /// Arms (or disarms) the motors.
    pub async fn arm(&self, arm: bool) -> Result<(), LinkError> {
        self.cf.supervisor.send_arming_request(arm).await.map_err(self.lib("arm"))
    }

    /// Emergency stop: motors off, the drone locks until rebooted.
    pub async fn emergency_stop(&self) -> Result<(), LinkError> {
        self.cf.supervisor.send_emergency_stop().await.map_err(self.lib("emergency stop"))
    }

    /// Emergency-stop watchdog keepalive: after the first, the drone stops itself when
    /// 1000 ms pass without one, a guard against the station itself dying.
    pub async fn emergency_stop_keepalive(&self) -> Result<(), LinkError> {
        self.cf.supervisor.send_emergency_stop_watchdog().await.map_err(self.lib("emergency-stop keepalive"))
    }

    /// Carries out one [`crate::session::SessionAction`].
    pub async fn apply(&self, action: crate::session::SessionAction) -> Result<(), LinkError> {
        use crate::session::{DroneCommand, SessionAction};
        match action {
            SessionAction::NotifySetpointStop => self.notify_setpoint_stop().await,
            SessionAction::Keepalive => self.emergency_stop_keepalive().await,
            SessionAction::Command(command) => match command {
                DroneCommand::Setpoint(setpoint) => self.send_setpoint(setpoint).await,
                DroneCommand::TakeOff { height_m, duration } => self.take_off(height_m, duration).await,
                DroneCommand::Land { height_m, duration } => self.land(height_m, duration).await,
                DroneCommand::GoTo { position_m, yaw_rad, duration } => {
                    self.go_to(position_m.into(), yaw_rad, duration).await
                }
                DroneCommand::Arm(arm) => self.arm(arm).await,
                DroneCommand::EmergencyStop => self.emergency_stop().await,
            },
        }
    }

    /// Writes a param and waits for the drone's confirmation.
    pub async fn set_param(&self, name: &str, value: impl Into<Value>) -> Result<(), LinkError> {
        let value = value.into();
        self.bounded("set param", self.cf.param.set(name, value)).await
    }

    /// Starts a telemetry log block (battery, power state, supervisor state, the position
    /// estimate and its Kalman variances) at `period`
    /// (10 ms to 2.55 s).
    pub async fn start_telemetry(&self, period: Duration) -> Result<TelemetryStream<'_>, LinkError> {
        let block = self.start_block(&TELEMETRY_VARIABLES, period, &TELEMETRY_STEPS).await?;
        Ok(TelemetryStream { block })
    }

    /// Starts the pose log block (`stateEstimate.x/y/z` and `.yaw`, floats: 16 bytes) at
    /// `period` (10 ms to 2.55 s): the drone's own position for a fleet positioned on board
    /// (Lighthouse, Loco, CrazySim), which the station plans on instead of Motive's.
    pub async fn start_pose_log(&self, period: Duration) -> Result<PoseStream<'_>, LinkError> {
        let block = self.start_block(&POSE_VARIABLES, period, &POSE_STEPS).await?;
        Ok(PoseStream { block })
    }

    async fn start_block(
        &self,
        variables: &[&str],
        period: Duration,
        steps: &'static LogSteps,
    ) -> Result<LogBlock<'_>, LinkError> {
        let mut block = self.bounded(steps.create, self.cf.log.create_block()).await?;
        for name in variables {
            self.bounded(steps.add, block.add_variable(name)).await?;
        }
        let period = LogPeriod::from_millis(period.as_millis().try_into().unwrap_or(u64::MAX))
            .map_err(self.lib(steps.period))?;
        let stream = self.bounded(steps.start, block.start(period)).await?;
        Ok(LogBlock { link: self, stream, what: steps.sample })
    }

    /// Link statistics now.
    pub async fn link_statistics(&self) -> LinkStatistics {
        let s = self.cf.link_service.get_statistics().await;
        LinkStatistics {
            link_quality: s.link_quality,
            uplink_rate: s.uplink_rate,
            downlink_rate: s.downlink_rate,
            radio_send_rate: s.radio_send_rate,
            avg_retries: s.avg_retries,
        }
    }

    /// Resolves when the link is lost or closed, with the reason: the station's
    /// "disconnected" event. Cancel-safe; it waits as long as the link lives.
    pub async fn disconnected(&self) -> String {
        self.cf.wait_disconnect().await
    }

    /// Closes the link.
    pub async fn disconnect(self) {
        self.cf.disconnect().await;
    }
}

/// What each step of starting and reading a log block is called in its errors.
struct LogSteps {
    create: &'static str,
    add: &'static str,
    period: &'static str,
    start: &'static str,
    sample: &'static str,
}

const TELEMETRY_STEPS: LogSteps = LogSteps {
    create: "create telemetry block",
    add: "add telemetry variable",
    period: "telemetry period",
    start: "start telemetry",
    sample: "telemetry sample",
};

const POSE_STEPS: LogSteps = LogSteps {
    create: "create pose log block",
    add: "add pose log variable",
    period: "pose log period",
    start: "start pose log",
    sample: "pose sample",
};

/// A started log block; dropping it deletes the block on the drone.
struct LogBlock<'a> {
    link: &'a DroneLink,
    stream: LogStream,
    what: &'static str,
}

impl LogBlock<'_> {
    /// The next sample, bounded by the request timeout: a log stream that stops (lost link)
    /// gives a timeout error instead of waiting forever.
    ///
    /// A log packet too short for the block panics inside crazyflie-lib 0.8.2's
    /// `LogStream::next` (docs/link.md, "Upstream bugs"); that panic is caught at this
    /// boundary and the sample is an error ([`LinkError::Malformed`]): the packet was already
    /// taken off the stream, which stays usable for the next one.
    async fn next(&self) -> Result<crazyflie_lib::subsystems::log::LogData, LinkError> {
        let what = self.what;
        let next = std::panic::AssertUnwindSafe(self.stream.next()).catch_unwind();
        match self.link.bounded(what, next.map(Ok)).await? {
            Ok(data) => data.map_err(self.link.lib(what)),
            Err(panic) => {
                let (uri, reason) = (self.link.uri.clone(), panic_text(&panic));
                Err(LinkError::Malformed { uri, what, reason })
            }
        }
    }
}

fn value_of(data: &crazyflie_lib::subsystems::log::LogData, name: &str) -> f64 {
    data.data.get(name).map(Value::to_f64_lossy).unwrap_or(f64::NAN)
}

/// Started telemetry; dropping it deletes the log block on the drone.
pub struct TelemetryStream<'a> {
    block: LogBlock<'a>,
}

impl TelemetryStream<'_> {
    /// The next sample ([`LogBlock::next`]'s bound and panic containment).
    pub async fn next(&self) -> Result<Telemetry, LinkError> {
        let data = self.block.next().await?;
        let value = |name: &str| value_of(&data, name);
        let mm = |name: &str| (value(name) / 1000.0) as f32;
        let var = |name: &str| value(name) as f32;
        Ok(Telemetry {
            timestamp_ms: data.timestamp,
            battery_v: value("pm.vbat") as f32,
            power_state: value("pm.state") as i8,
            supervisor_bits: value("supervisor.info") as u16,
            estimate_m: [mm("stateEstimateZ.x"), mm("stateEstimateZ.y"), mm("stateEstimateZ.z")],
            position_variance_m2: [var("kalman.varPX"), var("kalman.varPY"), var("kalman.varPZ")],
        })
    }
}

/// A started pose log block; dropping it deletes the block on the drone.
pub struct PoseStream<'a> {
    block: LogBlock<'a>,
}

impl PoseStream<'_> {
    /// The next pose ([`LogBlock::next`]'s bound and panic containment).
    pub async fn next(&self) -> Result<OnboardPose, LinkError> {
        let data = self.block.next().await?;
        let value = |name: &str| value_of(&data, name) as f32;
        Ok(OnboardPose {
            timestamp_ms: data.timestamp,
            position_m: [value("stateEstimate.x"), value("stateEstimate.y"), value("stateEstimate.z")],
            yaw_rad: value("stateEstimate.yaw").to_radians(),
        })
    }
}

fn panic_text(panic: &(dyn std::any::Any + Send)) -> String {
    panic
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| panic.downcast_ref::<&str>().map(|s| (*s).to_owned()))
        .unwrap_or_else(|| "crazyflie-link panicked".to_owned())
}

fn link_open_error(uri: &str, error: crazyflie_link::Error) -> ConnectError {
    use crazyflie_link::crazyradio;
    match error {
        crazyflie_link::Error::CrazyradioError(crazyradio::Error::NotFound) => ConnectError::NoRadio {
            uri: uri.to_owned(),
            radio: uri.strip_prefix("radio://").and_then(|r| r.split('/').next()).unwrap_or("?").to_owned(),
        },
        other => ConnectError::Link { uri: uri.to_owned(), source: crazyflie_lib::Error::LinkError(other) },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_radio_names_what_was_looked_for() {
        let error = link_open_error(
            "radio://0/80/2M/E7E7E7E701",
            crazyflie_link::Error::CrazyradioError(crazyflie_link::crazyradio::Error::NotFound),
        );
        let message = error.to_string();
        assert!(message.contains("no Crazyradio found"), "{message}");
        assert!(message.contains("1915:7777") && message.contains("radio index 0"), "{message}");
    }
}
