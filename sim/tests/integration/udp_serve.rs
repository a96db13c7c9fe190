//! `rpf sim --serve` as real peers behave: cflib's scan-then-connect, CrazySim's
//! handshake, a lost first request, and a served drone of an older release. Plain UDP
//! sockets on loopback, free ports.

use std::time::Duration;

use nalgebra::Vector3;
use rpf_link::codec::{Downlink, SupervisorCommand, Uplink};
use rpf_sim::crazyflie::firmware::SimFirmware;
use rpf_sim::crazyflie::{CrazyflieConfig, SimCrazyflie};
use rpf_sim::udp::{ServeConfig, UdpServer, serve_with};
use tokio::net::UdpSocket;
use tokio::time::timeout;

const SILENCE: Duration = Duration::from_millis(200);

fn drone(config: CrazyflieConfig) -> Vec<SimFirmware> {
    vec![SimFirmware::new(SimCrazyflie::new(config, Vector3::zeros()), 1)]
}

async fn client_of(server: &UdpServer) -> UdpSocket {
    let client = UdpSocket::bind("127.0.0.1:0").await.expect("client");
    client.connect(server.addresses()[0]).await.expect("connect");
    client
}

fn bytes(packet: Uplink) -> Vec<u8> {
    let mut out = Vec::new();
    packet.encode(&mut out);
    out
}

/// What `client` hears within `wait`, log samples skipped.
async fn answer(client: &UdpSocket, wait: Duration) -> Option<Vec<u8>> {
    let mut buf = [0u8; 64];
    loop {
        let len = timeout(wait, client.recv(&mut buf)).await.ok()?.ok()?;
        if !matches!(Downlink::decode(&buf[..len]), Ok(Downlink::LogData { .. })) {
            return Some(buf[..len].to_vec());
        }
    }
}

async fn ask(client: &UdpSocket, packet: Uplink) -> Option<Downlink> {
    client.send(&bytes(packet)).await.expect("send");
    answer(client, SILENCE).await.map(|b| Downlink::decode(&b).expect("a packet the codec knows"))
}

/// Stock cflib's `scan_interfaces()` probes from a socket of its own, then `SyncCrazyflie`
/// connects from another at once: the probe must not claim the drone.
#[tokio::test]
async fn scan_then_connect_from_another_socket_is_served_at_once() {
    let server =
        serve_with(drone(CrazyflieConfig::default()), 0, ServeConfig::default()).await.expect("free port");
    let scanner = client_of(&server).await;
    scanner.send(&[0xFF]).await.expect("send");
    assert_eq!(answer(&scanner, SILENCE).await, Some(vec![0xFF]), "the server answers the probe");
    drop(scanner);
    let cflib = client_of(&server).await;
    assert_eq!(
        ask(&cflib, Uplink::LinkServiceSource).await.map(|d| matches!(d, Downlink::LinkServiceSource(_))),
        Some(true)
    );
    assert_eq!(ask(&cflib, Uplink::GetProtocolVersion).await, Some(Downlink::ProtocolVersion(12)));
    // A later probe from yet another socket is answered too and takes nothing away.
    let prober = client_of(&server).await;
    prober.send(&[0xFF]).await.expect("send");
    assert_eq!(answer(&prober, SILENCE).await, Some(vec![0xFF]));
    assert_eq!(ask(&cflib, Uplink::GetProtocolVersion).await, Some(Downlink::ProtocolVersion(12)));
    assert_eq!(server.stats(0).map(|s| s.clients), Some(1));
}

/// `--silent-nulls`: as with the bare firmware, nothing answers a null.
#[tokio::test]
async fn without_the_probe_answer_a_null_gets_nothing() {
    let config = ServeConfig { answer_null_probes: false, ..ServeConfig::default() };
    let server = serve_with(drone(CrazyflieConfig::default()), 0, config).await.expect("free port");
    let client = client_of(&server).await;
    for null in [&[0xFF][..], &[0xF3], &[0xFF, 0x01, 0x01]] {
        client.send(null).await.expect("send");
        assert_eq!(answer(&client, SILENCE).await, None, "{null:02x?}");
    }
}

#[tokio::test]
async fn the_crazysim_handshake_relays_only_after_0xf3_and_0xf4_ends_it() {
    let config = ServeConfig { crazysim_handshake: true, ..ServeConfig::default() };
    let server = serve_with(drone(CrazyflieConfig::default()), 0, config).await.expect("free port");
    let first = client_of(&server).await;
    assert_eq!(ask(&first, Uplink::GetProtocolVersion).await, None, "not relayed before 0xF3");
    first.send(&[0xF3]).await.expect("send");
    assert_eq!(ask(&first, Uplink::GetProtocolVersion).await, Some(Downlink::ProtocolVersion(12)));
    let second = client_of(&server).await;
    second.send(&[0xF3]).await.expect("send");
    assert_eq!(ask(&second, Uplink::GetProtocolVersion).await, None, "the first is connected");
    first.send(&[0xF4]).await.expect("send");
    assert_eq!(ask(&first, Uplink::GetProtocolVersion).await, None, "disconnected");
    second.send(&[0xF3]).await.expect("send");
    assert_eq!(ask(&second, Uplink::GetProtocolVersion).await, Some(Downlink::ProtocolVersion(12)));
    let stats = server.stats(0).expect("drone 0");
    assert_eq!(stats.clients, 2, "{stats:?}");
}

#[tokio::test]
async fn a_lost_first_request_is_answered_on_its_retry() {
    let config = ServeConfig { lose_first: "protocol,toc-info".parse().unwrap(), ..ServeConfig::default() };
    let server = serve_with(drone(CrazyflieConfig::default()), 0, config).await.expect("free port");
    let client = client_of(&server).await;
    assert_eq!(ask(&client, Uplink::GetProtocolVersion).await, None, "lost");
    assert_eq!(ask(&client, Uplink::GetProtocolVersion).await, Some(Downlink::ProtocolVersion(12)));
    let log_toc = Uplink::TocInfo { port: rpf_link::codec::port::LOG };
    assert_eq!(ask(&client, log_toc.clone()).await, None);
    assert!(matches!(ask(&client, log_toc).await, Some(Downlink::TocInfo { .. })));
    assert!(matches!(ask(&client, Uplink::MemoryCount).await, Some(Downlink::MemoryCount(0))), "not named");
    assert_eq!(server.stats(0).map(|s| s.lost), Some(2));
}

#[tokio::test]
async fn a_served_2025_02_drone_has_the_legacy_ports_only() {
    let config = CrazyflieConfig::with_firmware("2025.02-brushless".parse().unwrap());
    let server = serve_with(drone(config), 0, ServeConfig::default()).await.expect("free port");
    let client = client_of(&server).await;
    assert_eq!(ask(&client, Uplink::GetProtocolVersion).await, Some(Downlink::ProtocolVersion(9)));
    assert_eq!(
        ask(&client, Uplink::GetFirmwareVersion).await,
        Some(Downlink::FirmwareVersion("2025.02".try_into().unwrap()))
    );
    assert_eq!(
        ask(&client, Uplink::Supervisor(SupervisorCommand::Arm { arm: true })).await,
        None,
        "no port 9"
    );
    let echo = ask(&client, Uplink::PlatformArm { arm: true }).await;
    assert_eq!(echo, Some(Downlink::PlatformEcho(heapless::Vec::from_slice(&[0x01, 1]).unwrap())));
    tokio::time::sleep(Duration::from_millis(100)).await;
    assert_eq!(server.with_drone(0, |fw| fw.drone().supervisor_bits()), Some(0x000A), "armed, can fly");
}
