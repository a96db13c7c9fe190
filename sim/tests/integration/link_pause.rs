//! A stalled loopback link (`LoopbackDrone::stall`, the dry run's `--link-pause`): nothing
//! gets through either way, the firmware flies on, and what the host sent meanwhile goes
//! out when the stall ends.

use std::time::Duration;

use nalgebra::Vector3;
use rpf_link::client::{DroneLink, Timeouts};
use rpf_link::codec::CrtpSetpoint;
use rpf_sim::crazyflie::firmware::SimFirmware;
use rpf_sim::crazyflie::{CrazyflieConfig, FlightState, SimCrazyflie};
use rpf_sim::loopback::connection::{LoopbackDrone, LoopbackRadio};
use rpf_sim::loopback::radio::RadioConfig;

const URI: &str = "radio://0/80/2M/E7E7E7E701";

async fn hovering() -> (DroneLink, LoopbackDrone) {
    let radio = LoopbackRadio::new(RadioConfig::default());
    let firmware = SimFirmware::new(SimCrazyflie::new(CrazyflieConfig::default(), Vector3::zeros()), 1);
    let (link, drone) = radio.connect(firmware);
    let timeouts = Timeouts { connect: Duration::from_secs(20), ..Timeouts::default() };
    let link = DroneLink::connect_from_link(link, URI, crazyflie_lib::NoTocCache, timeouts).await.unwrap();
    link.take_off(1.0, Duration::from_secs(2)).await.unwrap();
    tokio::time::sleep(Duration::from_secs(3)).await;
    let hold = CrtpSetpoint::Position { position_m: [0.0, 0.0, 1.0], yaw_deg: 0.0 };
    link.send_setpoint(hold).await.unwrap();
    tokio::time::sleep(Duration::from_millis(50)).await;
    (link, drone)
}

#[tokio::test(start_paused = true)]
async fn a_stalled_link_carries_nothing_and_delivers_what_waited_when_it_ends() {
    let (link, drone) = hovering().await;
    let telemetry = link.start_telemetry(Duration::from_millis(100)).await.unwrap();
    telemetry.next().await.unwrap();
    drone.stall(Duration::from_millis(1500));
    // The stall swallows the samples: the next one comes only after it.
    let before = tokio::time::Instant::now();
    // The landing is sent during the stall, after the notify-stop the hand-over needs.
    tokio::time::sleep(Duration::from_millis(600)).await;
    assert!(drone.with(|fw| fw.drone().is_leveling_out()), "no setpoint for 650 ms: levelled out");
    link.notify_setpoint_stop().await.unwrap();
    link.land(0.0, Duration::from_secs(2)).await.unwrap();
    tokio::time::sleep(Duration::from_millis(500)).await;
    assert_eq!(drone.with(|fw| fw.drone().state()), FlightState::Flying, "the landing waits for the link");
    // Samples produced during the stall are lost; the first after it comes once it ends.
    loop {
        telemetry.next().await.unwrap();
        if before.elapsed() >= Duration::from_millis(1500) {
            break;
        }
        assert!(before.elapsed() < Duration::from_millis(200), "a sample during the stall");
    }
    tokio::time::sleep(Duration::from_millis(100)).await;
    assert_eq!(drone.with(|fw| fw.drone().state()), FlightState::Landing, "delivered once the stall ended");
    tokio::time::sleep(Duration::from_secs(3)).await;
    assert_eq!(drone.with(|fw| fw.drone().state()), FlightState::Armed, "landed, never locked");
}

#[tokio::test(start_paused = true)]
async fn a_stall_past_the_watchdog_finds_the_firmware_locked() {
    let (link, drone) = hovering().await;
    drone.stall(Duration::from_secs(3));
    tokio::time::sleep(Duration::from_millis(2200)).await;
    assert_eq!(drone.with(|fw| fw.drone().state()), FlightState::Locked, "2 s without a setpoint");
    link.notify_setpoint_stop().await.unwrap();
    link.land(0.0, Duration::from_secs(2)).await.unwrap();
    tokio::time::sleep(Duration::from_secs(2)).await;
    assert_eq!(drone.with(|fw| fw.drone().state()), FlightState::Locked, "a reboot is needed");
}
