//! A drone on a release rpf does not fly is refused at connect, naming its release and the
//! one needed, before anything but the protocol-version request is sent (crazyflie-lib
//! 0.8.2's own refusal, contained at `DroneLink::connect_from_link`).

use std::time::Duration;

use crazyflie_lib::crazyflie_link::{self, ConnectionStatus, Packet, RadioLinkStatistics};
use rpf_link::channel::{ChannelConnection, channels};
use rpf_link::{ConnectError, DroneLink, Timeouts};

/// A peer that answers the protocol-version request with `version`, as the firmware does
/// (`[0x00, v, 0, 0, 0]`), and records every other request it gets.
fn peer(version: u8) -> (crazyflie_link::Connection, tokio::sync::mpsc::UnboundedReceiver<Vec<u8>>) {
    let (mut driver, ends) = channels(ConnectionStatus::Connected);
    let (seen_tx, seen) = tokio::sync::mpsc::unbounded_channel();
    let task = tokio::spawn(async move {
        while let Some(up) = driver.up.recv().await {
            if up.len() == 2 && up[0] & 0xF3 == 0xD1 && up[1] == 0x00 {
                let _ = driver.down.send(Packet::new(13, 1, vec![0x00, version, 0, 0, 0]));
            } else {
                let _ = seen_tx.send(up);
            }
        }
    });
    let stats = Box::new(RadioLinkStatistics::default);
    (crazyflie_link::Connection::new(Box::new(ChannelConnection::new(ends, task, stats))), seen)
}

#[tokio::test]
async fn a_release_before_2023_11_is_refused_naming_it_and_the_release_needed() {
    let (link, mut seen) = peer(6);
    let timeouts = Timeouts { connect: Duration::from_secs(5), ..Timeouts::default() };
    let outcome =
        DroneLink::connect_from_link(link, "udp://127.0.0.1:19850", crazyflie_lib::NoTocCache, timeouts);
    match outcome.await {
        Err(e @ ConnectError::UnsupportedFirmware { protocol: 6, .. }) => {
            let text = e.to_string();
            assert!(text.contains("a release before 2023.11"), "{text}");
            assert!(text.contains("firmware 2023.11 or later"), "{text}");
        }
        Err(e) => panic!("refused for another reason: {e}"),
        Ok(_) => panic!("a protocol-6 drone connected"),
    }
    assert!(seen.try_recv().is_err(), "nothing but the protocol request was sent");
}

#[tokio::test]
async fn a_release_newer_than_crazyflie_lib_knows_is_refused_too() {
    let (link, _seen) = peer(14);
    let timeouts = Timeouts { connect: Duration::from_secs(5), ..Timeouts::default() };
    let outcome =
        DroneLink::connect_from_link(link, "radio://0/80/2M/E7E7E7E701", crazyflie_lib::NoTocCache, timeouts);
    let Err(e) = outcome.await else { panic!("a protocol-14 drone connected") };
    assert!(matches!(e, ConnectError::UnsupportedFirmware { protocol: 14, .. }), "{e}");
    assert!(e.to_string().contains("a release newer than rpf knows"), "{e}");
}
