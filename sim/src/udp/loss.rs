//! `rpf sim --serve --lose-first KINDS`: the first request of each named kind is lost
//! before the firmware sees it, as the host firmware's 5-deep receive queue loses a request
//! that arrives while it is full (firmware.md). Over UDP nothing retransmits, so a client
//! survives it only by retrying: this fault is one lost request at each step of a
//! handshake, so that every step's retry is exercised.

use std::collections::HashSet;
use std::fmt;
use std::str::FromStr;

use rpf_link::codec::{HighLevel, LogControl, SupervisorCommand, Uplink, port};

/// A kind of request a client waits an answer for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum RequestKind {
    /// Link-service source (port 15 channel 1), cflib's first packet.
    LinkSource,
    /// Protocol version (port 13 channel 1 `[0x00]`).
    Protocol,
    /// Firmware version (port 13 channel 1 `[0x01]`).
    FirmwareVersion,
    /// TOC info, the first of the log TOC's and the first of the param TOC's.
    TocInfo,
    /// TOC item, the first of each TOC's.
    TocItem,
    /// Memory count (port 4).
    Memory,
    /// Log reset.
    LogReset,
    /// Log block creation.
    LogCreate,
    /// Log block start.
    LogStart,
    /// Param read.
    ParamRead,
    /// Param write.
    ParamWrite,
    /// A high-level command (take-off, land, go-to, stop).
    HighLevel,
    /// An arming request (supervisor or platform port).
    Arm,
}

impl RequestKind {
    /// Every kind, in handshake order.
    pub const ALL: [RequestKind; 13] = [
        RequestKind::LinkSource,
        RequestKind::Protocol,
        RequestKind::FirmwareVersion,
        RequestKind::TocInfo,
        RequestKind::TocItem,
        RequestKind::Memory,
        RequestKind::LogReset,
        RequestKind::LogCreate,
        RequestKind::LogStart,
        RequestKind::ParamRead,
        RequestKind::ParamWrite,
        RequestKind::HighLevel,
        RequestKind::Arm,
    ];

    /// Its name in `--lose-first`.
    pub fn name(self) -> &'static str {
        match self {
            RequestKind::LinkSource => "link-source",
            RequestKind::Protocol => "protocol",
            RequestKind::FirmwareVersion => "firmware-version",
            RequestKind::TocInfo => "toc-info",
            RequestKind::TocItem => "toc-item",
            RequestKind::Memory => "mem",
            RequestKind::LogReset => "log-reset",
            RequestKind::LogCreate => "log-create",
            RequestKind::LogStart => "log-start",
            RequestKind::ParamRead => "param-read",
            RequestKind::ParamWrite => "param-write",
            RequestKind::HighLevel => "high-level",
            RequestKind::Arm => "arm",
        }
    }

    /// The kind of `packet` and, for the TOC requests, its port (each TOC loses its first);
    /// `None` for packets nobody waits an answer for.
    pub fn of(packet: &Uplink) -> Option<(RequestKind, u8)> {
        Some(match packet {
            Uplink::LinkServiceSource => (RequestKind::LinkSource, 0),
            Uplink::GetProtocolVersion => (RequestKind::Protocol, 0),
            Uplink::GetFirmwareVersion => (RequestKind::FirmwareVersion, 0),
            Uplink::TocInfo { port: p } => (RequestKind::TocInfo, *p),
            Uplink::TocItem { port: p, .. } => (RequestKind::TocItem, *p),
            Uplink::MemoryCount => (RequestKind::Memory, 0),
            Uplink::LogControl(LogControl::Reset) => (RequestKind::LogReset, 0),
            Uplink::LogControl(LogControl::CreateBlock { .. }) => (RequestKind::LogCreate, 0),
            Uplink::LogControl(LogControl::StartBlock { .. }) => (RequestKind::LogStart, 0),
            Uplink::ParamRead { .. } => (RequestKind::ParamRead, port::PARAM),
            Uplink::ParamWrite { .. } => (RequestKind::ParamWrite, port::PARAM),
            Uplink::HighLevel(
                HighLevel::Takeoff { .. }
                | HighLevel::Land { .. }
                | HighLevel::GoTo { .. }
                | HighLevel::Stop { .. },
            ) => (RequestKind::HighLevel, 0),
            Uplink::Supervisor(SupervisorCommand::Arm { .. }) | Uplink::PlatformArm { .. } => {
                (RequestKind::Arm, 0)
            }
            _ => return None,
        })
    }
}

impl fmt::Display for RequestKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Which kinds lose their first request; empty loses nothing.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct LoseFirst(pub Vec<RequestKind>);

/// A `--lose-first` list naming an unknown kind.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("--lose-first: unknown request kind {given:?}; the kinds are all, {}", kinds())]
pub struct UnknownRequestKind {
    /// The kind as given.
    pub given: String,
}

fn kinds() -> String {
    RequestKind::ALL.iter().map(|k| k.name()).collect::<Vec<_>>().join(", ")
}

impl FromStr for LoseFirst {
    type Err = UnknownRequestKind;

    /// A comma-separated list of kinds, or `all`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let mut kinds = Vec::new();
        for name in s.split(',').map(str::trim).filter(|n| !n.is_empty()) {
            if name.eq_ignore_ascii_case("all") {
                kinds.extend(RequestKind::ALL);
                continue;
            }
            let kind = RequestKind::ALL
                .into_iter()
                .find(|k| k.name().eq_ignore_ascii_case(name))
                .ok_or_else(|| UnknownRequestKind { given: name.to_owned() })?;
            kinds.push(kind);
        }
        kinds.sort();
        kinds.dedup();
        Ok(LoseFirst(kinds))
    }
}

/// The loss of one served drone: remembers which first requests it has lost.
#[derive(Clone, Debug, Default)]
pub struct RequestLoss {
    kinds: LoseFirst,
    lost: HashSet<(RequestKind, u8)>,
}

impl RequestLoss {
    /// Loses the first request of each of `kinds`.
    pub fn new(kinds: LoseFirst) -> Self {
        Self { kinds, lost: HashSet::new() }
    }

    /// Whether `datagram` is lost: the first of its kind (per TOC for the TOC requests).
    pub fn lose(&mut self, datagram: &[u8]) -> Option<RequestKind> {
        if self.kinds.0.is_empty() {
            return None;
        }
        let (kind, sub) = RequestKind::of(&Uplink::decode(datagram).ok()?)?;
        (self.kinds.0.contains(&kind) && self.lost.insert((kind, sub))).then_some(kind)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bytes(packet: Uplink) -> Vec<u8> {
        let mut out = Vec::new();
        packet.encode(&mut out);
        out
    }

    #[test]
    fn the_first_of_each_named_kind_is_lost_once() {
        let mut loss = RequestLoss::new("protocol, toc-info".parse().unwrap());
        let protocol = bytes(Uplink::GetProtocolVersion);
        assert_eq!(loss.lose(&protocol), Some(RequestKind::Protocol));
        assert_eq!(loss.lose(&protocol), None, "the retry goes through");
        let log_toc = bytes(Uplink::TocInfo { port: port::LOG });
        let param_toc = bytes(Uplink::TocInfo { port: port::PARAM });
        assert_eq!(loss.lose(&log_toc), Some(RequestKind::TocInfo));
        assert_eq!(loss.lose(&param_toc), Some(RequestKind::TocInfo), "each TOC loses its first");
        assert_eq!(loss.lose(&log_toc), None);
        assert_eq!(loss.lose(&bytes(Uplink::MemoryCount)), None, "not named");
        assert_eq!(loss.lose(&[0xFF]), None);
    }

    #[test]
    fn all_names_every_kind_and_unknown_kinds_are_named() {
        assert_eq!("all".parse::<LoseFirst>().unwrap().0, RequestKind::ALL);
        assert_eq!("".parse::<LoseFirst>().unwrap(), LoseFirst::default());
        let error = "protocol,tocs".parse::<LoseFirst>().unwrap_err().to_string();
        assert!(
            error.starts_with("--lose-first: unknown request kind \"tocs\"; the kinds are all, link-source"),
            "{error}"
        );
    }
}
