//! rpf's UDP link (`rpf_link::udp`) against the simulated firmware served over UDP, through
//! a proxy that makes the path behave as the host firmware's does: no null is ever answered
//! (the proxy drops the server's null answers) and the first copy of every request kind is
//! lost (as a full receive queue loses it). crazyflie-lib's handshake, a log block and a
//! high-level take-off must still go through, on the link's retransmissions alone.

use std::collections::HashSet;
use std::net::SocketAddr;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use nalgebra::Vector3;
use rpf_link::{DroneLink, Timeouts};
use rpf_sim::crazyflie::firmware::SimFirmware;
use rpf_sim::crazyflie::{CrazyflieConfig, FlightState, SimCrazyflie};
use rpf_sim::udp::{UdpServer, serve};
use tokio::net::UdpSocket;

/// What went through the proxy from the station, in order.
type Seen = Arc<Mutex<Vec<Vec<u8>>>>;

/// Whether the firmware answers this packet (the kinds the proxy drops once).
fn answered(datagram: &[u8]) -> bool {
    let Some(&header) = datagram.first() else { return false };
    let (port, channel) = (header >> 4, header & 3);
    matches!((port, channel), (2, 0..=2) | (4, 0) | (5, 0..=1) | (8, _) | (13, 1) | (15, 1))
}

/// A proxy between one station and `drone`: forwards both ways, drops the first station
/// datagram of each kind the firmware answers (port, channel, first data byte), and never
/// forwards a null from the drone.
async fn lossy_proxy(drone: SocketAddr) -> (SocketAddr, Seen) {
    let front = Arc::new(UdpSocket::bind("127.0.0.1:0").await.expect("proxy front"));
    let back = Arc::new(UdpSocket::bind("127.0.0.1:0").await.expect("proxy back"));
    back.connect(drone).await.expect("proxy to drone");
    let addr = front.local_addr().expect("proxy address");
    let seen: Seen = Arc::default();
    let station: Arc<Mutex<Option<SocketAddr>>> = Arc::default();
    let (f, b, s, st) = (Arc::clone(&front), Arc::clone(&back), Arc::clone(&seen), Arc::clone(&station));
    tokio::spawn(async move {
        let mut buf = [0u8; 64];
        let mut dropped = HashSet::new();
        while let Ok((n, from)) = f.recv_from(&mut buf).await {
            *st.lock().unwrap() = Some(from);
            let datagram = &buf[..n];
            s.lock().unwrap().push(datagram.to_vec());
            let kind = (datagram.first().map(|h| h & 0xF3), datagram.get(1).copied());
            if answered(datagram) && dropped.insert(kind) {
                continue;
            }
            let _ = b.send(datagram).await;
        }
    });
    tokio::spawn(async move {
        let mut buf = [0u8; 64];
        while let Ok(n) = back.recv(&mut buf).await {
            let is_null = buf.first().is_some_and(|h| h & 0xF3 == 0xF3);
            let to = *station.lock().unwrap();
            if let (false, Some(to)) = (is_null, to) {
                let _ = front.send_to(&buf[..n], to).await;
            }
        }
    });
    (addr, seen)
}

async fn served_drone() -> UdpServer {
    let drone = SimFirmware::new(SimCrazyflie::new(CrazyflieConfig::default(), Vector3::zeros()), 0);
    serve(vec![drone], 0).await.expect("serve on an OS-chosen port")
}

#[tokio::test]
async fn the_udp_link_connects_logs_and_takes_off_through_lost_requests_and_unanswered_nulls() {
    let server = served_drone().await;
    let (proxy, seen) = lossy_proxy(server.addresses()[0]).await;
    let timeouts = Timeouts { connect: Duration::from_secs(5), request: Duration::from_secs(2) };
    let link = DroneLink::connect_udp(proxy, crazyflie_lib::NoTocCache, timeouts)
        .await
        .expect("connected despite a lost request at each step");
    let telemetry = link.start_telemetry(Duration::from_millis(100)).await.expect("log block set up");
    tokio::time::timeout(Duration::from_secs(2), telemetry.next()).await.expect("a sample").expect("decodes");
    link.take_off(0.5, Duration::from_secs(1)).await.expect("take-off sent");
    let mut state = FlightState::Idle;
    for _ in 0..40 {
        tokio::time::sleep(Duration::from_millis(50)).await;
        state = server.with_drone(0, |fw| fw.drone().state()).expect("drone 0");
        if matches!(state, FlightState::TakingOff | FlightState::Flying) {
            break;
        }
    }
    assert!(
        matches!(state, FlightState::TakingOff | FlightState::Flying),
        "the lost take-off was sent again: {state:?}"
    );
    let sent = seen.lock().unwrap().clone();
    let count = |f: &dyn Fn(&[u8]) -> bool| sent.iter().filter(|d| f(d)).count();
    // The first copy of each was dropped, so each went out at least twice.
    assert!(count(&|d| d.get(1) == Some(&0x00) && d[0] & 0xF3 == 0xD1) >= 2, "protocol version");
    assert!(count(&|d| d.get(1) == Some(&0x07) && d[0] & 0xF3 == 0x80) >= 2, "take-off");
    assert!(count(&|d| d.get(1) == Some(&0x03) && d[0] & 0xF3 == 0x51) >= 2, "log block start");
    drop(telemetry);
    link.disconnect().await;
}
