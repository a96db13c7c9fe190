//! Who may open the live view: the `Origin` and `Host` of a WebSocket upgrade, judged
//! before the Foxglove server sees it (docs/live.md, "Who may connect").
//!
//! The threat is the operator's own browser. Any page it opens may open a WebSocket to
//! `ws://127.0.0.1:8765` with the `foxglove.sdk.v1` subprotocol (browsers allow WebSockets
//! to any address, and the protocol has no authentication) and call `emergency_stop`; a page
//! on a domain the attacker re-points at 127.0.0.1 (DNS rebinding) is even same-origin to
//! itself. A browser always says which page is asking (`Origin`) and which name it
//! connected to (`Host`), and a page cannot forge either, so:
//!
//! - **Origin**: none (what non-browser clients send: the Rust client of
//!   `examples/live_client`, Python's `websockets`, scripts), or one of Foxglove's:
//!   `file://` (the desktop app, an Electron app served from `file://` URLs), its web app
//!   `https://app.foxglove.dev` and the older `https://studio.foxglove.dev`; plus `[live]
//!   allowed_origins`. An opaque origin (`null`, which any page can make with a sandboxed
//!   frame) is refused unless listed.
//! - **Host**: the address the view is bound to, `localhost`, `127.0.0.1` or `[::1]`, each
//!   with the view's port (bound to every interface, any IP address of the machine); plus
//!   `[live] allowed_hosts`. A rebinding attack's `Host` is the attacker's domain name.
//!
//! Pure: [`Admission::check`] reads a request head's bytes; the TCP front (`front.rs`) reads
//! them off the socket.

use std::net::{IpAddr, SocketAddr};

use rpf_station::LiveAccess;

/// Foxglove's own origins, always accepted: the desktop app (`file://`) and the web app,
/// under its current and its former name.
pub const FOXGLOVE_ORIGINS: [&str; 3] =
    ["file://", "https://app.foxglove.dev", "https://studio.foxglove.dev"];

/// The most headers a request head may carry; browsers send about fifteen.
const MAX_HEADERS: usize = 64;

/// Why an upgrade was refused.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum UpgradeRefusal {
    /// An `Origin` not on the allow-list: a web page the operator opened.
    Origin(String),
    /// A `Host` that is not this view's address: DNS rebinding, or a name not listed.
    Host(String),
    /// No `Host`, or more than one `Host` or `Origin`.
    Headers(&'static str),
    /// Not an HTTP request head.
    Malformed,
    /// The head did not end within the size the front reads.
    TooLarge,
    /// The head did not arrive in time.
    Timeout,
    /// Too many connections were awaiting their heads already.
    Busy,
}

impl std::fmt::Display for UpgradeRefusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            UpgradeRefusal::Origin(o) => write!(
                f,
                "Origin {o:?} is not allowed (a web page may not steer the fleet; a Foxglove of your own: add it to [live] allowed_origins)"
            ),
            UpgradeRefusal::Host(h) => write!(
                f,
                "Host {h:?} is not this view's address (DNS rebinding?; a name of this PC: add it to [live] allowed_hosts)"
            ),
            UpgradeRefusal::Headers(why) => f.write_str(why),
            UpgradeRefusal::Malformed => f.write_str("not an HTTP request"),
            UpgradeRefusal::TooLarge => f.write_str("request head too large"),
            UpgradeRefusal::Timeout => f.write_str("request head not received in time"),
            UpgradeRefusal::Busy => f.write_str("too many connections awaiting their request head"),
        }
    }
}

/// The rule the front applies to each request head (see the module docs).
#[derive(Clone, Debug)]
pub struct Admission {
    bound: SocketAddr,
    origins: Vec<String>,
    hosts: Vec<String>,
}

/// Whether a request head is complete, and if so what it is worth.
#[derive(Debug, PartialEq, Eq)]
pub enum HeadVerdict {
    /// More bytes are needed.
    Partial,
    /// Forward the connection.
    Admit,
    /// Answer 403 (or 400) and close.
    Refuse(UpgradeRefusal),
}

impl Admission {
    /// The rule for a view bound on `bound`, with the fleet file's additions.
    pub fn new(bound: SocketAddr, access: &LiveAccess) -> Self {
        let mut origins: Vec<String> = FOXGLOVE_ORIGINS.iter().map(|o| (*o).to_owned()).collect();
        origins.extend(access.allowed_origins.iter().cloned());
        let mut hosts: Vec<String> = vec!["localhost".into(), "127.0.0.1".into(), "[::1]".into()];
        if !bound.ip().is_unspecified() {
            hosts.push(host_text(bound.ip()));
        }
        hosts.extend(access.allowed_hosts.iter().cloned());
        Admission { bound, origins, hosts }
    }

    /// Judges the bytes received so far of a connection's first request.
    pub fn check(&self, head: &[u8]) -> HeadVerdict {
        let mut headers = [httparse::EMPTY_HEADER; MAX_HEADERS];
        let mut request = httparse::Request::new(&mut headers);
        match request.parse(head) {
            Ok(httparse::Status::Partial) => HeadVerdict::Partial,
            Ok(httparse::Status::Complete(_)) => match self.judge(request.headers) {
                Ok(()) => HeadVerdict::Admit,
                Err(why) => HeadVerdict::Refuse(why),
            },
            Err(httparse::Error::TooManyHeaders) => HeadVerdict::Refuse(UpgradeRefusal::TooLarge),
            Err(_) => HeadVerdict::Refuse(UpgradeRefusal::Malformed),
        }
    }

    fn judge(&self, headers: &[httparse::Header<'_>]) -> Result<(), UpgradeRefusal> {
        let values = |name: &'static str| {
            headers.iter().filter(move |h| h.name.eq_ignore_ascii_case(name)).map(|h| h.value)
        };
        let text = |v: &[u8]| String::from_utf8_lossy(v).trim().to_owned();
        let mut hosts = values("host");
        let (Some(host), None) = (hosts.next(), hosts.next()) else {
            return Err(UpgradeRefusal::Headers("a request needs exactly one Host header"));
        };
        let host = text(host);
        if !self.host_allowed(&host) {
            return Err(UpgradeRefusal::Host(host));
        }
        let mut origins = values("origin");
        match (origins.next(), origins.next()) {
            (None, _) => Ok(()),
            (Some(o), None) => {
                let origin = text(o);
                let mut normal = origin.trim_end_matches('/').to_ascii_lowercase();
                if normal.ends_with(':') {
                    normal.push_str("//"); // `file://`, whose slashes the trim took
                }
                if self.origins.contains(&normal) { Ok(()) } else { Err(UpgradeRefusal::Origin(origin)) }
            }
            (Some(_), Some(_)) => Err(UpgradeRefusal::Headers("a request may carry one Origin header")),
        }
    }

    /// `host[:port]`, the port the view listens on (absent: 80, as `ws://` implies).
    fn host_allowed(&self, host: &str) -> bool {
        let host = host.to_ascii_lowercase();
        let Some((name, port)) = split_host(&host) else { return false };
        let port = match port {
            None => Some(80),
            Some(p) if !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit()) => p.parse::<u16>().ok(),
            Some(_) => None,
        };
        if port != Some(self.bound.port()) {
            return false;
        }
        let name = name.trim_end_matches('.');
        if self.hosts.iter().any(|h| h == name) {
            return true;
        }
        // Bound to every interface: reached by any address of the machine. An address is
        // no rebinding: that needs a name.
        self.bound.ip().is_unspecified() && ip_literal(name).is_some()
    }
}

/// A `Host` header's name (an IPv6 address with its brackets) and port, if it has one.
fn split_host(host: &str) -> Option<(&str, Option<&str>)> {
    if host.starts_with('[') {
        let end = host.find(']')? + 1;
        let (name, rest) = host.split_at(end);
        return match rest {
            "" => Some((name, None)),
            _ => Some((name, Some(rest.strip_prefix(':')?))),
        };
    }
    match host.split_once(':') {
        None => Some((host, None)),
        Some((_, port)) if port.contains(':') => None,
        Some((name, port)) => Some((name, Some(port))),
    }
}

/// An address as it stands in a `Host` header: IPv6 in brackets.
fn host_text(ip: IpAddr) -> String {
    match ip {
        IpAddr::V4(v4) => v4.to_string(),
        IpAddr::V6(v6) => format!("[{v6}]"),
    }
}

fn ip_literal(name: &str) -> Option<IpAddr> {
    match name.strip_prefix('[').and_then(|n| n.strip_suffix(']')) {
        Some(v6) => v6.parse::<std::net::Ipv6Addr>().ok().map(IpAddr::V6),
        None => name.parse::<std::net::Ipv4Addr>().ok().map(IpAddr::V4),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn upgrade(host: &str, origin: Option<&str>) -> Vec<u8> {
        let mut head = format!(
            "GET / HTTP/1.1\r\nHost: {host}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
             Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\
             Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n"
        );
        if let Some(o) = origin {
            head += &format!("Origin: {o}\r\n");
        }
        head += "\r\n";
        head.into_bytes()
    }

    fn loopback() -> Admission {
        Admission::new("127.0.0.1:8765".parse().unwrap(), &LiveAccess::default())
    }

    #[test]
    fn the_operators_tools_are_admitted() {
        let a = loopback();
        for (host, origin) in [
            ("127.0.0.1:8765", None),
            ("localhost:8765", None),
            ("LOCALHOST:8765", None),
            ("[::1]:8765", None),
            ("127.0.0.1:8765", Some("file://")),
            ("localhost:8765", Some("https://app.foxglove.dev")),
            ("localhost:8765", Some("https://app.foxglove.dev/")),
            ("127.0.0.1:8765", Some("https://studio.foxglove.dev")),
        ] {
            assert_eq!(a.check(&upgrade(host, origin)), HeadVerdict::Admit, "{host} {origin:?}");
        }
    }

    #[test]
    fn web_pages_and_rebinding_are_refused() {
        let a = loopback();
        for (host, origin, expected) in [
            (
                "127.0.0.1:8765",
                Some("http://evil.example"),
                UpgradeRefusal::Origin("http://evil.example".into()),
            ),
            ("127.0.0.1:8765", Some("null"), UpgradeRefusal::Origin("null".into())),
            (
                "127.0.0.1:8765",
                Some("https://app.foxglove.dev.evil.example"),
                UpgradeRefusal::Origin("https://app.foxglove.dev.evil.example".into()),
            ),
            (
                "127.0.0.1:8765",
                Some("http://app.foxglove.dev"),
                UpgradeRefusal::Origin("http://app.foxglove.dev".into()),
            ),
            ("evil.example:8765", None, UpgradeRefusal::Host("evil.example:8765".into())),
            (
                "evil.example:8765",
                Some("http://evil.example:8765"),
                UpgradeRefusal::Host("evil.example:8765".into()),
            ),
            ("127.0.0.1:9999", None, UpgradeRefusal::Host("127.0.0.1:9999".into())),
            ("127.0.0.1", None, UpgradeRefusal::Host("127.0.0.1".into())),
            ("192.168.1.5:8765", None, UpgradeRefusal::Host("192.168.1.5:8765".into())),
            ("::1:8765", None, UpgradeRefusal::Host("::1:8765".into())),
        ] {
            assert_eq!(a.check(&upgrade(host, origin)), HeadVerdict::Refuse(expected), "{host} {origin:?}");
        }
        let no_host = b"GET / HTTP/1.1\r\nUpgrade: websocket\r\n\r\n";
        assert!(matches!(a.check(no_host), HeadVerdict::Refuse(UpgradeRefusal::Headers(_))));
        let two = b"GET / HTTP/1.1\r\nHost: localhost:8765\r\nOrigin: file://\r\nOrigin: http://evil.example\r\n\r\n";
        assert!(matches!(a.check(two), HeadVerdict::Refuse(UpgradeRefusal::Headers(_))));
        assert_eq!(
            a.check(b"\x16\x03\x01\x02\x00\x01\x00\x01\xfc\x03\x03"),
            HeadVerdict::Refuse(UpgradeRefusal::Malformed)
        );
        assert_eq!(a.check(b"GET / HTTP/1.1\r\nHost: localh"), HeadVerdict::Partial);
    }

    #[test]
    fn a_wildcard_bind_takes_any_address_and_the_fleet_file_adds_names_and_origins() {
        let access = LiveAccess {
            allowed_origins: vec!["https://foxglove.example.org".into()],
            allowed_hosts: vec!["lab-pc.local".into()],
        };
        let a = Admission::new("0.0.0.0:8765".parse().unwrap(), &access);
        for host in
            ["192.168.1.5:8765", "10.0.0.2:8765", "lab-pc.local:8765", "lab-pc.local.:8765", "[fe80::1]:8765"]
        {
            assert_eq!(a.check(&upgrade(host, None)), HeadVerdict::Admit, "{host}");
        }
        assert_eq!(
            a.check(&upgrade("lab-pc.local:8765", Some("https://foxglove.example.org"))),
            HeadVerdict::Admit
        );
        assert!(matches!(
            a.check(&upgrade("evil.example:8765", None)),
            HeadVerdict::Refuse(UpgradeRefusal::Host(_))
        ));
        // Bound to one address, that address is this view's too; port 80 may be left out.
        let a = Admission::new("192.168.1.5:80".parse().unwrap(), &LiveAccess::default());
        assert_eq!(a.check(&upgrade("192.168.1.5", None)), HeadVerdict::Admit);
        assert_eq!(a.check(&upgrade("192.168.1.5:80", None)), HeadVerdict::Admit);
        assert!(matches!(
            a.check(&upgrade("10.0.0.2:80", None)),
            HeadVerdict::Refuse(UpgradeRefusal::Host(_))
        ));
    }
}
