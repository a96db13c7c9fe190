//! Releases before CRTP protocol 12, through crazyflie-lib 0.8.2: the connection wrapper that
//! lets the library talk to them, and the firmware facts the link decides by.
//!
//! crazyflie-lib 0.8.2 refuses every drone whose protocol is outside 12–13
//! (`MIN_SUPPORTED_PROTOCOL_VERSION`) before it sends anything else, although all it uses
//! besides the supervisor port (TOC v2, log blocks v2, params, generic setpoints, the
//! high-level commander's `*_2` commands, external poses) exists unchanged from protocol 7
//! (firmware 2023.11) on. So the check is contained here, at the one place packets pass:
//! [`CompatConnection`] reads the drone's real protocol version out of its answer and, for
//! protocol 7–11, hands the library 12 instead. What the library would send to the supervisor
//! port (absent before 12) is never asked of it on such a drone: [`crate::DroneLink`] sends
//! arming, the emergency stop and its keepalive on the release's own ports through
//! [`CompatConnection`]'s raw path ([`RawSender`]), encoded by [`crate::codec`].
//!
//! Reproduction of the refusal this contains: a drone (or `rpf sim --firmware 2025.09`)
//! answering `d1 00 0a 00 00 00` to crazyflie-lib's `d1 00` fails `connect_from_link` with
//! "Protocol version not supported: supported range is 12-13, found 10" (docs/link.md).

use std::sync::{Arc, Mutex, PoisonError};

use async_trait::async_trait;
use crazyflie_lib::crazyflie_link::{self, ConnectionStatus, ConnectionTrait, Packet, RadioLinkStatistics};

use crate::codec::{Uplink, port};

/// The oldest protocol rpf flies: firmware 2023.11 (firmware.md). Older releases have not
/// been checked against what crazyflie-lib sends.
pub const MIN_PROTOCOL: u8 = 7;
/// The newest protocol crazyflie-lib 0.8.2 accepts.
pub const MAX_PROTOCOL: u8 = crazyflie_lib::MAX_SUPPORTED_PROTOCOL_VERSION;
/// The first protocol with the supervisor port (port 9): arming, emergency stop, state.
pub const SUPERVISOR_PORT_PROTOCOL: u8 = 12;

/// The stock releases of each protocol version (`CRTP_PROTOCOL_VERSION` in
/// `src/modules/interface/crtp.h` at each release tag; firmware.md).
pub fn releases_of(protocol: u8) -> &'static str {
    match protocol {
        0..=6 => "a release before 2023.11",
        7 => "2023.11",
        8 => "2024.10",
        9 => "2025.02",
        10 => "2025.09 or 2025.12.1",
        11 => "a development build between 2025.12.1 and 2026.04",
        12 => "2026.04 or 2026.08",
        13 => "a release after 2026.08",
        _ => "a release newer than rpf knows",
    }
}

/// What to do about a drone whose protocol rpf does not fly.
pub fn advice(protocol: u8) -> &'static str {
    if protocol < MIN_PROTOCOL {
        "update the Crazyflie's firmware (cfclient, or `cfloader flash`) to 2023.11 or later"
    } else {
        "this rpf's crazyflie-lib predates the drone's firmware: update rpf, or flash a release it knows"
    }
}

/// What a drone's firmware is, as it answered at connect.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FirmwareInfo {
    /// The CRTP protocol version it reported.
    pub protocol: u8,
    /// Its release tag (`V_STAG`, e.g. `2025.09`), if it answered the request.
    pub release: Option<String>,
}

impl FirmwareInfo {
    /// Whether the drone has the supervisor port (protocol 12 on); before it arming goes by
    /// the platform port and the emergency stop by the localization port.
    pub fn has_supervisor_port(&self) -> bool {
        self.protocol >= SUPERVISOR_PORT_PROTOCOL
    }
}

impl std::fmt::Display for FirmwareInfo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.release {
            Some(tag) => write!(f, "firmware {tag} (protocol {})", self.protocol),
            None => write!(f, "firmware protocol {} ({})", self.protocol, releases_of(self.protocol)),
        }
    }
}

/// The protocol version the drone reported, shared between the wrapper (which reads it) and
/// the link (which decides by it).
#[derive(Clone, Debug, Default)]
pub struct ReportedProtocol(Arc<Mutex<Option<u8>>>);

impl ReportedProtocol {
    /// The version, once the drone has answered.
    pub fn get(&self) -> Option<u8> {
        *self.0.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn set(&self, version: u8) {
        *self.0.lock().unwrap_or_else(PoisonError::into_inner) = Some(version);
    }
}

/// Sends packets of our own codec past crazyflie-lib, on the same connection.
#[derive(Clone)]
pub struct RawSender(Arc<crazyflie_link::Connection>);

impl RawSender {
    /// Sends one packet; like crazyflie-lib's setpoints, it is not acknowledged.
    pub async fn send(&self, packet: &Uplink) -> Result<(), crazyflie_link::Error> {
        let mut bytes = Vec::with_capacity(crate::codec::MAX_PACKET);
        packet.encode(&mut bytes);
        self.0.send_packet(Packet::from(bytes)).await
    }
}

/// The `ConnectionTrait` crazyflie-lib runs over: the real link, with the protocol-version
/// answer of a protocol 7–11 drone presented as 12 (see the module's doc).
pub struct CompatConnection {
    inner: Arc<crazyflie_link::Connection>,
    protocol: ReportedProtocol,
}

impl CompatConnection {
    /// Wraps `link`; returns the wrapper, what it learns of the protocol, and the raw path.
    pub fn wrap(link: crazyflie_link::Connection) -> (Self, ReportedProtocol, RawSender) {
        let inner = Arc::new(link);
        let protocol = ReportedProtocol::default();
        let raw = RawSender(inner.clone());
        (Self { inner, protocol: protocol.clone() }, protocol, raw)
    }
}

/// The answer crazyflie-lib should see for a drone that reported `version`: 12 for the
/// releases this module carries (7–11), the version itself otherwise (so that the library's
/// own refusal still names it).
pub fn presented_protocol(version: u8) -> u8 {
    if (MIN_PROTOCOL..SUPERVISOR_PORT_PROTOCOL).contains(&version) {
        crazyflie_lib::MIN_SUPPORTED_PROTOCOL_VERSION
    } else {
        version
    }
}

/// Reads (and, for protocol 7–11, rewrites) a protocol-version answer; other packets pass.
fn present(packet: Packet, protocol: &ReportedProtocol) -> Packet {
    let is_version_answer = packet.get_port() == port::PLATFORM
        && packet.get_channel() == 1
        && packet.get_data().len() >= 2
        && packet.get_data()[0] == 0x00;
    if !is_version_answer {
        return packet;
    }
    let version = packet.get_data()[1];
    protocol.set(version);
    let mut data = packet.get_data().clone();
    data[1] = presented_protocol(version);
    Packet::new(port::PLATFORM, 1, data)
}

#[async_trait]
impl ConnectionTrait for CompatConnection {
    async fn wait_close(&self) -> String {
        self.inner.wait_close().await
    }

    async fn close(&self) {
        self.inner.close().await
    }

    async fn status(&self) -> ConnectionStatus {
        self.inner.status().await
    }

    async fn wait_disconnect(&self) {
        self.inner.wait_disconnect().await
    }

    async fn send_packet(&self, packet: Packet) -> crazyflie_link::error::Result<()> {
        self.inner.send_packet(packet).await
    }

    async fn recv_packet(&self) -> crazyflie_link::error::Result<Packet> {
        let packet = self.inner.recv_packet().await?;
        Ok(present(packet, &self.protocol))
    }

    async fn link_statistics(&self) -> Option<RadioLinkStatistics> {
        self.inner.link_statistics().await
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn answer(version: u8) -> Packet {
        Packet::new(port::PLATFORM, 1, vec![0x00, version, 0, 0, 0])
    }

    #[test]
    fn releases_before_protocol_12_are_presented_as_12_and_remembered() {
        for version in 7..=11 {
            let protocol = ReportedProtocol::default();
            let seen = present(answer(version), &protocol);
            assert_eq!(seen.get_data()[1], 12, "protocol {version}");
            assert_eq!(seen.get_data()[2..], [0, 0, 0]);
            assert_eq!(protocol.get(), Some(version));
        }
    }

    #[test]
    fn supported_and_unknown_versions_pass_unchanged() {
        for version in [0, 6, 12, 13, 14, 200] {
            let protocol = ReportedProtocol::default();
            assert_eq!(present(answer(version), &protocol).get_data()[1], version);
            assert_eq!(protocol.get(), Some(version));
        }
    }

    #[test]
    fn other_packets_are_not_touched() {
        let protocol = ReportedProtocol::default();
        // The firmware-version answer shares the channel; a setpoint shares nothing.
        let tag = Packet::new(port::PLATFORM, 1, b"\x012025.09".to_vec());
        assert_eq!(present(tag, &protocol).get_data(), &b"\x012025.09".to_vec());
        let short = Packet::new(port::PLATFORM, 1, vec![0x00]);
        assert_eq!(present(short, &protocol).get_data(), &vec![0x00]);
        assert_eq!(protocol.get(), None);
    }

    #[test]
    fn the_firmware_is_named_by_its_tag_or_its_protocol() {
        let tagged = FirmwareInfo { protocol: 10, release: Some("2025.09".into()) };
        assert_eq!(tagged.to_string(), "firmware 2025.09 (protocol 10)");
        assert!(!tagged.has_supervisor_port());
        let untagged = FirmwareInfo { protocol: 12, release: None };
        assert_eq!(untagged.to_string(), "firmware protocol 12 (2026.04 or 2026.08)");
        assert!(untagged.has_supervisor_port());
    }
}
