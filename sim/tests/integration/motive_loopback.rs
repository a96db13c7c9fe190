//! Simulated Motive → live client over loopback, in both modes and both bitstream versions,
//! with noise, occlusion and loss visible in the client's frames and counters.

use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::time::Duration;

use rpf_mocap::natnet::Version;
use rpf_mocap::{ClientConfig, LiveClient, Mode, PoseFrame, UpAxis};
use rpf_sim::motive::{FixedScene, Impairments, MotiveConfig, Occlusion, SceneBody, SimMotive};
use tokio::time::timeout;

const LOCALHOST: IpAddr = IpAddr::V4(Ipv4Addr::LOCALHOST);
const LIMIT: Duration = Duration::from_secs(10);

fn free_port() -> u16 {
    std::net::UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

fn scene() -> FixedScene {
    FixedScene(vec![SceneBody::at(1, "cf1", [0.5, -0.5, 1.0]), SceneBody::at(2, "cf2", [1.0, 0.25, 0.75])])
}

async fn serve_and_listen(
    version: Version,
    mode: Mode,
    up: UpAxis,
    impairments: Impairments,
    frames: usize,
) -> (SimMotive, LiveClient, Vec<PoseFrame>) {
    let data_port = free_port();
    let mut config = MotiveConfig::new(version, 200.0, mode);
    config.data_port = data_port;
    config.up_axis = up;
    config.impairments = impairments;
    let sim = SimMotive::spawn(config, scene(), SocketAddr::new(LOCALHOST, 0)).await.unwrap();
    let mut client_config = ClientConfig::new(sim.command_addr(), mode);
    client_config.local = LOCALHOST;
    client_config.data_port = data_port;
    client_config.session.up_axis = up;
    let mut client = LiveClient::connect(client_config, Duration::from_secs(3)).await.unwrap();
    let mut got = Vec::new();
    timeout(LIMIT, async {
        while got.len() < frames {
            got.push(client.next_frame().await.unwrap());
        }
    })
    .await
    .unwrap_or_else(|_| panic!("{mode:?} {version}: {} of {frames} frames in {LIMIT:?}", got.len()));
    (sim, client, got)
}

async fn round_trip(version: Version, mode: Mode) {
    let impairments = Impairments {
        position_noise: 0.01,
        occlusions: vec![Occlusion {
            id: 2,
            from: Duration::from_millis(250),
            until: Duration::from_millis(450),
        }],
        loss: 0.1,
        latency: Duration::from_millis(3),
        seed: 7,
    };
    let (sim, client, frames) = serve_and_listen(version, mode, UpAxis::Z, impairments, 200).await;
    let info = client.session().server_info().unwrap();
    assert_eq!(info.protocol_version, version);
    assert_eq!(info.connection.multicast, mode == Mode::Multicast);

    // Names arrive with MODELDEF; after that every frame names both bodies.
    let named: Vec<_> =
        frames.iter().filter(|f| f.body("cf1").is_some() && f.body("cf2").is_some()).collect();
    assert!(named.len() > 150, "{} named frames", named.len());

    // Noise: cf1's x scatters around 0.5 m with σ ≈ 1 cm.
    let xs: Vec<f64> = named.iter().map(|f| f64::from(f.body("cf1").unwrap().position[0])).collect();
    let mean = xs.iter().sum::<f64>() / xs.len() as f64;
    let sd = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64).sqrt();
    assert!((mean - 0.5).abs() < 0.005 && (0.006..0.015).contains(&sd), "mean {mean} sd {sd}");

    // Occlusion: cf2 invalid exactly in its window (by Motive time), cf1 valid throughout.
    let window = 0.25..0.45;
    for f in &named {
        let cf2 = f.body("cf2").unwrap();
        let hidden = window.contains(&f.timestamp);
        assert_eq!(cf2.valid, !hidden, "frame {} at {} s", f.frame_number, f.timestamp);
        assert!(f.body("cf1").unwrap().valid);
    }
    assert!(named.iter().any(|f| !f.body("cf2").unwrap().valid), "the window was streamed");

    // Loss: frame-number gaps in the client, no more than the server dropped.
    let stats = client.session().stats();
    let lost = sim.counters().lost;
    assert!(
        stats.gap_frames > 0 && stats.gap_frames <= lost,
        "client gaps {} server lost {lost}",
        stats.gap_frames
    );
    assert_eq!(stats.out_of_order, 0);

    // Latency: Motive's part is the configured 3 ms.
    let (lat, _) = stats.server_latency().unwrap();
    assert!((lat - 0.003).abs() < 1e-4, "{lat}");
    assert_eq!(client.session().counters().decode_errors, 0);
    if mode == Mode::Unicast {
        assert!(client.session().counters().keepalives_sent > 0);
    }
}

#[tokio::test]
async fn multicast_natnet_3_0() {
    round_trip(Version::new(3, 0, 0, 0), Mode::Multicast).await;
}

#[tokio::test]
async fn multicast_natnet_4_1() {
    round_trip(Version::V4_1, Mode::Multicast).await;
}

#[tokio::test]
async fn unicast_natnet_3_0() {
    round_trip(Version::new(3, 0, 0, 0), Mode::Unicast).await;
}

#[tokio::test]
async fn unicast_natnet_4_1() {
    round_trip(Version::V4_1, Mode::Unicast).await;
}

#[tokio::test]
async fn y_up_stream_comes_out_z_up() {
    let (_sim, _client, frames) =
        serve_and_listen(Version::V4_1, Mode::Unicast, UpAxis::Y, Impairments::default(), 20).await;
    let f = frames.last().unwrap();
    assert_eq!(f.body("cf2").unwrap().position, [1.0, 0.25, 0.75]);
}

#[tokio::test]
async fn datagrams_from_a_foreign_address_are_dropped() {
    let (_sim, mut client, _) =
        serve_and_listen(Version::V4_1, Mode::Unicast, UpAxis::Z, Impairments::default(), 5).await;
    let target = client.local_addr().unwrap();
    // 127.0.0.2 is loopback too, but not the server's address.
    let intruder = tokio::net::UdpSocket::bind("127.0.0.2:0").await.unwrap();
    let serverinfo = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../mocap/tests/fixtures/natnet-motive21/serverinfo_packet_v3.bin"
    ))
    .unwrap();
    for _ in 0..3 {
        intruder.send_to(&serverinfo, target).await.unwrap();
    }
    timeout(LIMIT, async {
        while client.session().counters().foreign < 3 {
            client.next_frame().await.unwrap();
        }
    })
    .await
    .expect("the three foreign datagrams reached the client");
    assert_eq!(client.session().server_info().unwrap().application_name, "rpf simulated Motive");
}

#[tokio::test]
async fn a_second_motive_on_the_same_host_and_group_is_ignored_and_counted() {
    // Two simulated Motives multicasting to one group and data port, as two `rpf sim
    // --serve` on one machine do: each client hears only the Motive it connected to.
    let data_port = free_port();
    let spawn = |bodies: Vec<SceneBody>| {
        let mut config = MotiveConfig::new(Version::V4_1, 200.0, Mode::Multicast);
        config.data_port = data_port;
        SimMotive::spawn(config, FixedScene(bodies), SocketAddr::new(LOCALHOST, 0))
    };
    let ours = spawn(vec![SceneBody::at(1, "cf1", [0.5, -0.5, 1.0])]).await.unwrap();
    let other = spawn(vec![SceneBody::at(1, "cf1", [-2.0, 2.0, 1.0])]).await.unwrap();
    let mut config = ClientConfig::new(ours.command_addr(), Mode::Multicast);
    config.local = LOCALHOST;
    config.data_port = data_port;
    let mut client = LiveClient::connect(config, Duration::from_secs(3)).await.unwrap();
    let mut frames = Vec::new();
    timeout(LIMIT, async {
        while frames.len() < 100 {
            frames.push(client.next_frame().await.unwrap());
        }
    })
    .await
    .expect("100 frames of our Motive");
    for f in &frames {
        assert_eq!(f.bodies[0].position, [0.5, -0.5, 1.0], "frame {} is the other Motive's", f.frame_number);
    }
    let counters = client.session().counters();
    assert!(counters.untrusted >= 50, "the other Motive's frames are dropped and counted: {counters:?}");
    assert_eq!(counters.duplicates + counters.older, 0, "{counters:?}");
    drop(other);
}
