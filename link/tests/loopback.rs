//! crazyflie-lib, unchanged, talking to simulated Crazyflies through the loopback link.

use std::time::Duration;

use crazyflie_lib::{Crazyflie, NoTocCache};
use nalgebra::Vector3;
use rpf_link::loopback::connection::{LoopbackDrone, LoopbackRadio};
use rpf_link::loopback::firmware::SimFirmware;
use rpf_link::loopback::radio::RadioConfig;
use rpf_sim::crazyflie::{CrazyflieConfig, FlightState, SimCrazyflie};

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
