//! Drone URIs, parsed into typed values so the checks can compare dongles, channels,
//! addresses and ports instead of strings: Crazyradio URIs,
//! `radio://<dongle>/<channel>/<datarate>/<address>[?key=value&…]`, in the form
//! crazyflie-link opens them, and cflib's `udp://<host>:<port>` for drones served over UDP
//! (CrazySim's firmware-in-the-loop, `rpf sim --serve`).

use std::fmt;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::str::FromStr;

/// The highest channel crazyflie-link accepts (2400 + 125 MHz). The Crazyradio 2.0 stops at 100.
pub const MAX_CHANNEL: u8 = 125;

/// A Crazyradio air data rate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Datarate {
    /// 250 kbit/s (Crazyradio PA only).
    K250,
    /// 1 Mbit/s.
    M1,
    /// 2 Mbit/s, the only rate crazyflie-link talks (it ignores the URI's datarate segment).
    M2,
}

impl Datarate {
    /// The spelling in URIs and in `fleet.toml`.
    pub const fn as_str(self) -> &'static str {
        match self {
            Datarate::K250 => "250K",
            Datarate::M1 => "1M",
            Datarate::M2 => "2M",
        }
    }

    /// The least distance in MHz (= channels) between two radios at this rate for their
    /// signals not to overlap: a 2 Mbit/s GFSK signal is about 2 MHz wide, so 2M radios need
    /// channels at least 2 apart (W. Hönig, USC-ACTLab/crazyswarm#107; Nordic's nRF24L01+
    /// product specification asks for 2 MHz or more between channels at 2 Mbps); 1M and 250K
    /// signals fit in the 1 MHz channel grid.
    pub const fn min_channel_spacing(self) -> u8 {
        match self {
            Datarate::M2 => 2,
            Datarate::M1 | Datarate::K250 => 1,
        }
    }
}

impl fmt::Display for Datarate {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Datarate {
    type Err = UriError;

    fn from_str(s: &str) -> Result<Self, UriError> {
        match s {
            "250K" => Ok(Datarate::K250),
            "1M" => Ok(Datarate::M1),
            "2M" => Ok(Datarate::M2),
            other => Err(UriError::Datarate(other.to_owned())),
        }
    }
}

/// A parsed `radio://` URI.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct RadioUri {
    /// Which Crazyradio, counting from 0 in USB enumeration order.
    pub dongle: u8,
    /// Channel 0..=125: the carrier is 2400 + channel MHz.
    pub channel: u8,
    /// Air data rate.
    pub datarate: Datarate,
    /// The 40-bit radio address; its last byte is the drone's id in packed broadcasts.
    pub address: u64,
    /// The query (`safelink=0&…`) as written, without the `?`; crazyflie-link reads it.
    pub query: Option<String>,
}

impl RadioUri {
    /// The on-board id: the firmware takes the last byte of the radio address as the id that
    /// packed external-position broadcasts address (crtp.md §4).
    pub const fn id(&self) -> u8 {
        (self.address & 0xFF) as u8
    }
}

impl fmt::Display for RadioUri {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "radio://{}/{}/{}/{:010X}", self.dongle, self.channel, self.datarate, self.address)?;
        match &self.query {
            Some(q) => write!(f, "?{q}"),
            None => Ok(()),
        }
    }
}

/// A `udp://HOST:PORT` URI: one raw CRTP packet per datagram, as cflib's UDP driver frames
/// them. HOST is an IP address or `localhost`; names are not resolved, so a fleet file
/// means the same on every machine and `rpf check` needs no DNS.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct UdpUri {
    /// Where the drone listens.
    pub addr: SocketAddr,
}

impl fmt::Display for UdpUri {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "udp://{}", self.addr)
    }
}

impl FromStr for UdpUri {
    type Err = UriError;

    fn from_str(s: &str) -> Result<Self, UriError> {
        let rest = s.strip_prefix("udp://").ok_or_else(|| UriError::Scheme(s.to_owned()))?;
        let (host, port) = rest.rsplit_once(':').ok_or_else(|| UriError::UdpPort(String::new()))?;
        let ip = match host {
            "localhost" => IpAddr::V4(Ipv4Addr::LOCALHOST),
            h => match h.strip_prefix('[').and_then(|h| h.strip_suffix(']')) {
                Some(v6) => v6.parse().map_err(|_| UriError::UdpHost(host.to_owned()))?,
                None => h.parse::<Ipv4Addr>().map_err(|_| UriError::UdpHost(host.to_owned()))?.into(),
            },
        };
        let port = match port.parse::<u16>() {
            Ok(p) if p != 0 => p,
            _ => return Err(UriError::UdpPort(port.to_owned())),
        };
        Ok(UdpUri { addr: SocketAddr::new(ip, port) })
    }
}

/// How the station reaches a drone.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum DroneUri {
    /// Through a Crazyradio.
    Radio(RadioUri),
    /// Over UDP, framed as cflib's `udp://` driver frames it.
    Udp(UdpUri),
}

impl DroneUri {
    /// The radio URI, for a drone behind a Crazyradio.
    pub const fn radio(&self) -> Option<&RadioUri> {
        match self {
            DroneUri::Radio(r) => Some(r),
            DroneUri::Udp(_) => None,
        }
    }

    /// The drone's address, for a drone over UDP.
    pub const fn udp(&self) -> Option<SocketAddr> {
        match self {
            DroneUri::Radio(_) => None,
            DroneUri::Udp(u) => Some(u.addr),
        }
    }

    /// The on-board id packed pose broadcasts address ([`RadioUri::id`]); a drone over UDP
    /// gets its poses one by one and has none.
    pub const fn radio_id(&self) -> Option<u8> {
        match self {
            DroneUri::Radio(r) => Some(r.id()),
            DroneUri::Udp(_) => None,
        }
    }
}

impl fmt::Display for DroneUri {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DroneUri::Radio(r) => r.fmt(f),
            DroneUri::Udp(u) => u.fmt(f),
        }
    }
}

impl FromStr for DroneUri {
    type Err = UriError;

    fn from_str(s: &str) -> Result<Self, UriError> {
        if s.starts_with("udp://") { s.parse().map(DroneUri::Udp) } else { s.parse().map(DroneUri::Radio) }
    }
}

/// Why a URI is not a usable drone URI; each says what the part should look like.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum UriError {
    /// Another scheme than `radio://` or `udp://`.
    #[error(
        "`{0}` is not a drone URI: write radio://<dongle>/<channel>/<datarate>/<address> or udp://<host>:<port>"
    )]
    Scheme(String),
    /// A UDP host that is not an IP address (or `localhost`).
    #[error("UDP host `{0}` is not an IP address (e.g. 127.0.0.1, [::1]) or localhost")]
    UdpHost(String),
    /// A UDP port that is missing or not 1..=65535.
    #[error("UDP port `{0}` is not a number from 1 to 65535 (write udp://<host>:<port>)")]
    UdpPort(String),
    /// Not exactly dongle, channel, datarate and address.
    #[error("a radio URI has four parts, radio://<dongle>/<channel>/<datarate>/<address>; `{0}` has {1}")]
    Parts(String, usize),
    /// The dongle index is not a small number.
    #[error("dongle `{0}` is not a number from 0 to 255")]
    Dongle(String),
    /// The channel is not 0..=125.
    #[error("channel `{0}` is not a number from 0 to {MAX_CHANNEL}")]
    Channel(String),
    /// The datarate is not 250K, 1M or 2M.
    #[error("datarate `{0}` is not one of 250K, 1M, 2M")]
    Datarate(String),
    /// The address is not 1 to 10 hex digits.
    #[error("address `{0}` is not 1 to 10 hexadecimal digits (e.g. E7E7E7E701)")]
    Address(String),
    /// A query key crazyflie-link does not know.
    #[error("unknown URI option `{0}`: crazyflie-link knows safelink, ackfilter and timeout")]
    Query(String),
}

impl FromStr for RadioUri {
    type Err = UriError;

    fn from_str(s: &str) -> Result<Self, UriError> {
        let rest = s.strip_prefix("radio://").ok_or_else(|| UriError::Scheme(s.to_owned()))?;
        let (path, query) = match rest.split_once('?') {
            Some((p, q)) => (p, Some(q)),
            None => (rest, None),
        };
        let parts: Vec<&str> = path.split('/').collect();
        let [dongle, channel, datarate, address] = parts[..] else {
            return Err(UriError::Parts(s.to_owned(), parts.len()));
        };
        let dongle = dongle.parse::<u8>().map_err(|_| UriError::Dongle(dongle.to_owned()))?;
        let channel = match channel.parse::<u8>() {
            Ok(c) if c <= MAX_CHANNEL => c,
            _ => return Err(UriError::Channel(channel.to_owned())),
        };
        let datarate = datarate.parse::<Datarate>()?;
        if address.is_empty() || address.len() > 10 || !address.bytes().all(|b| b.is_ascii_hexdigit()) {
            return Err(UriError::Address(address.to_owned()));
        }
        let address = u64::from_str_radix(address, 16).map_err(|_| UriError::Address(address.to_owned()))?;
        if let Some(q) = query {
            for pair in q.split('&') {
                let key = pair.split_once('=').map_or(pair, |(k, _)| k);
                if !matches!(key, "safelink" | "ackfilter" | "timeout") {
                    return Err(UriError::Query(key.to_owned()));
                }
            }
        }
        Ok(RadioUri { dongle, channel, datarate, address, query: query.map(str::to_owned) })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_documented_form() {
        let u: RadioUri = "radio://0/80/2M/E7E7E7E701".parse().unwrap();
        assert_eq!((u.dongle, u.channel, u.datarate, u.address), (0, 80, Datarate::M2, 0xE7E7E7E701));
        assert_eq!(u.id(), 0x01);
        assert_eq!(u.to_string(), "radio://0/80/2M/E7E7E7E701");
        let u: RadioUri = "radio://1/2/1M/e7?safelink=0&timeout=500".parse().unwrap();
        assert_eq!((u.dongle, u.channel, u.address), (1, 2, 0xE7));
        assert_eq!(u.to_string(), "radio://1/2/1M/00000000E7?safelink=0&timeout=500");
    }

    #[test]
    fn rejects_each_malformed_part() {
        let err = |s: &str| s.parse::<RadioUri>().unwrap_err();
        assert!(matches!(err("usb://0"), UriError::Scheme(_)));
        assert!(matches!(err("radio://0/80/2M"), UriError::Parts(_, 3)));
        assert!(matches!(err("radio://0/80/2M/E7/x"), UriError::Parts(_, 5)));
        assert!(matches!(err("radio://a/80/2M/E7"), UriError::Dongle(_)));
        assert!(matches!(err("radio://0/126/2M/E7"), UriError::Channel(_)));
        assert!(matches!(err("radio://0/-1/2M/E7"), UriError::Channel(_)));
        assert!(matches!(err("radio://0/80/3M/E7"), UriError::Datarate(_)));
        assert!(matches!(err("radio://0/80/2M/E7E7E7E7E701"), UriError::Address(_)));
        assert!(matches!(err("radio://0/80/2M/G7"), UriError::Address(_)));
        assert!(matches!(err("radio://0/80/2M/"), UriError::Address(_)));
        assert!(matches!(err("radio://0/80/2M/E7?fast=1"), UriError::Query(_)));
    }

    proptest::proptest! {
        #[test]
        fn display_parses_back(dongle: u8, channel in 0u8..=MAX_CHANNEL, rate in 0usize..3, address in 0u64..(1 << 40)) {
            let datarate = [Datarate::K250, Datarate::M1, Datarate::M2][rate];
            let u = RadioUri { dongle, channel, datarate, address, query: None };
            proptest::prop_assert_eq!(u.to_string().parse::<RadioUri>(), Ok(u));
        }

        #[test]
        fn any_text_parses_or_errs_without_panicking(s in "radio://[0-9a-z/?=&]{0,30}") {
            let _ = s.parse::<RadioUri>();
        }
    }

    #[test]
    fn udp_uris_take_ip_addresses_and_a_port() {
        let u = |s: &str| s.parse::<DroneUri>();
        assert_eq!(
            u("udp://127.0.0.1:19850").unwrap().udp(),
            Some(SocketAddr::from(([127, 0, 0, 1], 19850)))
        );
        assert_eq!(u("udp://localhost:19851").unwrap().to_string(), "udp://127.0.0.1:19851");
        assert_eq!(u("udp://[::1]:19852").unwrap().to_string(), "udp://[::1]:19852");
        assert_eq!(u("udp://10.0.0.7:5").unwrap().radio_id(), None);
        assert_eq!(u("radio://0/80/2M/E7E7E7E701").unwrap().radio_id(), Some(1));
        assert!(matches!(u("udp://127.0.0.1"), Err(UriError::UdpPort(_))));
        assert!(matches!(u("udp://127.0.0.1:0"), Err(UriError::UdpPort(_))));
        assert!(matches!(u("udp://127.0.0.1:65536"), Err(UriError::UdpPort(_))));
        assert!(matches!(u("udp://127.0.0.1:x"), Err(UriError::UdpPort(_))));
        assert!(matches!(u("udp://sim.local:19850"), Err(UriError::UdpHost(_))));
        assert!(matches!(u("udp://[::1:19850"), Err(UriError::UdpHost(_))));
        assert!(matches!(u("tcp://127.0.0.1:1"), Err(UriError::Scheme(_))));
    }

    proptest::proptest! {
        #[test]
        fn udp_display_parses_back(ip: std::net::IpAddr, port in 1u16..) {
            let u = DroneUri::Udp(UdpUri { addr: SocketAddr::new(ip, port) });
            proptest::prop_assert_eq!(u.to_string().parse::<DroneUri>(), Ok(u));
        }

        #[test]
        fn any_udp_text_parses_or_errs_without_panicking(s in "udp://[0-9a-z.:\\[\\]]{0,30}") {
            let _ = s.parse::<DroneUri>();
        }
    }

    #[test]
    fn spacing_follows_the_signal_width() {
        assert_eq!(Datarate::M2.min_channel_spacing(), 2);
        assert_eq!(Datarate::M1.min_channel_spacing(), 1);
    }
}
