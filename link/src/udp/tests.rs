//! The UDP link against a peer on loopback that frames as cflib's driver does.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use super::*;
use tokio::sync::mpsc;

/// A peer on loopback that answers each null packet with one (until silenced) and hands
/// the other datagrams, with their source, to the test.
struct Peer {
    addr: SocketAddr,
    socket: Arc<UdpSocket>,
    received: mpsc::UnboundedReceiver<(Vec<u8>, SocketAddr)>,
    silent: Arc<AtomicBool>,
}

async fn peer() -> Peer {
    let socket = Arc::new(UdpSocket::bind((Ipv4Addr::LOCALHOST, 0)).await.unwrap());
    let addr = socket.local_addr().unwrap();
    let (tx, received) = mpsc::unbounded_channel();
    let silent = Arc::new(AtomicBool::new(false));
    let (s, quiet) = (Arc::clone(&socket), Arc::clone(&silent));
    tokio::spawn(async move {
        let mut buf = [0u8; 64];
        while let Ok((n, from)) = s.recv_from(&mut buf).await {
            if quiet.load(Ordering::Relaxed) {
                continue;
            }
            if buf[..n] == [0xFF] {
                let _ = s.send_to(&[0xFF], from).await;
            } else if tx.send((buf[..n].to_vec(), from)).is_err() {
                break;
            }
        }
    });
    Peer { addr, socket, received, silent }
}

const SOON: Duration = Duration::from_secs(2);

#[tokio::test]
async fn packets_go_both_ways_one_per_datagram() {
    let mut peer = peer().await;
    let link = open(peer.addr, SOON).await.expect("the peer answers the probe");
    link.send_packet(Packet::new(7, 0, vec![1, 2, 3])).await.unwrap();
    let (got, station) = tokio::time::timeout(SOON, peer.received.recv()).await.unwrap().unwrap();
    assert_eq!(got, vec![0x70, 1, 2, 3], "the header, then the payload");

    // A null packet is link-layer only and a datagram too long for CRTP is dropped: the
    // first packet crazyflie-lib sees is the third datagram.
    peer.socket.send_to(&[0xFF], station).await.unwrap();
    peer.socket.send_to(&[0x50; 40], station).await.unwrap();
    peer.socket.send_to(&[0x52, 9, 8], station).await.unwrap();
    let p = tokio::time::timeout(SOON, link.recv_packet()).await.unwrap().unwrap();
    assert_eq!((p.get_port(), p.get_channel(), p.get_data().as_slice()), (5, 2, &[9u8, 8][..]));
    let stats = link.link_statistics().await.unwrap();
    assert!(stats.link_quality > 0.0 && stats.uplink_rate > 0.0, "{stats:?}");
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
async fn a_peer_that_falls_silent_loses_the_link_after_a_second() {
    let peer = peer().await;
    let link = open(peer.addr, SOON).await.unwrap();
    assert!(matches!(link.status().await, ConnectionStatus::Connected));
    // Keepalives hold the link while the peer answers them.
    tokio::time::sleep(Duration::from_millis(1300)).await;
    assert!(matches!(link.status().await, ConnectionStatus::Connected));
    peer.silent.store(true, Ordering::Relaxed);
    let silenced = Instant::now();
    let reason = tokio::time::timeout(Duration::from_secs(5), link.wait_close()).await.expect("lost");
    let after = silenced.elapsed();
    assert!(reason.contains("no datagram for 1000 ms"), "{reason}");
    assert!(after >= Duration::from_millis(850) && after < Duration::from_millis(2500), "{after:?}");
    assert!(link.send_packet(Packet::new(7, 0, vec![0])).await.is_err(), "a lost link refuses packets");
}

#[tokio::test]
async fn a_closed_peer_port_is_named_in_the_loss() {
    // A peer whose process ends: its task (and so its socket) is aborted after the probe.
    let socket = UdpSocket::bind((Ipv4Addr::LOCALHOST, 0)).await.unwrap();
    let addr = socket.local_addr().unwrap();
    let responder = tokio::spawn(async move {
        let mut buf = [0u8; 64];
        while let Ok((_, from)) = socket.recv_from(&mut buf).await {
            let _ = socket.send_to(&[0xFF], from).await;
        }
    });
    let link = open(addr, SOON).await.unwrap();
    responder.abort();
    let _ = responder.await;
    let reason = tokio::time::timeout(Duration::from_secs(5), link.wait_close()).await.expect("lost");
    assert!(reason.contains("no datagram for 1000 ms") && reason.contains("refuses"), "{reason}");
}
