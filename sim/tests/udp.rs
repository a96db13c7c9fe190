//! The simulated drones over UDP, as a cflib `udp://` client sees them.

use std::time::Duration;

use nalgebra::Vector3;
use rpf_link::codec::{Downlink, HighLevel, Uplink};
use rpf_sim::crazyflie::firmware::SimFirmware;
use rpf_sim::crazyflie::{CrazyflieConfig, FlightState, SimCrazyflie};
use rpf_sim::udp::{UdpServer, serve};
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
    assert_eq!(Downlink::decode(&exchange(&client, &[0xFF]).await), Ok(Downlink::Null));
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
