//! The UDP link against fake peers on loopback that frame as cflib's driver does and answer
//! as the firmware answers: never a null, each request on its own port and channel.

use std::collections::HashSet;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use super::*;
use tokio::sync::mpsc;

/// How a fake drone behaves.
#[derive(Clone, Copy, Default)]
struct Behaviour {
    /// Drop the first datagram of each request kind (port, channel, command byte), as a full
    /// receive queue of the host firmware drops one.
    drop_first: bool,
    /// Relay nothing until a lone `0xF3` arrives, as CrazySim's 2024 plugin does.
    needs_connect_byte: bool,
}

/// A fake drone: answers what the firmware answers (link service, protocol and firmware
/// version, TOCs of two log variables and one param, memory count, log control, params, the
/// high-level commander), never a null, and hands every datagram it gets to the test.
struct FakeDrone {
    addr: SocketAddr,
    socket: Arc<UdpSocket>,
    received: mpsc::UnboundedReceiver<Vec<u8>>,
    silent: Arc<AtomicBool>,
    /// Where the last datagram came from.
    station: Arc<Mutex<Option<SocketAddr>>>,
}

const LOG_TOC: [(u8, &str, &str); 2] = [(7, "pm", "vbat"), (2, "supervisor", "info")];
const PARAM_TOC: [(u8, &str, &str); 1] = [(0x08, "stabilizer", "stop")];

fn toc_item(request: &[u8], toc: &[(u8, &str, &str)]) -> Option<Vec<u8>> {
    let id = u16::from_le_bytes([*request.get(2)?, *request.get(3)?]);
    let (kind, group, name) = toc.get(usize::from(id))?;
    let mut answer = request[..4].to_vec();
    answer.push(*kind);
    for part in [group, name] {
        answer.extend_from_slice(part.as_bytes());
        answer.push(0);
    }
    Some(answer)
}

/// The firmware's answer to `request`, header in its `00` form, if it answers.
fn answer(request: &[u8]) -> Option<Vec<u8>> {
    let (&header, data) = request.split_first()?;
    let header = header & 0xF3;
    let (port, channel) = (header >> 4, header & 3);
    let reply = |rest: &[u8]| Some([&[header], rest].concat());
    match (port, channel, data.first().copied()?) {
        (15, 0, _) => Some(request.to_vec()),
        (15, 1, _) => {
            let mut text = b"Bitcraze Crazyflie".to_vec();
            text.resize(30, 0);
            reply(&text)
        }
        (13, 1, 0) => reply(&[0, 12]),
        (13, 1, 1) => reply(b"\x012026.04"),
        (5, 0, 3) => reply(&[3, LOG_TOC.len() as u8, 0, 1, 2, 3, 4, 16, 128]),
        (2, 0, 3) => reply(&[3, PARAM_TOC.len() as u8, 0, 5, 6, 7, 8]),
        (5, 0, 2) => toc_item(request, &LOG_TOC),
        (2, 0, 2) => toc_item(request, &PARAM_TOC),
        (4, 0, 1) => reply(&[1, 0]),
        (5, 1, 5) => reply(&[5, 0, 0]),
        (5, 1, cmd) => reply(&[cmd, *data.get(1)?, 0]),
        (2, 1, _) => reply(&[data[0], *data.get(1)?, 0, 0]),
        (2, 2, _) => Some(request.to_vec()),
        (8, _, cmd) => reply(&[cmd, *data.get(1).unwrap_or(&0), 0, 0]),
        _ => None,
    }
}

async fn fake_drone(behaviour: Behaviour) -> FakeDrone {
    let socket = Arc::new(UdpSocket::bind((Ipv4Addr::LOCALHOST, 0)).await.unwrap());
    let addr = socket.local_addr().unwrap();
    let (tx, received) = mpsc::unbounded_channel();
    let silent = Arc::new(AtomicBool::new(false));
    let station = Arc::new(Mutex::new(None));
    let (s, quiet, from_addr) = (Arc::clone(&socket), Arc::clone(&silent), Arc::clone(&station));
    tokio::spawn(async move {
        let mut buf = [0u8; 64];
        let mut dropped = HashSet::new();
        let mut relaying = !behaviour.needs_connect_byte;
        while let Ok((n, from)) = s.recv_from(&mut buf).await {
            if n == 0 {
                continue;
            }
            let datagram = buf[..n].to_vec();
            *from_addr.lock().unwrap() = Some(from);
            let _ = tx.send(datagram.clone());
            match datagram[..] {
                [0xF3] => relaying = true,
                [0xF4] if behaviour.needs_connect_byte => relaying = false,
                _ => {}
            }
            if quiet.load(Ordering::Relaxed) || !relaying {
                continue;
            }
            let kind = (datagram[0] & 0xF3, datagram.get(1).copied());
            if behaviour.drop_first && answer(&datagram).is_some() && dropped.insert(kind) {
                continue;
            }
            if let Some(reply) = answer(&datagram) {
                let _ = s.send_to(&reply, from).await;
            }
        }
    });
    FakeDrone { addr, socket, received, silent, station }
}

const SOON: Duration = Duration::from_secs(3);

/// Every datagram the drone got so far.
fn got(drone: &mut FakeDrone) -> Vec<Vec<u8>> {
    std::iter::from_fn(|| drone.received.try_recv().ok()).collect()
}

#[tokio::test]
async fn opens_with_crazysims_connect_byte_and_the_link_service_source_request() {
    let mut drone = fake_drone(Behaviour::default()).await;
    let link = open(drone.addr, SOON).await.expect("the drone answers the source request");
    let first = got(&mut drone);
    assert_eq!(first[..2], [vec![0xF3], vec![0xFD, 0x00]], "{first:02x?}");
    link.send_packet(Packet::new(7, 0, vec![1, 2, 3])).await.unwrap();
    let sent = tokio::time::timeout(SOON, drone.received.recv()).await.unwrap().unwrap();
    assert_eq!(sent, vec![0x70, 1, 2, 3], "the header, then the payload");
    link.close().await;
    let last = tokio::time::timeout(SOON, drone.received.recv()).await.unwrap().unwrap();
    assert_eq!(last, vec![0xF4], "CrazySim's disconnect byte on close");
}

#[tokio::test]
async fn delivers_what_the_drone_sends_but_not_nulls_nor_the_links_own_answers() {
    let drone = fake_drone(Behaviour::default()).await;
    let link = open(drone.addr, SOON).await.unwrap();
    let station = drone.station.lock().unwrap().expect("the probe came from the station");
    // Nulls, over-long datagrams, a keep-alive echo: none reaches crazyflie-lib; the log
    // sample after them does.
    drone.socket.send_to(&[0xFF], station).await.unwrap();
    drone.socket.send_to(&[0x50; 40], station).await.unwrap();
    drone.socket.send_to(&[0xF0, b'r', b'p', b'f', b'k'], station).await.unwrap();
    drone.socket.send_to(&[0x52, 9, 8], station).await.unwrap();
    let p = tokio::time::timeout(SOON, link.recv_packet()).await.unwrap().unwrap();
    assert_eq!((p.get_port(), p.get_channel(), p.get_data().as_slice()), (5, 2, &[9u8, 8][..]));
    link.send_packet(Packet::new(7, 0, vec![0])).await.unwrap();
    let stats = link.link_statistics().await.unwrap();
    assert!(stats.link_quality > 0.0, "{stats:?}");
    link.close().await;
}

#[tokio::test]
async fn nothing_listening_is_no_answer_naming_the_port() {
    // A port that was just free: bind, note, drop.
    let addr = std::net::UdpSocket::bind((Ipv4Addr::LOCALHOST, 0)).unwrap().local_addr().unwrap();
    let err = open(addr, Duration::from_millis(300)).await.map(|_| ()).unwrap_err();
    let text = err.to_string();
    assert!(text.contains(&addr.to_string()) && text.contains("no answer"), "{text}");
}

#[tokio::test]
async fn a_drone_that_never_answers_nulls_stays_connected_while_idle_and_is_lost_once_silent() {
    let mut drone = fake_drone(Behaviour::default()).await;
    let link = open(drone.addr, SOON).await.unwrap();
    // Nothing is sent and the drone sends nothing unasked: the keep-alives hold the link.
    tokio::time::sleep(Duration::from_millis(1300)).await;
    assert!(matches!(link.status().await, ConnectionStatus::Connected));
    let sent = got(&mut drone);
    let echoes = sent.iter().filter(|d| d[0] == 0xFC && d[1..] == KEEPALIVE_MARKER).count();
    assert!(echoes >= 3, "a keep-alive echo each 250 ms of silence: {sent:02x?}");
    drone.silent.store(true, Ordering::Relaxed);
    let silenced = Instant::now();
    let reason = tokio::time::timeout(Duration::from_secs(5), link.wait_close()).await.expect("lost");
    let after = silenced.elapsed();
    assert!(reason.contains("no datagram for 1000 ms"), "{reason}");
    assert!(after >= Duration::from_millis(700) && after < Duration::from_millis(2500), "{after:?}");
    assert!(link.send_packet(Packet::new(7, 0, vec![0])).await.is_err(), "a lost link refuses packets");
}

#[tokio::test]
async fn a_closed_peer_port_is_named_in_the_loss() {
    // A drone whose process ends: its task (and so its socket) is aborted after the probe.
    let socket = UdpSocket::bind((Ipv4Addr::LOCALHOST, 0)).await.unwrap();
    let addr = socket.local_addr().unwrap();
    let responder = tokio::spawn(async move {
        let mut buf = [0u8; 64];
        while let Ok((n, from)) = socket.recv_from(&mut buf).await {
            if let Some(reply) = answer(&buf[..n]) {
                let _ = socket.send_to(&reply, from).await;
            }
        }
    });
    let link = open(addr, SOON).await.unwrap();
    responder.abort();
    let _ = responder.await;
    let reason = tokio::time::timeout(Duration::from_secs(5), link.wait_close()).await.expect("lost");
    assert!(reason.contains("no datagram for 1000 ms") && reason.contains("refuses"), "{reason}");
}

#[tokio::test]
async fn a_plugin_that_relays_only_after_the_connect_byte_is_connected_and_released() {
    let mut drone = fake_drone(Behaviour { needs_connect_byte: true, ..Behaviour::default() }).await;
    let link = open(drone.addr, SOON).await.expect("relayed after 0xF3");
    link.close().await;
    let sent: Vec<Vec<u8>> = std::iter::from_fn(|| drone.received.try_recv().ok()).collect();
    assert_eq!(sent.first(), Some(&vec![0xF3]), "{sent:02x?}");
    // The close's 0xF4 may still be on its way.
    let last = match sent.last() {
        Some(d) if d == &[0xF4] => d.clone(),
        _ => tokio::time::timeout(SOON, drone.received.recv()).await.unwrap().unwrap(),
    };
    assert_eq!(last, vec![0xF4]);
}

/// crazyflie-lib's whole handshake, and rpf's firmware-version request after it, through
/// `DroneLink::connect_udp`.
async fn connect(drone: &FakeDrone) -> Result<crate::DroneLink, crate::ConnectError> {
    let timeouts = crate::Timeouts { connect: SOON, request: Duration::from_secs(1) };
    crate::DroneLink::connect_udp(drone.addr, crazyflie_lib::NoTocCache, timeouts).await
}

#[tokio::test]
async fn drone_link_connects_to_a_drone_that_drops_the_first_of_each_request() {
    let mut drone = fake_drone(Behaviour { drop_first: true, ..Behaviour::default() }).await;
    let cf = connect(&drone).await.expect("connected within the bound despite a lost request at each step");
    let sent = got(&mut drone);
    let count = |request: &[u8]| sent.iter().filter(|d| d[..] == *request).count();
    // Each request whose first copy was dropped went out again, once.
    for request in [
        &[0xD1, 0x00][..],
        &[0x50, 0x03],
        &[0x20, 0x03],
        &[0x40, 0x01],
        &[0x51, 0x05],
        &[0x50, 0x02, 0, 0],
        &[0x20, 0x02, 0, 0],
    ] {
        assert_eq!(count(request), 2, "{request:02x?} in {sent:02x?}");
    }
    // The TOC items not dropped went out once: nothing is repeated that was answered.
    assert_eq!(count(&[0x50, 0x02, 1, 0]), 1);
    assert!(count(&[0xFD, 0x00]) >= 2, "the probe, repeated");
    assert!(sent.iter().all(|d| d[..] != [0xFF] || d.len() == 1), "nulls are lone bytes");
    cf.disconnect().await;
}

#[tokio::test]
async fn drone_link_connects_through_a_plugin_that_needs_the_connect_byte_and_drops_requests() {
    let drone = fake_drone(Behaviour { drop_first: true, needs_connect_byte: true }).await;
    let cf = connect(&drone).await.expect("connected");
    assert!(cf.firmware().protocol >= 12);
    cf.disconnect().await;
}
