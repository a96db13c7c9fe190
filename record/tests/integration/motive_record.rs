//! Our MCAP recordings of a simulated Motive, whole and cut off, replayed to the frames the
//! live client produced (moved from `sim/tests/motive_record.rs` with the recorder: rpf-record
//! already tests against rpf-sim, and rpf-sim's tests would need rpf-record).

use std::collections::BTreeMap;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::Path;
use std::time::Duration;

use rpf_mocap::natnet::Version;
use rpf_mocap::{ClientConfig, Event, LiveClient, Mode, PoseFrame, UpAxis};
use rpf_record::{Recorder, read_mocap};
use rpf_sim::motive::{FixedScene, MotiveConfig, SceneBody, SimMotive};

/// Serves on loopback, records `n` frames' datagrams and poses to `path`, and returns the
/// frames the live client produced.
async fn record_simulated(path: &Path, n: usize, flush: Duration) -> Vec<PoseFrame> {
    let localhost = IpAddr::V4(Ipv4Addr::LOCALHOST);
    let scene =
        FixedScene(vec![SceneBody::at(1, "cf1", [0.0, 0.0, 1.0]), SceneBody::at(2, "cf2", [1.0, 1.0, 0.5])]);
    let mut config = MotiveConfig::new(Version::V4_1, 240.0, Mode::Unicast);
    config.impairments.position_noise = 0.002;
    let sim = SimMotive::spawn(config, scene, SocketAddr::new(localhost, 0)).await.unwrap();
    let mut client_config = ClientConfig::new(sim.command_addr(), Mode::Unicast);
    client_config.local = localhost;
    let mut client = LiveClient::open(client_config).await.unwrap();
    let mut recorder = Recorder::create(path, &BTreeMap::new()).unwrap();
    recorder.set_flush_interval(flush);
    let mut frames = Vec::new();
    let keep = |event: &Event, _: &LiveClient| {
        if let Event::Frame(f) = event {
            frames.push(f.clone());
        }
    };
    let count = u64::try_from(n).unwrap();
    let stop = tokio::time::sleep(Duration::from_secs(10));
    let recorded =
        rpf_record::record_live(&mut client, recorder, Some(count), Duration::from_secs(5), stop, keep);
    let (got, failed) = recorded.await.unwrap();
    assert!(failed.is_none(), "{failed:?}");
    assert_eq!(got, count);
    frames
}

#[tokio::test]
async fn an_mcap_recording_replays_to_the_same_frames() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("live.mcap");
    let live = record_simulated(&path, 120, Duration::from_secs(1)).await;
    let rec = read_mocap(&path, UpAxis::Z).unwrap();
    assert_eq!(rec.truncated(), None);
    let replayed: Vec<PoseFrame> = rec.collect();
    assert_eq!(replayed, live);
    assert!(replayed.last().unwrap().body("cf2").is_some());

    // The file is a standard, indexed MCAP with the documented channels.
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("summary");
    let mut topics: Vec<_> =
        summary.channels.values().map(|c| (c.topic.clone(), c.message_encoding.clone())).collect();
    topics.sort();
    assert_eq!(
        topics,
        [("/mocap/poses", "json"), ("/mocap/tf", "json"), ("/natnet/datagram", "natnet")]
            .map(|(a, b)| (a.to_string(), b.to_string()))
    );
    let poses = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/mocap/poses")
        .map(|m| serde_json::from_slice::<serde_json::Value>(&m.data).unwrap())
        .collect::<Vec<_>>();
    assert_eq!(poses.len(), live.len());
    assert_eq!(poses[0]["frame"], live[0].frame_number);
}

#[tokio::test]
async fn a_cut_off_mcap_replays_up_to_its_last_complete_chunk() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("live.mcap");
    // A chunk every 50 ms of recording: ~12 frames per chunk at 240 Hz.
    let live = record_simulated(&path, 240, Duration::from_millis(50)).await;
    let bytes = std::fs::read(&path).unwrap();
    let cut_path = dir.path().join("cut.mcap");
    let mut previous = 0;
    for fraction in [0.3, 0.6, 0.9] {
        let cut = (bytes.len() as f64 * fraction) as usize;
        std::fs::write(&cut_path, &bytes[..cut]).unwrap();
        let rec = read_mocap(&cut_path, UpAxis::Z).unwrap();
        assert!(rec.truncated().is_some(), "cut at {cut} of {}", bytes.len());
        let got: Vec<PoseFrame> = rec.collect();
        assert!(got.len() > previous, "more file, more frames: {} after {previous}", got.len());
        assert_eq!(got[..], live[..got.len()]);
        previous = got.len();
    }
    // At most one chunk (≤ 50 ms ≈ 12 frames, plus its datagram neighbours) is lost at 90 %.
    assert!(previous + 40 > (live.len() as f64 * 0.9) as usize, "{previous} of {}", live.len());
}

#[tokio::test]
async fn a_silent_server_ends_the_recording_with_the_file_finished() {
    let localhost = IpAddr::V4(Ipv4Addr::LOCALHOST);
    // A socket that never answers: a Motive that is not streaming.
    let silent = std::net::UdpSocket::bind(SocketAddr::new(localhost, 0)).unwrap();
    let mut config = ClientConfig::new(silent.local_addr().unwrap(), Mode::Unicast);
    config.local = localhost;
    let mut client = LiveClient::open(config).await.unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("silent.mcap");
    let recorder = Recorder::create(&path, &BTreeMap::new()).unwrap();
    let wait = Duration::from_millis(200);
    let stop = std::future::pending();
    let (frames, failed) =
        rpf_record::record_live(&mut client, recorder, None, wait, stop, |_, _| {}).await.unwrap();
    assert_eq!(frames, 0);
    assert!(
        matches!(failed, Some(rpf_record::LiveRecordError::Silent { wait: w }) if w == wait),
        "{failed:?}"
    );
    let rec = read_mocap(&path, UpAxis::Z).unwrap();
    assert_eq!((rec.len(), rec.truncated()), (0, None), "finished and readable");
}
