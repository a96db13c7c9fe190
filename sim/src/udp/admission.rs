//! Who a served drone talks to, decided per datagram (sans-IO: time is passed in).
//!
//! Plain mode (cflib's `udp://` framing, as CrazySim's current plugin relays it): a client
//! is the address that last sent a drone a packet that is not a null. Null packets (probes,
//! keepalives) never claim a drone, so stock cflib's `scan_interfaces()`, which probes
//! every port from a socket of its own and then connects from another, is not locked out;
//! a client's nulls do keep it live. A second address that sends a real packet while the
//! client is live (heard within the client timeout) is refused; once the client has gone
//! quiet, the next sender takes over, as a real drone serves whoever talks.
//!
//! CrazySim handshake mode (its 2024 Gazebo plugin, firmware.md): nothing is relayed for an
//! address until it sends a lone `0xF3`; a lone `0xF4` from the client disconnects it.

use std::net::SocketAddr;
use std::time::Duration;

use rpf_link::codec::is_null;

/// The CrazySim plugin's connect byte.
pub const CRAZYSIM_CONNECT: u8 = 0xF3;
/// The CrazySim plugin's disconnect byte.
pub const CRAZYSIM_DISCONNECT: u8 = 0xF4;

/// What to do with one datagram.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AdmissionVerdict {
    /// From the client: hand it to the firmware.
    Deliver,
    /// From a new client (the first, or one after the last went quiet): hand it over.
    NewClient {
        /// The client it replaces.
        previous: Option<SocketAddr>,
    },
    /// A null packet: the firmware has no handler for it; not delivered.
    Null,
    /// CrazySim mode: the sender is the client now (a lone `0xF3`).
    Connected {
        /// The client it replaces.
        previous: Option<SocketAddr>,
    },
    /// CrazySim mode: the client left (a lone `0xF4`).
    Disconnected,
    /// From another address while the client is live: dropped.
    Foreign,
    /// CrazySim mode: from an address that has not sent `0xF3`: dropped.
    NotConnected,
}

/// The client of one drone.
#[derive(Clone, Debug)]
pub struct UdpAdmission {
    timeout: Duration,
    handshake: bool,
    /// The client and when it was last heard.
    client: Option<(SocketAddr, Duration)>,
}

impl UdpAdmission {
    /// A drone with no client yet; `timeout` is how long a client may be silent and still
    /// hold the drone; `handshake` asks for CrazySim's.
    pub fn new(timeout: Duration, handshake: bool) -> Self {
        Self { timeout, handshake, client: None }
    }

    /// The client, if any.
    pub fn client(&self) -> Option<SocketAddr> {
        self.client.map(|(c, _)| c)
    }

    fn live(&self, now: Duration) -> Option<SocketAddr> {
        self.client.filter(|(_, heard)| now.saturating_sub(*heard) < self.timeout).map(|(c, _)| c)
    }

    /// Decides on `datagram` from `from` at `now` (time since the server started).
    pub fn admit(&mut self, from: SocketAddr, datagram: &[u8], now: Duration) -> AdmissionVerdict {
        let is_client = self.client() == Some(from);
        if is_client {
            self.client = Some((from, now));
        }
        if self.handshake {
            return self.admit_handshake(from, datagram, now, is_client);
        }
        match datagram.first() {
            None => AdmissionVerdict::Null,
            Some(&header) if is_null(header) => AdmissionVerdict::Null,
            Some(_) if is_client => AdmissionVerdict::Deliver,
            Some(_) => match self.live(now) {
                Some(_) => AdmissionVerdict::Foreign,
                None => {
                    let previous = self.client();
                    self.client = Some((from, now));
                    AdmissionVerdict::NewClient { previous }
                }
            },
        }
    }

    fn admit_handshake(
        &mut self,
        from: SocketAddr,
        datagram: &[u8],
        now: Duration,
        is_client: bool,
    ) -> AdmissionVerdict {
        match datagram {
            [CRAZYSIM_CONNECT] if is_client => AdmissionVerdict::Connected { previous: Some(from) },
            [CRAZYSIM_CONNECT] if self.live(now).is_some() => AdmissionVerdict::Foreign,
            [CRAZYSIM_CONNECT] => {
                let previous = self.client();
                self.client = Some((from, now));
                AdmissionVerdict::Connected { previous }
            }
            [CRAZYSIM_DISCONNECT] if is_client => {
                self.client = None;
                AdmissionVerdict::Disconnected
            }
            _ if !is_client => AdmissionVerdict::NotConnected,
            [header, ..] if !is_null(*header) => AdmissionVerdict::Deliver,
            _ => AdmissionVerdict::Null,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::net::Ipv4Addr;

    fn addr(port: u16) -> SocketAddr {
        SocketAddr::from((Ipv4Addr::LOCALHOST, port))
    }

    const REQUEST: &[u8] = &[0xDC, 0x00];
    const S: fn(u64) -> Duration = Duration::from_millis;

    #[test]
    fn probes_never_claim_a_drone_so_scan_then_connect_works() {
        let mut a = UdpAdmission::new(S(1000), false);
        assert_eq!(a.admit(addr(1), &[0xFF], S(0)), AdmissionVerdict::Null, "cflib's scan socket");
        assert_eq!(a.client(), None);
        assert_eq!(a.admit(addr(2), REQUEST, S(10)), AdmissionVerdict::NewClient { previous: None });
        assert_eq!(
            a.admit(addr(1), &[0xFF], S(20)),
            AdmissionVerdict::Null,
            "a probe from anyone is harmless"
        );
        assert_eq!(a.client(), Some(addr(2)));
    }

    #[test]
    fn a_second_client_is_refused_while_the_first_is_live_then_takes_over() {
        let mut a = UdpAdmission::new(S(1000), false);
        a.admit(addr(1), REQUEST, S(0));
        assert_eq!(a.admit(addr(2), REQUEST, S(500)), AdmissionVerdict::Foreign);
        assert_eq!(a.admit(addr(1), &[0xFF], S(900)), AdmissionVerdict::Null, "its keepalive keeps it live");
        assert_eq!(a.admit(addr(2), REQUEST, S(1800)), AdmissionVerdict::Foreign);
        assert_eq!(
            a.admit(addr(2), REQUEST, S(1900)),
            AdmissionVerdict::NewClient { previous: Some(addr(1)) }
        );
        assert_eq!(a.admit(addr(1), REQUEST, S(2000)), AdmissionVerdict::Foreign);
        assert_eq!(a.admit(addr(2), REQUEST, S(2000)), AdmissionVerdict::Deliver);
    }

    #[test]
    fn the_crazysim_handshake_relays_only_a_connected_client() {
        let mut a = UdpAdmission::new(S(1000), true);
        assert_eq!(a.admit(addr(1), REQUEST, S(0)), AdmissionVerdict::NotConnected);
        assert_eq!(a.admit(addr(1), &[0xFF], S(0)), AdmissionVerdict::NotConnected);
        assert_eq!(
            a.admit(addr(1), &[CRAZYSIM_CONNECT], S(10)),
            AdmissionVerdict::Connected { previous: None }
        );
        assert_eq!(a.admit(addr(1), REQUEST, S(20)), AdmissionVerdict::Deliver);
        assert_eq!(a.admit(addr(1), &[0xFF], S(20)), AdmissionVerdict::Null);
        assert_eq!(a.admit(addr(2), &[CRAZYSIM_CONNECT], S(30)), AdmissionVerdict::Foreign);
        assert_eq!(a.admit(addr(2), &[CRAZYSIM_DISCONNECT], S(30)), AdmissionVerdict::NotConnected);
        assert_eq!(a.admit(addr(1), &[CRAZYSIM_DISCONNECT], S(40)), AdmissionVerdict::Disconnected);
        assert_eq!(a.admit(addr(1), REQUEST, S(50)), AdmissionVerdict::NotConnected);
        assert_eq!(
            a.admit(addr(2), &[CRAZYSIM_CONNECT], S(60)),
            AdmissionVerdict::Connected { previous: None }
        );
    }
}
