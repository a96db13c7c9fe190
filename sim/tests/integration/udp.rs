//! The simulated drones over UDP, as a cflib `udp://` client sees them.

use std::time::Duration;

use nalgebra::Vector3;
use rpf_link::codec::{Downlink, HighLevel, Uplink};
use rpf_sim::crazyflie::firmware::SimFirmware;
use rpf_sim::crazyflie::{CrazyflieConfig, FlightState, SimCrazyflie};
use rpf_sim::udp::{ServeConfig, UdpServer, serve, serve_with};
use tokio::net::UdpSocket;
use tokio::time::timeout;

const WAIT: Duration = Duration::from_secs(10);

fn drones(n: u8) -> Vec<SimFirmware> {
    (0..n)
        .map(|i| {
            SimFirmware::new(
                SimCrazyflie::new(CrazyflieConfig::default(), Vector3::new(f64::from(i), 0.0, 0.0)),
                i,
            )
        })
        .collect()
}

/// Serves on a free run of ports: asks the OS for a free port and retries if a
/// neighbour is taken meanwhile.
async fn serve_somewhere(n: u8) -> UdpServer {
    for _ in 0..20 {
        let probe = std::net::UdpSocket::bind("127.0.0.1:0").expect("bind probe");
        let base = probe.local_addr().expect("probe address").port();
        drop(probe);
        if base < 65000
            && let Ok(server) = serve(drones(n), base).await
        {
            return server;
        }
    }
    panic!("no free run of UDP ports");
}

async fn exchange(client: &UdpSocket, bytes: &[u8]) -> Vec<u8> {
    client.send(bytes).await.expect("send");
    let mut buf = [0u8; 64];
    let len = timeout(WAIT, client.recv(&mut buf)).await.expect("an answer in time").expect("recv");
    buf[..len].to_vec()
}

#[tokio::test]
async fn drone_n_listens_on_base_plus_n_and_answers_the_null_probe() {
    let server = serve_somewhere(2).await;
    let [a, b] = server.addresses() else { panic!("two drones") };
    assert_eq!(b.port(), a.port() + 1);
    assert!(a.ip().is_loopback());
    let client = UdpSocket::bind("127.0.0.1:0").await.expect("client");
    client.connect(b).await.expect("connect");
    assert_eq!(Downlink::decode(&exchange(&client, &[0xFF]).await), Ok(Downlink::Null));
    let mut request = Vec::new();
    Uplink::GetProtocolVersion.encode(&mut request);
    assert_eq!(Downlink::decode(&exchange(&client, &request).await), Ok(Downlink::ProtocolVersion(12)));
}

#[tokio::test]
async fn raw_crtp_packets_fly_the_drone() {
    let server = serve_somewhere(1).await;
    let client = UdpSocket::bind("127.0.0.1:0").await.expect("client");
    client.connect(server.addresses()[0]).await.expect("connect");
    let takeoff = Uplink::HighLevel(HighLevel::Takeoff {
        group_mask: 0,
        height_m: 0.3,
        yaw_rad: 0.0,
        use_current_yaw: true,
        duration_s: 0.2,
    });
    let mut bytes = Vec::new();
    takeoff.encode(&mut bytes);
    let answer = Downlink::decode(&exchange(&client, &bytes).await);
    assert_eq!(answer, Ok(Downlink::HighLevelAck { command: 7, ret: 0 }));
    let state = server.with_drone(0, |fw| fw.drone().state()).expect("drone 0");
    assert_eq!(state, FlightState::TakingOff);
}

#[tokio::test]
async fn base_port_zero_lets_the_os_pick_each_port() {
    let server = serve(drones(3), 0).await.expect("free ports");
    let ports: Vec<u16> = server.addresses().iter().map(|a| a.port()).collect();
    assert!(ports.iter().all(|&p| p != 0), "{ports:?}");
    let client = UdpSocket::bind("127.0.0.1:0").await.expect("client");
    client.connect(server.addresses()[2]).await.expect("connect");
    let answer = exchange(&client, &bytes(Uplink::GetProtocolVersion)).await;
    assert_eq!(Downlink::decode(&answer), Ok(Downlink::ProtocolVersion(12)));
}

#[tokio::test]
async fn a_taken_port_is_a_clear_error() {
    let taken = std::net::UdpSocket::bind("127.0.0.1:0").expect("bind");
    let port = taken.local_addr().expect("address").port();
    let error = serve(drones(1), port).await.err().expect("port in use");
    assert!(error.to_string().contains(&format!("127.0.0.1:{port}")), "{error}");
}

#[tokio::test]
async fn log_blocks_stream_to_the_udp_client() {
    use rpf_link::codec::{LogControl, LogVariable};

    let server = serve(drones(1), 0).await.expect("free port");
    let client = UdpSocket::bind("127.0.0.1:0").await.expect("client");
    client.connect(server.addresses()[0]).await.expect("connect");
    let vbat = LogVariable { log_type: 7, id: 0 };
    let create = LogControl::CreateBlock { block: 1, variables: heapless::Vec::from_slice(&[vbat]).unwrap() };
    for (control, ack) in [(create, 6), (LogControl::StartBlock { block: 1, period_10ms: 1 }, 3)] {
        let mut bytes = Vec::new();
        Uplink::LogControl(control).encode(&mut bytes);
        let answer = Downlink::decode(&exchange(&client, &bytes).await);
        assert_eq!(answer, Ok(Downlink::LogControlAck { command: ack, block: 1, error: 0 }));
    }
    // Samples every 10 ms, pushed without polling, as cflib's receive thread expects.
    let mut buf = [0u8; 64];
    for _ in 0..3 {
        let len = timeout(WAIT, client.recv(&mut buf)).await.expect("a sample in time").expect("recv");
        let Ok(Downlink::LogData { block: 1, values, .. }) = Downlink::decode(&buf[..len]) else {
            panic!("log data expected, got {:02x?}", &buf[..len]);
        };
        let volts = f32::from_le_bytes(values[..4].try_into().expect("a float"));
        assert!((4.0..=4.2).contains(&volts), "{volts}");
    }
}

/// Whether `client` receives anything within `wait`.
async fn hears_within(client: &UdpSocket, wait: Duration) -> Option<Vec<u8>> {
    let mut buf = [0u8; 64];
    let len = timeout(wait, client.recv(&mut buf)).await.ok()?.ok()?;
    Some(buf[..len].to_vec())
}

async fn client_of(server: &UdpServer) -> UdpSocket {
    let client = UdpSocket::bind("127.0.0.1:0").await.expect("client");
    client.connect(server.addresses()[0]).await.expect("connect");
    client
}

fn bytes(packet: Uplink) -> Vec<u8> {
    let mut bytes = Vec::new();
    packet.encode(&mut bytes);
    bytes
}

#[tokio::test]
async fn a_second_client_is_ignored_while_the_first_talks() {
    let quiet = Duration::from_millis(400);
    let server = serve_with(drones(1), 0, ServeConfig { client_timeout: quiet, ..ServeConfig::default() })
        .await
        .expect("free port");
    let first = client_of(&server).await;
    let second = client_of(&server).await;
    let version = bytes(Uplink::GetProtocolVersion);
    assert_eq!(Downlink::decode(&exchange(&first, &version).await), Ok(Downlink::ProtocolVersion(12)));
    let takeoff = bytes(Uplink::HighLevel(HighLevel::Takeoff {
        group_mask: 0,
        height_m: 0.3,
        yaw_rad: 0.0,
        use_current_yaw: true,
        duration_s: 0.2,
    }));
    // For 600 ms, longer than the timeout, the first client keeps talking every 75 ms;
    // the second's probes (answered, claiming nothing) and take-offs are dropped unread.
    for _ in 0..8 {
        assert_eq!(Downlink::decode(&exchange(&first, &version).await), Ok(Downlink::ProtocolVersion(12)));
        assert_eq!(Downlink::decode(&exchange(&second, &[0xFF]).await), Ok(Downlink::Null));
        second.send(&takeoff).await.expect("send");
        assert_eq!(hears_within(&second, Duration::from_millis(75)).await, None);
    }
    assert_eq!(server.with_drone(0, |fw| fw.drone().state()), Some(FlightState::Armed), "not taken off");
    let stats = server.stats(0).expect("drone 0");
    assert_eq!((stats.received, stats.foreign_dropped, stats.clients), (9, 8, 1), "{stats:?}");
    assert_eq!(hears_within(&first, Duration::from_millis(50)).await, None, "nothing of the second's");
}

#[tokio::test]
async fn a_new_client_is_accepted_once_the_first_goes_quiet() {
    use rpf_link::codec::{LogControl, LogVariable};

    let quiet = Duration::from_millis(200);
    let server = serve_with(drones(1), 0, ServeConfig { client_timeout: quiet, ..ServeConfig::default() })
        .await
        .expect("free port");
    let first = client_of(&server).await;
    let second = client_of(&server).await;
    let version = bytes(Uplink::GetProtocolVersion);
    assert_eq!(Downlink::decode(&exchange(&first, &version).await), Ok(Downlink::ProtocolVersion(12)));
    // The first starts a 100 ms log block, then falls silent: its samples keep coming
    // while nobody else claims the drone.
    let vbat = LogVariable { log_type: 7, id: 0 };
    let create = LogControl::CreateBlock { block: 1, variables: heapless::Vec::from_slice(&[vbat]).unwrap() };
    exchange(&first, &bytes(Uplink::LogControl(create))).await;
    exchange(&first, &bytes(Uplink::LogControl(LogControl::StartBlock { block: 1, period_10ms: 10 }))).await;
    tokio::time::sleep(quiet + Duration::from_millis(100)).await;
    let sample = hears_within(&first, Duration::from_millis(300)).await.expect("a sample while unclaimed");
    assert!(matches!(Downlink::decode(&sample), Ok(Downlink::LogData { block: 1, .. })), "{sample:02x?}");
    // Quiet for longer than the timeout: the second takes over and is answered.
    // (A sample due at that instant may come first: it goes to the new owner too.)
    second.send(&bytes(Uplink::GetProtocolVersion)).await.expect("send");
    let mut answer = None;
    while let Some(bytes) = hears_within(&second, WAIT).await {
        answer = Some(Downlink::decode(&bytes));
        if !matches!(answer, Some(Ok(Downlink::LogData { .. }))) {
            break;
        }
    }
    assert_eq!(answer, Some(Ok(Downlink::ProtocolVersion(12))));
    // Now the first is the foreign one: dropped, and its samples go to the second.
    while hears_within(&first, Duration::from_millis(20)).await.is_some() {}
    first.send(&version).await.expect("send");
    assert_eq!(hears_within(&first, Duration::from_millis(250)).await, None);
    let sample =
        hears_within(&second, Duration::from_millis(300)).await.expect("the samples follow the owner");
    assert!(matches!(Downlink::decode(&sample), Ok(Downlink::LogData { .. })), "{sample:02x?}");
    let stats = server.stats(0).expect("drone 0");
    assert_eq!((stats.clients, stats.foreign_dropped), (2, 1), "{stats:?}");
}

/// `rpf fly`'s path to a served drone: crazyflie-lib's whole handshake over rpf-link's UDP
/// link, telemetry from the simulated firmware, a take-off flown, and the link lost once
/// the server is gone.
#[tokio::test]
async fn drone_link_connects_over_udp_flies_and_loses_the_link_when_the_server_stops() {
    use rpf_link::{DroneLink, Timeouts};
    let server = serve_somewhere(1).await;
    let addr = server.addresses()[0];
    let timeouts = Timeouts { connect: WAIT, ..Timeouts::default() };
    let link = DroneLink::connect_udp(addr, crazyflie_lib::NoTocCache, timeouts).await.expect("connects");
    assert_eq!(link.uri(), format!("udp://{addr}"));
    let telemetry = link.start_telemetry(Duration::from_millis(100)).await.expect("telemetry starts");
    let sample = timeout(WAIT, telemetry.next()).await.expect("a sample in time").expect("a sample");
    assert!(sample.battery_v > 3.0, "{sample:?}");
    drop(telemetry);
    link.arm(true).await.expect("arms");
    link.take_off(0.5, Duration::from_secs(1)).await.expect("take-off sent");
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let z = server.with_drone(0, |f| f.drone().position().z).unwrap();
    assert!(z > 0.3, "the served drone took off: z = {z}");
    let stats = link.link_statistics().await;
    assert!(stats.link_quality.is_some_and(|q| q > 0.5), "{stats:?}");
    drop(server);
    let reason = timeout(WAIT, link.disconnected()).await.expect("the loss is noticed");
    assert!(reason.contains("no datagram"), "{reason}");
}
