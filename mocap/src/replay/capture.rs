//! Replaying pcap / pcapng captures of NatNet traffic (Wireshark, tcpdump).
//!
//! `pcap-file` reads the container; `etherparse` the Ethernet/IP/UDP headers (it takes the
//! UDP payload from the UDP length, so the Ethernet padding tcpdump keeps on short
//! datagrams is not mistaken for NatNet bytes).
//!
//! pcap-file 2.0 returns a pcapng packet's raw timestamp ticks as if they were nanoseconds,
//! whatever the interface's `if_tsresol` (default microseconds): [`tick_duration`] applies
//! the resolution itself.

use std::collections::VecDeque;
use std::net::SocketAddr;
use std::path::Path;
use std::time::Duration;

use etherparse::{SlicedPacket, TransportSlice};
use pcap_file::DataLink;
use pcap_file::pcap::PcapReader;
use pcap_file::pcapng::blocks::interface_description::InterfaceDescriptionOption;
use pcap_file::pcapng::{Block, PcapNgReader};

use super::Recording;
use crate::{DEFAULT_COMMAND_PORT, DEFAULT_DATA_PORT, Error, Session, UpAxis};

const PCAPNG_MAGIC: [u8; 4] = [0x0a, 0x0d, 0x0d, 0x0a];

impl Recording {
    /// Reads a pcap or pcapng capture, re-decoding every UDP datagram to or from the NatNet
    /// ports 1510 and 1511 (see [`Self::from_capture_with_ports`]).
    pub fn from_capture(path: &Path, up_axis: UpAxis) -> Result<Self, Error> {
        Self::from_capture_with_ports(path, up_axis, &[DEFAULT_COMMAND_PORT, DEFAULT_DATA_PORT])
    }

    /// Like [`Self::from_capture`], for a server configured with other ports.
    pub fn from_capture_with_ports(path: &Path, up_axis: UpAxis, ports: &[u16]) -> Result<Self, Error> {
        let bytes = std::fs::read(path).map_err(|source| Error::File { path: path.to_path_buf(), source })?;
        let capture_error = |reason: String| Error::Capture { path: path.to_path_buf(), reason };
        let mut session = Session::passive(up_axis, None)?;
        let mut frames = VecDeque::new();
        let mut truncated = None;
        let mut feed = |t: Duration, link: DataLink, data: &[u8]| {
            let Some((from, payload)) = udp_payload(link, data, ports) else { return };
            if let Err(e) = session.handle_datagram(t, from, payload) {
                tracing::debug!("{}: datagram at {t:?}: {e}", path.display());
            }
            Self::from_session(&mut session, &mut frames);
        };
        if bytes.starts_with(&PCAPNG_MAGIC) {
            let mut reader = PcapNgReader::new(&bytes[..]).map_err(|e| capture_error(e.to_string()))?;
            // (link type, timestamp resolution) per interface id of the current section.
            let mut interfaces: Vec<(DataLink, u8)> = Vec::new();
            while let Some(block) = reader.next_block() {
                match block {
                    Ok(Block::SectionHeader(_)) => interfaces.clear(),
                    Ok(Block::InterfaceDescription(idb)) => {
                        let resolution = idb.options.iter().find_map(|o| match o {
                            InterfaceDescriptionOption::IfTsResol(r) => Some(*r),
                            _ => None,
                        });
                        interfaces.push((idb.linktype, resolution.unwrap_or(6)));
                    }
                    Ok(Block::EnhancedPacket(epb)) => {
                        let Some(&(link, resolution)) = interfaces.get(epb.interface_id as usize) else {
                            truncated = Some(format!("packet on undeclared interface {}", epb.interface_id));
                            break;
                        };
                        let ticks = u64::try_from(epb.timestamp.as_nanos()).unwrap_or(u64::MAX);
                        feed(tick_duration(ticks, resolution), link, &epb.data);
                    }
                    Ok(_) => {}
                    Err(e) => {
                        truncated = Some(e.to_string());
                        break;
                    }
                }
            }
        } else {
            let mut reader = PcapReader::new(&bytes[..]).map_err(|e| capture_error(e.to_string()))?;
            let link = reader.header().datalink;
            while let Some(packet) = reader.next_packet() {
                match packet {
                    Ok(p) => feed(p.timestamp, link, &p.data),
                    Err(e) => {
                        truncated = Some(e.to_string());
                        break;
                    }
                }
            }
        }
        Ok(Self { frames, counters: session.counters().clone(), truncated })
    }
}

/// A pcapng timestamp: `ticks` of 10^-r s, or of 2^-r s when the high bit of `resolution`
/// is set (pcapng `if_tsresol`).
fn tick_duration(ticks: u64, resolution: u8) -> Duration {
    let r = u32::from(resolution & 0x7f);
    if resolution & 0x80 != 0 {
        return Duration::from_secs_f64(ticks as f64 / 2f64.powi(r as i32));
    }
    match 10u64.checked_pow(r) {
        Some(per_second) => {
            let frac = u128::from(ticks % per_second) * 1_000_000_000 / u128::from(per_second);
            Duration::new(ticks / per_second, frac as u32)
        }
        None => Duration::ZERO,
    }
}

/// The source address and UDP payload of a NatNet datagram in a captured link-layer frame.
fn udp_payload<'a>(link: DataLink, data: &'a [u8], ports: &[u16]) -> Option<(SocketAddr, &'a [u8])> {
    let packet = match link {
        DataLink::ETHERNET => SlicedPacket::from_ethernet(data),
        DataLink::LINUX_SLL => SlicedPacket::from_linux_sll(data),
        DataLink::RAW | DataLink::IPV4 => SlicedPacket::from_ip(data),
        _ => return None,
    }
    .ok()?;
    let Some(TransportSlice::Udp(udp)) = packet.transport else { return None };
    if !ports.contains(&udp.source_port()) && !ports.contains(&udp.destination_port()) {
        return None;
    }
    let ip = match packet.net? {
        etherparse::NetSlice::Ipv4(v4) => std::net::IpAddr::V4(v4.header().source_addr()),
        etherparse::NetSlice::Ipv6(v6) => std::net::IpAddr::V6(v6.header().source_addr()),
        _ => return None,
    };
    Some((SocketAddr::new(ip, udp.source_port()), udp.payload()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pcapng_resolutions() {
        assert_eq!(tick_duration(1_509_240_000_123_456, 6), Duration::new(1_509_240_000, 123_456_000));
        assert_eq!(tick_duration(15_000_000_005, 9), Duration::new(15, 5));
        assert_eq!(tick_duration(3 << 10 | 512, 0x80 | 10), Duration::from_millis(3_500));
        assert_eq!(tick_duration(7, 0), Duration::from_secs(7));
    }
}
