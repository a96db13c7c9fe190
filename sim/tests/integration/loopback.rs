//! crazyflie-lib, unchanged, talking to simulated Crazyflies through the loopback link.

use std::time::Duration;

use crazyflie_lib::{Crazyflie, NoTocCache};
use nalgebra::Vector3;
use rpf_sim::crazyflie::firmware::SimFirmware;
use rpf_sim::crazyflie::{CrazyflieConfig, FlightState, SimCrazyflie};
use rpf_sim::loopback::connection::{LoopbackDrone, LoopbackRadio};
use rpf_sim::loopback::radio::RadioConfig;

/// Generous: the handshake is quick, but CI machines are slow and shared.
const CONNECT_TIMEOUT: Duration = Duration::from_secs(20);

async fn connect(radio: &LoopbackRadio, config: CrazyflieConfig) -> (Crazyflie, LoopbackDrone) {
    let firmware = SimFirmware::new(SimCrazyflie::new(config, Vector3::zeros()), 1);
    let (link, drone) = radio.connect(firmware);
    let cf = tokio::time::timeout(CONNECT_TIMEOUT, Crazyflie::connect_from_link(link, NoTocCache))
        .await
        .expect("handshake within the timeout")
        .expect("handshake succeeds");
    (cf, drone)
}

#[tokio::test]
async fn crazyflie_lib_connects_and_reads_the_tocs() {
    let radio = LoopbackRadio::new(RadioConfig::default());
    let (cf, _drone) = connect(&radio, CrazyflieConfig::default()).await;
    let logs = cf.log.names();
    for name in ["pm.vbat", "pm.state", "supervisor.info", "stateEstimate.z"] {
        assert!(logs.iter().any(|n| n == name), "{name} in {logs:?}");
    }
    assert!(cf.param.names().iter().any(|n| n == "stabilizer.estimator"));
    let estimator: u8 = tokio::time::timeout(CONNECT_TIMEOUT, cf.param.get("stabilizer.estimator"))
        .await
        .expect("param read in time")
        .expect("param read");
    assert_eq!(estimator, 2);
}

#[tokio::test(start_paused = true)]
async fn arm_take_off_stream_notify_stop_land() {
    let radio = LoopbackRadio::new(RadioConfig::default());
    let config = CrazyflieConfig { requires_arming: true, ..Default::default() };
    let (cf, drone) = connect(&radio, config).await;
    cf.supervisor.send_arming_request(true).await.expect("arm");
    tokio::time::sleep(Duration::from_millis(100)).await;
    assert_eq!(drone.with(|fw| fw.drone().state()), FlightState::Armed);

    cf.high_level_commander.take_off(1.0, None, 2.0, None).await.expect("take off");
    tokio::time::sleep(Duration::from_secs(3)).await;
    assert_eq!(drone.with(|fw| fw.drone().state()), FlightState::Flying);

    // 10 Hz position setpoints along a line to (1, 0.5, 1), then hold there for 2 s.
    for i in 0..50u8 {
        let s = f32::from(i.min(30)) / 30.0;
        cf.commander.setpoint_position(s, 0.5 * s, 1.0, 0.0).await.expect("setpoint");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    let hovering = drone.with(|fw| fw.drone().position());
    assert!((hovering - Vector3::new(1.0, 0.5, 1.0)).norm() < 0.02, "{hovering:?}");

    cf.commander.notify_setpoint_stop(0).await.expect("notify stop");
    cf.high_level_commander.land(0.0, None, 2.0, None).await.expect("land");
    tokio::time::sleep(Duration::from_secs(3)).await;
    let landed = drone.with(|fw| (fw.drone().state(), fw.drone().position()));
    assert_eq!(landed.0, FlightState::Armed);
    assert!((landed.1 - Vector3::new(1.0, 0.5, 0.0)).norm() < 0.05, "{:?}", landed.1);
}

mod drone_link {
    use super::*;
    use async_trait::async_trait;
    use crazyflie_lib::crazyflie_link::{
        self, ConnectionStatus, ConnectionTrait, Packet, RadioLinkStatistics,
    };
    use rpf_link::client::{ConnectError, DroneLink, LinkError, Timeouts};
    use rpf_link::codec::{CrtpSetpoint, supervisor_bits};

    const URI: &str = "radio://0/80/2M/E7E7E7E701";

    /// A peer that takes every packet and never answers.
    struct Silent;

    #[async_trait]
    impl ConnectionTrait for Silent {
        async fn wait_close(&self) -> String {
            std::future::pending().await
        }
        async fn close(&self) {}
        async fn status(&self) -> ConnectionStatus {
            ConnectionStatus::Connected
        }
        async fn wait_disconnect(&self) {
            std::future::pending().await
        }
        async fn send_packet(&self, _: Packet) -> crazyflie_link::error::Result<()> {
            Ok(())
        }
        async fn recv_packet(&self) -> crazyflie_link::error::Result<Packet> {
            std::future::pending().await
        }
        async fn link_statistics(&self) -> Option<RadioLinkStatistics> {
            None
        }
    }

    async fn loopback(radio: &LoopbackRadio, config: CrazyflieConfig) -> (DroneLink, LoopbackDrone) {
        let firmware = SimFirmware::new(SimCrazyflie::new(config, Vector3::zeros()), 1);
        let (link, drone) = radio.connect(firmware);
        let timeouts = Timeouts { connect: CONNECT_TIMEOUT, ..Timeouts::default() };
        let link = DroneLink::connect_from_link(link, URI, NoTocCache, timeouts).await.expect("connects");
        (link, drone)
    }

    #[tokio::test(start_paused = true)]
    async fn a_peer_that_never_answers_times_out() {
        let link = crazyflie_link::Connection::new(Box::new(Silent));
        let timeouts = Timeouts { connect: Duration::from_secs(3), ..Timeouts::default() };
        let outcome = tokio::time::timeout(
            Duration::from_secs(60),
            DroneLink::connect_from_link(link, URI, NoTocCache, timeouts),
        )
        .await
        .expect("bounded by the connect timeout, not the test's");
        match outcome {
            Err(error @ ConnectError::Timeout { .. }) => {
                assert!(error.to_string().contains("E7E7E7E701"), "{error}");
            }
            Err(other) => panic!("expected a timeout, got {other}"),
            Ok(_) => panic!("a silent peer cannot complete a handshake"),
        }
    }

    #[tokio::test(start_paused = true)]
    async fn telemetry_reports_battery_and_supervisor_state() {
        let radio = LoopbackRadio::new(RadioConfig::default());
        let (link, _drone) = loopback(&radio, CrazyflieConfig::default()).await;
        link.take_off(0.5, Duration::from_secs(1)).await.expect("take off");
        let telemetry = link.start_telemetry(Duration::from_millis(100)).await.expect("telemetry");
        tokio::time::sleep(Duration::from_secs(2)).await;
        let sample = telemetry.next().await.expect("a sample");
        assert!((3.5..4.2).contains(&sample.battery_v), "{sample:?}");
        assert_eq!(sample.power_state, 0);
        assert_ne!(sample.supervisor_bits & supervisor_bits::IS_FLYING, 0, "{sample:?}");
        link.set_param("locSrv.extPosStdDev", 0.002f32).await.expect("param write confirmed");
    }

    #[tokio::test(start_paused = true)]
    async fn a_powered_off_drone_raises_the_disconnected_event() {
        let radio = LoopbackRadio::new(RadioConfig::default());
        let (link, drone) = loopback(&radio, CrazyflieConfig::default()).await;
        drone.power_off();
        let reason = tokio::time::timeout(Duration::from_secs(30), link.disconnected()).await.expect("event");
        assert!(reason.contains("off"), "{reason}");
        let after = link.set_param("stabilizer.estimator", 2u8).await;
        assert!(matches!(after, Err(LinkError::Lib { .. } | LinkError::Timeout { .. })), "{after:?}");
    }

    #[tokio::test(start_paused = true)]
    async fn the_watchdog_timeouts_through_the_whole_stack() {
        let radio = LoopbackRadio::new(RadioConfig::default());
        let (link, drone) = loopback(&radio, CrazyflieConfig::default()).await;
        link.take_off(1.0, Duration::from_secs(2)).await.expect("take off");
        tokio::time::sleep(Duration::from_secs(3)).await;
        let hold = CrtpSetpoint::Position { position_m: [0.0, 0.0, 1.0], yaw_deg: 0.0 };
        link.send_setpoint(hold).await.expect("setpoint");
        tokio::time::sleep(Duration::from_millis(800)).await;
        assert!(drone.with(|fw| fw.drone().is_leveling_out()), "levelled out after 500 ms");
        assert_eq!(drone.with(|fw| fw.drone().state()), FlightState::Flying);
        tokio::time::sleep(Duration::from_millis(1500)).await;
        assert_eq!(drone.with(|fw| fw.drone().state()), FlightState::Locked, "locked after 2 s");
    }

    #[tokio::test(start_paused = true)]
    async fn loss_and_budget_show_in_link_statistics() {
        // A lossy radio: retries and link quality.
        let lossy = LoopbackRadio::new(RadioConfig { loss: 0.3, seed: 1, ..RadioConfig::default() });
        let (link, _drone) = loopback(&lossy, CrazyflieConfig::default()).await;
        for _ in 0..100 {
            link.send_setpoint(CrtpSetpoint::Stop).await.expect("queued");
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
        let stats = link.link_statistics().await;
        let quality = stats.link_quality.expect("radio links report quality");
        assert!((0.55..0.85).contains(&quality), "{stats:?}");
        assert!(stats.avg_retries.expect("retries") > 0.2, "{stats:?}");

        // A radio with a 200 packet/s budget offered 1000 packets/s: the excess is dropped.
        let slow = LoopbackRadio::new(RadioConfig { packets_per_second: 200.0, ..RadioConfig::default() });
        let (link, _drone) = loopback(&slow, CrazyflieConfig::default()).await;
        for _ in 0..500 {
            link.send_setpoint(CrtpSetpoint::Stop).await.expect("queued");
            tokio::time::sleep(Duration::from_millis(1)).await;
        }
        let stats = link.link_statistics().await;
        let sent = stats.radio_send_rate.expect("rate");
        assert!(sent <= 201.0, "the budget caps transactions: {stats:?}");
        assert!(slow.stats().counters.dropped_overload > 200, "{:?}", slow.stats());
    }
}

#[tokio::test(start_paused = true)]
async fn a_toc_cache_on_disk_spares_the_second_connection_the_toc_download() {
    let dir = tempfile::tempdir().expect("temp dir");
    let cache = rpf_link::radio::FileTocCache::new(dir.path()).expect("cache");
    let radio = LoopbackRadio::new(RadioConfig::default());
    let mut handled = Vec::new();
    for _ in 0..2 {
        let firmware = SimFirmware::new(SimCrazyflie::new(CrazyflieConfig::default(), Vector3::zeros()), 1);
        let (link, drone) = radio.connect(firmware);
        let cf = tokio::time::timeout(CONNECT_TIMEOUT, Crazyflie::connect_from_link(link, cache.clone()))
            .await
            .expect("in time")
            .expect("connects");
        assert!(cf.log.names().iter().any(|n| n == "pm.vbat"), "the cached TOC is complete");
        handled.push(drone.with(|fw| fw.counters().handled));
        cf.disconnect().await;
    }
    let tocs = rpf_sim::crazyflie::toc::LOG_TOC.len() + rpf_sim::crazyflie::toc::PARAM_TOC.len();
    assert_eq!(handled[0] - handled[1], tocs as u64, "one TOC_ITEM request per entry, only the first time");
}

#[tokio::test(start_paused = true)]
async fn a_session_hands_over_from_streaming_to_landing_by_itself() {
    use rpf_link::client::{DroneLink, Timeouts};
    use rpf_link::codec::CrtpSetpoint;
    use rpf_link::session::{DroneCommand, LinkConfig, LinkSession};

    let radio = LoopbackRadio::new(RadioConfig::default());
    let firmware = SimFirmware::new(SimCrazyflie::new(CrazyflieConfig::default(), Vector3::zeros()), 1);
    let (link, drone) = radio.connect(firmware);
    let timeouts = Timeouts { connect: CONNECT_TIMEOUT, ..Timeouts::default() };
    let link = DroneLink::connect_from_link(link, "radio://0/80/2M/E7E7E7E701", NoTocCache, timeouts)
        .await
        .expect("connects");
    let start = tokio::time::Instant::now();
    let config = LinkConfig { keepalive: Some(Duration::from_millis(250)), ..LinkConfig::default() };
    let mut session = LinkSession::new(config, Duration::ZERO);
    // The station's loop: a command (if any), then the session's due work, every 100 ms.
    async fn tick(
        link: &DroneLink,
        session: &mut LinkSession,
        start: tokio::time::Instant,
        c: Option<DroneCommand>,
    ) {
        if let Some(c) = c {
            session.handle_command(start.elapsed(), c);
        }
        session.handle_timeout(start.elapsed());
        while let Some(action) = session.poll_action() {
            link.apply(action).await.expect("sent");
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    let takeoff = DroneCommand::TakeOff { height_m: 1.0, duration: Duration::from_secs(2) };
    tick(&link, &mut session, start, Some(takeoff)).await;
    for _ in 0..30 {
        tick(&link, &mut session, start, None).await;
    }
    let hold = DroneCommand::Setpoint(CrtpSetpoint::Position { position_m: [0.5, 0.0, 1.0], yaw_deg: 0.0 });
    for _ in 0..20 {
        tick(&link, &mut session, start, Some(hold)).await;
    }
    // No explicit notify-stop: the session inserts it before the land.
    let land = DroneCommand::Land { height_m: 0.0, duration: Duration::from_secs(2) };
    tick(&link, &mut session, start, Some(land)).await;
    for _ in 0..30 {
        tick(&link, &mut session, start, None).await;
    }
    let (state, position) = drone.with(|fw| (fw.drone().state(), fw.drone().position()));
    assert_eq!(state, FlightState::Armed, "landed, not locked by either watchdog");
    assert!((position - Vector3::new(0.5, 0.0, 0.0)).norm() < 0.05, "{position:?}");
}

#[tokio::test(start_paused = true)]
async fn drones_on_one_radio_share_its_budget() {
    use rpf_link::client::{DroneLink, Timeouts};
    use rpf_link::codec::CrtpSetpoint;

    // 300 transactions/s shared by two drones each offered 250 setpoints/s.
    let shared = LoopbackRadio::new(RadioConfig { packets_per_second: 300.0, ..RadioConfig::default() });
    let mut links = Vec::new();
    for id in 1..=2u8 {
        let firmware = SimFirmware::new(SimCrazyflie::new(CrazyflieConfig::default(), Vector3::zeros()), id);
        let (link, _drone) = shared.connect(firmware);
        let timeouts = Timeouts { connect: CONNECT_TIMEOUT, ..Timeouts::default() };
        let uri = format!("radio://0/80/2M/E7E7E7E70{id}");
        links.push(DroneLink::connect_from_link(link, &uri, NoTocCache, timeouts).await.expect("connects"));
    }
    let before = shared.stats().counters;
    let start = tokio::time::Instant::now();
    for _ in 0..500 {
        for link in &links {
            link.send_setpoint(CrtpSetpoint::Stop).await.expect("queued");
        }
        tokio::time::sleep(Duration::from_millis(4)).await;
    }
    let after = shared.stats().counters;
    let delivered = after.delivered - before.delivered;
    let elapsed = start.elapsed().as_secs_f64();
    assert!(
        delivered as f64 <= 300.0 * (elapsed + 0.1) + 1.0,
        "{elapsed} s at 300/s (plus the queue) at most: {before:?} {after:?}"
    );
    assert!(after.dropped_overload - before.dropped_overload > 300, "{after:?}");
    let stats = links[0].link_statistics().await;
    assert!(stats.radio_send_rate.expect("rate") <= 301.0, "{stats:?}");
}

#[tokio::test(start_paused = true)]
async fn a_sped_up_radio_runs_its_drones_firmware_faster() {
    let radio = LoopbackRadio::new(RadioConfig::default()).with_speed(4.0);
    let config = CrazyflieConfig::default();
    let (cf, drone) = connect(&radio, config).await;
    let before = drone.with(|f| f.drone().time());
    tokio::time::sleep(Duration::from_millis(500)).await;
    let after = drone.with(|f| f.drone().time());
    let ran = after.saturating_sub(before).as_secs_f64();
    assert!((ran - 2.0).abs() < 1e-3, "half a second of tokio time is {ran} s of firmware time");
    // A takeoff of 2 s (firmware time) is done after half a real second.
    let hl = &cf.high_level_commander;
    hl.take_off(0.5, None, 2.0, None).await.unwrap();
    tokio::time::sleep(Duration::from_millis(700)).await;
    let z = drone.with(|f| f.drone().position().z);
    assert!((z - 0.5).abs() < 0.05, "at {z} m");
}
