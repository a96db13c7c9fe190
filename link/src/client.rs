//! The per-drone link the station uses: crazyflie-lib's `Crazyflie` with every await that
//! could hang bounded, typed errors, telemetry through the log subsystem and a clear
//! disconnected event. The same type drives a real radio link and a loopback one.

use std::time::Duration;

use crazyflie_lib::crazyflie_link::{self, LinkContext};
use crazyflie_lib::{Crazyflie, TocCache, Value};
use nalgebra::{UnitQuaternion, Vector3};

use crate::codec::{CrtpSetpoint, Uplink};
use crate::compat::{self, CompatConnection, FirmwareInfo, RawSender};
use crate::stop::StopMeans;
pub use crate::telemetry::{
    BATTERY_VARIABLES, POSE_VARIABLES, PoseLogSample, SupervisorInfo, TELEMETRY_VARIABLES, Telemetry,
};
pub use logs::{PoseStream, TelemetryStream};

mod logs;
pub mod usb;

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
    #[error(
        "{uri}: USB unavailable, so no Crazyradio can be found (looked for USB 1915:7777): {reason}; {hint}",
        hint = usb::USB_HINT
    )]
    Usb {
        /// The drone.
        uri: String,
        /// What libusb or crazyradio reported.
        reason: String,
    },
    /// A Crazyradio is plugged in but this user may not open it (no udev rule).
    #[error("{uri}: the Crazyradio (USB 1915:7777, radio index {radio}) is there but may not be opened: {hint}", hint = usb::UDEV_HINT)]
    Denied {
        /// The drone.
        uri: String,
        /// The radio index the URI named.
        radio: String,
    },
    /// The drone's firmware speaks a CRTP protocol rpf does not fly: it is refused before
    /// anything else is sent, naming its release and the release needed.
    #[error(
        "{uri}: firmware protocol {protocol} ({releases}) is not supported: rpf flies protocol {min}-{max} \
         (firmware 2023.11 or later); {advice}",
        releases = compat::releases_of(*protocol),
        min = compat::MIN_PROTOCOL,
        max = compat::MAX_PROTOCOL,
        advice = compat::advice(*protocol)
    )]
    UnsupportedFirmware {
        /// The drone.
        uri: String,
        /// The protocol version it reported.
        protocol: u8,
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
    /// The drone's log TOC lacks a variable a block needs (a firmware without that group).
    #[error("{uri}: the {block} log block needs `{variable}`, which the drone's firmware does not log")]
    MissingVariable {
        /// The drone.
        uri: String,
        /// The block ("telemetry", "pose").
        block: &'static str,
        /// The variable, `group.name`.
        variable: String,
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

impl LinkError {
    /// Whether the library says the link is gone (its channels closed): every later call on
    /// it fails at once, so a caller stops asking rather than spin on the answer. A value the
    /// library could not decode (also its error) is not this.
    pub fn is_disconnected(&self) -> bool {
        matches!(self, LinkError::Lib { source: crazyflie_lib::Error::Disconnected, .. })
    }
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
    firmware: FirmwareInfo,
    raw: RawSender,
}

impl DroneLink {
    /// Runs crazyflie-lib's handshake over an open link, bounded by `timeouts.connect`.
    pub async fn connect_from_link<T: TocCache>(
        link: crazyflie_link::Connection,
        uri: &str,
        toc_cache: T,
        timeouts: Timeouts,
    ) -> Result<Self, ConnectError> {
        let (link, protocol, raw) = CompatConnection::wrap(link);
        let link = crazyflie_link::Connection::new(Box::new(link));
        let handshake = Crazyflie::connect_from_link(link, toc_cache);
        let cf = match tokio::time::timeout(timeouts.connect, handshake).await {
            Err(_) => return Err(ConnectError::Timeout { uri: uri.to_owned(), after: timeouts.connect }),
            Ok(Err(crazyflie_lib::Error::ProtocolVersionNotSupported { found, .. })) => {
                return Err(ConnectError::UnsupportedFirmware { uri: uri.to_owned(), protocol: found });
            }
            Ok(Err(source)) => return Err(ConnectError::Link { uri: uri.to_owned(), source }),
            Ok(Ok(cf)) => cf,
        };
        // The library checked the version it was shown, so the drone has answered.
        let protocol = protocol.get().unwrap_or(crazyflie_lib::MIN_SUPPORTED_PROTOCOL_VERSION);
        // The release tag is for the operator only: a drone that does not answer it flies.
        let tag = tokio::time::timeout(timeouts.request, cf.platform.firmware_version()).await;
        let release = tag.ok().and_then(Result::ok).map(|t| t.trim_end_matches('\0').to_owned());
        let firmware = FirmwareInfo { protocol, release };
        Ok(Self { cf, uri: uri.to_owned(), timeouts, firmware, raw })
    }

    /// The drone's firmware, as it answered at connect.
    pub fn firmware(&self) -> &FirmwareInfo {
        &self.firmware
    }

    async fn send_raw(&self, what: &'static str, packet: Uplink) -> Result<(), LinkError> {
        self.raw.send(&packet).await.map_err(|e| LinkError::Lib {
            uri: self.uri.clone(),
            what,
            source: crazyflie_lib::Error::LinkError(e),
        })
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
        // crazyradio unwraps the dead radio thread's channel: checked first and kept quiet
        // at this edge (`usb`).
        let open = usb::quietly(context.open_link(uri));
        let opened = tokio::time::timeout(timeouts.connect, open)
            .await
            .map_err(|_| ConnectError::Timeout { uri: uri.to_owned(), after: timeouts.connect })?;
        let opened = opened.map_err(|reason| ConnectError::Usb { uri: uri.to_owned(), reason })?;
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

    /// Arms (or disarms) the motors: on the supervisor port from protocol 12, on the
    /// platform port before it (the only arming those releases have).
    pub async fn arm(&self, arm: bool) -> Result<(), LinkError> {
        if self.firmware.has_supervisor_port() {
            self.cf.supervisor.send_arming_request(arm).await.map_err(self.lib("arm"))
        } else {
            self.send_raw("arm", Uplink::PlatformArm { arm }).await
        }
    }

    /// Emergency stop by the release's first means ([`StopMeans::of`]): motors off, the
    /// drone locks until rebooted. Sent, not confirmed: the drone's telemetry confirms it.
    pub async fn emergency_stop(&self) -> Result<(), LinkError> {
        self.emergency_stop_by(StopMeans::of(&self.firmware)[0]).await
    }

    /// Emergency stop by one given means.
    pub async fn emergency_stop_by(&self, means: StopMeans) -> Result<(), LinkError> {
        match means {
            StopMeans::SupervisorPort => {
                self.cf.supervisor.send_emergency_stop().await.map_err(self.lib("emergency stop"))
            }
            StopMeans::LocalizationPort => self.send_raw("emergency stop", Uplink::LegacyEmergencyStop).await,
            StopMeans::Param => self.set_param("stabilizer.stop", 1u8).await,
        }
    }

    /// Emergency-stop watchdog keepalive: after the first, the drone stops itself when
    /// 1000 ms pass without one, a guard against the station itself dying. The supervisor
    /// port's from protocol 12, the localization port's before it.
    pub async fn emergency_stop_keepalive(&self) -> Result<(), LinkError> {
        if self.firmware.has_supervisor_port() {
            let keepalive = self.cf.supervisor.send_emergency_stop_watchdog();
            keepalive.await.map_err(self.lib("emergency-stop keepalive"))
        } else {
            self.send_raw("emergency-stop keepalive", Uplink::LegacyEmergencyStopWatchdog).await
        }
    }

    /// Carries out one [`crate::session::SessionAction`].
    pub async fn apply(&self, action: crate::session::SessionAction) -> Result<(), LinkError> {
        use crate::session::{DroneCommand, SessionAction};
        match action {
            SessionAction::NotifySetpointStop => self.notify_setpoint_stop().await,
            SessionAction::Keepalive => self.emergency_stop_keepalive().await,
            SessionAction::Stop(means) => self.emergency_stop_by(means).await,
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

fn panic_text(panic: &(dyn std::any::Any + Send)) -> String {
    panic
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| panic.downcast_ref::<&str>().map(|s| (*s).to_owned()))
        .unwrap_or_else(|| "crazyflie-link panicked".to_owned())
}

fn link_open_error(uri: &str, error: crazyflie_link::Error) -> ConnectError {
    use crazyflie_link::crazyradio;
    let radio = || uri.strip_prefix("radio://").and_then(|r| r.split('/').next()).unwrap_or("?").to_owned();
    match error {
        crazyflie_link::Error::CrazyradioError(crazyradio::Error::NotFound) => {
            ConnectError::NoRadio { uri: uri.to_owned(), radio: radio() }
        }
        crazyflie_link::Error::CrazyradioError(crazyradio::Error::UsbError(rusb::Error::Access)) => {
            ConnectError::Denied { uri: uri.to_owned(), radio: radio() }
        }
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
        let error = link_open_error(
            "radio://1/80/2M/E7E7E7E701",
            crazyflie_link::Error::CrazyradioError(crazyflie_link::crazyradio::Error::UsbError(
                rusb::Error::Access,
            )),
        );
        let message = error.to_string();
        assert!(message.contains("radio index 1) is there but may not be opened"), "{message}");
        assert!(message.contains("99-bitcraze.rules") && !message.contains('\n'), "{message}");
    }
}
