//! Replaying pcap / pcapng captures of NatNet traffic (Wireshark, tcpdump).
//!
//! `pcap-file` reads the container; `etherparse` the Ethernet/IP/UDP headers (it takes the
//! UDP payload from the UDP length, so the Ethernet padding tcpdump keeps on short
//! datagrams is not mistaken for NatNet bytes).
//!
//! pcap-file 2.0 returns a pcapng packet's raw timestamp ticks as if they were nanoseconds,
//! whatever the interface's `if_tsresol` (default microseconds): [`tick_duration`] applies
//! the resolution itself.

use std::net::SocketAddr;
use std::path::Path;
use std::time::Duration;

use etherparse::{SlicedPacket, TransportSlice};
use pcap_file::DataLink;
use pcap_file::pcap::PcapParser;
use pcap_file::pcapng::blocks::interface_description::InterfaceDescriptionOption;
use pcap_file::pcapng::{Block, PcapNgParser};

use super::{Recording, Redecoder};
use crate::{DEFAULT_COMMAND_PORT, DEFAULT_DATA_PORT, MocapError, UpAxis};

const PCAPNG_MAGIC: [u8; 4] = [0x0a, 0x0d, 0x0d, 0x0a];

impl Recording {
    /// Reads a pcap or pcapng capture, re-decoding every UDP datagram to or from the NatNet
    /// ports 1510 and 1511 (see [`Self::from_capture_with_ports`]).
    pub fn from_capture(path: &Path, up_axis: UpAxis) -> Result<Self, MocapError> {
        Self::from_capture_with_ports(path, up_axis, &[DEFAULT_COMMAND_PORT, DEFAULT_DATA_PORT])
    }

    /// Like [`Self::from_capture`], for a server configured with other ports.
    pub fn from_capture_with_ports(path: &Path, up_axis: UpAxis, ports: &[u16]) -> Result<Self, MocapError> {
        // A capture is held whole: only its being a regular file bounds it (not /dev/zero).
        let bytes = rpf_files::read(path, u64::MAX, "a capture")
            .map_err(|source| MocapError::File { path: path.to_path_buf(), source })?;
        let mut decoder = Redecoder::new(path, up_axis)?;
        let mut feed = |t: Duration, link: DataLink, data: &[u8]| {
            let Some((from, payload)) = udp_payload(link, data, ports) else { return };
            decoder.feed(t, from, payload);
        };
        let truncated = if bytes.starts_with(&PCAPNG_MAGIC) {
            read_pcapng(&bytes, &mut feed).map_err(|e| e.into_error(path))?
        } else {
            read_pcap(&bytes, &mut feed).map_err(|e| e.into_error(path))?
        };
        Ok(decoder.finish(truncated))
    }
}

/// The latest timestamp a capture may hold, s since the UNIX epoch: 2106-02-07, where
/// classic pcap's 32-bit seconds end. A later pcapng timestamp is a corrupt packet (or a
/// tick count read at the wrong resolution), and the replay would wait centuries for it.
pub const MAX_CAPTURE_SECS: u64 = u32::MAX as u64;

/// Why reading a capture failed, before the path is known.
enum CaptureFault {
    /// The container does not open.
    Open(String),
    /// A packet at this byte offset cannot be replayed.
    Packet(usize, String),
}

impl CaptureFault {
    fn into_error(self, path: &Path) -> MocapError {
        match self {
            Self::Open(reason) => MocapError::Capture { path: path.to_path_buf(), reason },
            Self::Packet(offset, reason) => {
                MocapError::Malformed { path: path.to_path_buf(), offset, reason }
            }
        }
    }
}

/// Feeds every packet of a pcapng capture; `Ok(Some(why))` when it ends early (cut off).
fn read_pcapng(
    bytes: &[u8],
    feed: &mut impl FnMut(Duration, DataLink, &[u8]),
) -> Result<Option<String>, CaptureFault> {
    let (mut rest, mut parser) = PcapNgParser::new(bytes).map_err(|e| CaptureFault::Open(e.to_string()))?;
    // (link type, timestamp resolution) per interface id of the current section.
    let mut interfaces: Vec<(DataLink, u8)> = Vec::new();
    while !rest.is_empty() {
        let offset = bytes.len() - rest.len();
        let block = match parser.next_block(rest) {
            Ok((next, block)) => {
                rest = next;
                block
            }
            Err(e) => return Ok(Some(format!("byte {offset}: {e}"))),
        };
        match block {
            Block::SectionHeader(_) => interfaces.clear(),
            Block::InterfaceDescription(idb) => {
                let resolution = idb.options.iter().find_map(|o| match o {
                    InterfaceDescriptionOption::IfTsResol(r) => Some(*r),
                    _ => None,
                });
                interfaces.push((idb.linktype, resolution.unwrap_or(6)));
            }
            Block::EnhancedPacket(epb) => {
                let interface = usize::try_from(epb.interface_id).ok().and_then(|i| interfaces.get(i));
                let Some(&(link, resolution)) = interface else {
                    return Ok(Some(format!(
                        "byte {offset}: packet on undeclared interface {}",
                        epb.interface_id
                    )));
                };
                // pcap-file hands the raw tick count over as nanoseconds (see the module doc).
                let ticks = u64::try_from(epb.timestamp.as_nanos()).unwrap_or(u64::MAX);
                let t = tick_duration(ticks, resolution)
                    .filter(|t| t.as_secs() <= MAX_CAPTURE_SECS)
                    .ok_or_else(|| CaptureFault::Packet(offset, timestamp_fault(ticks, resolution)))?;
                feed(t, link, &epb.data);
            }
            _ => {}
        }
    }
    Ok(None)
}

fn timestamp_fault(ticks: u64, resolution: u8) -> String {
    let unit = if resolution & 0x80 != 0 { "2^-" } else { "10^-" };
    format!(
        "timestamp of {ticks} ticks of {unit}{} s lies after 2106 (the latest a capture holds)",
        resolution & 0x7f
    )
}

/// Feeds every packet of a classic pcap capture; `Ok(Some(why))` when it ends early.
fn read_pcap(
    bytes: &[u8],
    feed: &mut impl FnMut(Duration, DataLink, &[u8]),
) -> Result<Option<String>, CaptureFault> {
    let (mut rest, parser) = PcapParser::new(bytes).map_err(|e| CaptureFault::Open(e.to_string()))?;
    let link = parser.header().datalink;
    while !rest.is_empty() {
        let offset = bytes.len() - rest.len();
        match parser.next_packet(rest) {
            // Seconds are 32-bit and the fraction is checked below a second by pcap-file.
            Ok((next, p)) => {
                rest = next;
                feed(p.timestamp, link, &p.data);
            }
            Err(e) => return Ok(Some(format!("byte {offset}: {e}"))),
        }
    }
    Ok(None)
}

/// A pcapng timestamp: `ticks` of 10^-r s, or of 2^-r s when the high bit of `resolution`
/// is set (pcapng `if_tsresol`), in integer arithmetic; `None` if it overflows a `Duration`
/// (it cannot: the whole seconds are at most the tick count).
fn tick_duration(ticks: u64, resolution: u8) -> Option<Duration> {
    let r = u32::from(resolution & 0x7f);
    let (secs, nanos) = if resolution & 0x80 != 0 {
        // 2^-r s per tick, r up to 127: the whole seconds are ticks >> r.
        let secs = if r < 64 { ticks >> r } else { 0 };
        let frac = if r < 64 { ticks & ((1u64 << r) - 1) } else { ticks };
        (secs, (u128::from(frac) * 1_000_000_000) >> r)
    } else {
        // 10^-r s per tick; 10^r overflows u128 beyond r = 38, where every count of a u64 is
        // below a nanosecond.
        match 10u128.checked_pow(r) {
            Some(per_second) => {
                let ticks = u128::from(ticks);
                let secs = u64::try_from(ticks / per_second).ok()?;
                (secs, (ticks % per_second) * 1_000_000_000 / per_second)
            }
            None => (0, 0),
        }
    };
    Some(Duration::new(secs, u32::try_from(nanos).ok()?))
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
        let d = |ticks, r| tick_duration(ticks, r).unwrap();
        assert_eq!(d(1_509_240_000_123_456, 6), Duration::new(1_509_240_000, 123_456_000));
        assert_eq!(d(15_000_000_005, 9), Duration::new(15, 5));
        assert_eq!(d(3 << 10 | 512, 0x80 | 10), Duration::from_millis(3_500));
        assert_eq!(d(7, 0), Duration::from_secs(7));
    }

    #[test]
    fn pcapng_timestamps_never_overflow_at_any_resolution() {
        // Base 2 with a large tick count panicked in `Duration::from_secs_f64` (issue 16).
        assert_eq!(tick_duration(u64::MAX, 0x80), Some(Duration::from_secs(u64::MAX)));
        assert_eq!(tick_duration(u64::MAX, 0x80 | 127), Some(Duration::ZERO));
        assert_eq!(tick_duration(u64::MAX, 0x80 | 64), Some(Duration::new(0, 999_999_999)));
        assert_eq!(tick_duration(u64::MAX, 127), Some(Duration::ZERO));
        assert_eq!(tick_duration(u64::MAX, 20), Some(Duration::new(0, 184_467_440)));
        for r in 0..=255u8 {
            let _ = tick_duration(u64::MAX, r);
            let _ = tick_duration(12_345, r);
        }
    }
}
