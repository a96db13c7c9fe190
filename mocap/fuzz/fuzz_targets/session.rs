//! One NatNet datagram, any bytes, through every kind of session: an active client in
//! multicast and in unicast after Motive's real handshake (SERVERINFO and MODELDEF of the
//! fixtures), on the data path and off it, twice (a duplicate), and at the end of time; and
//! passive listeners with and without a decoder. Never a panic; a pose called valid is
//! finite with a unit quaternion. Seeds: `mocap/tests/fixtures/natnet-motive21/*.bin`.
#![no_main]

use std::net::SocketAddr;
use std::time::Duration;

use libfuzzer_sys::fuzz_target;
use rpf_mocap::natnet::Version;
use rpf_mocap::{Event, Inbound, Mode, NatNetConfig, NatNetSession, UpAxis};

const SERVERINFO: &[u8] = include_bytes!("../../tests/fixtures/natnet-motive21/serverinfo_packet_v3.bin");
const MODELDEF: &[u8] = include_bytes!("../../tests/fixtures/natnet-motive21/modeldef_packet_v3.bin");

fn drain(s: &mut NatNetSession) {
    while s.poll_transmit().is_some() {}
    while let Some(event) = s.poll_event() {
        if let Event::Frame(f) = event {
            for b in f.bodies.iter().filter(|b| b.valid) {
                assert!(b.position.iter().all(|c| c.is_finite()), "{b:?}");
                let norm = b.orientation.iter().map(|c| f64::from(*c).powi(2)).sum::<f64>().sqrt();
                assert!((norm - 1.0).abs() < 1e-3, "{b:?}");
            }
            let _ = f.to_json();
        }
    }
}

fuzz_target!(|datagram: &[u8]| {
    let server: SocketAddr = "10.0.0.1:1510".parse().unwrap();
    let data: SocketAddr = "10.0.0.1:1511".parse().unwrap();
    for mode in [Mode::Multicast, Mode::Unicast] {
        let mut s = NatNetSession::new(NatNetConfig::new(server, mode));
        s.handle_timeout(Duration::ZERO);
        let _ = s.handle_datagram_on(Duration::ZERO, Inbound::Command, server, SERVERINFO);
        let _ = s.handle_datagram_on(Duration::ZERO, Inbound::Command, server, MODELDEF);
        drain(&mut s);
        let data_path = if mode == Mode::Multicast { Inbound::Data } else { Inbound::Command };
        for (t, via, from) in [
            (Duration::from_millis(8), data_path, data),
            (Duration::from_millis(8), data_path, data),
            (Duration::from_millis(9), Inbound::Command, server),
            (Duration::from_millis(10), Inbound::Data, "10.0.0.2:1511".parse().unwrap()),
            (Duration::MAX, data_path, data),
        ] {
            let _ = s.handle_datagram_on(t, via, from, datagram);
            s.handle_timeout(t);
            drain(&mut s);
        }
        let _ = (s.stats().receive_rate(), s.stats().receive_delay(), s.poll_timeout());
    }
    for version in [None, Some(Version::new(3, 0, 0, 0)), Some(Version::V4_1)] {
        let mut s = NatNetSession::passive(UpAxis::Y, version).unwrap();
        let _ = s.handle_datagram(Duration::ZERO, data, datagram);
        drain(&mut s);
    }
});
