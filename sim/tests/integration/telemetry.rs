//! The station's telemetry through crazyflie-lib against the simulated firmware.
//!
//! crazyflie-lib 0.8.2 indexes a log data packet without checking its length, so a packet
//! shorter than its block panics inside `LogStream::next` (docs/link.md, "Upstream
//! bugs"). rpf-link's `TelemetryStream::next` catches that panic at its boundary: the
//! sample is a `LinkError::Malformed`, and the stream goes on with the next packet.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use async_trait::async_trait;
use crazyflie_lib::crazyflie_link::{
    self, Connection, ConnectionStatus, ConnectionTrait, Packet, RadioLinkStatistics,
};
use nalgebra::Vector3;
use rpf_link::client::Timeouts;
use rpf_link::{DroneLink, LinkError};
use rpf_sim::crazyflie::firmware::SimFirmware;
use rpf_sim::crazyflie::{CrazyflieConfig, SimCrazyflie};
use rpf_sim::loopback::connection::LoopbackRadio;
use rpf_sim::loopback::radio::RadioConfig;

/// Log port and its data channel.
const LOG_PORT: u8 = 5;
const LOG_DATA: u8 = 2;

/// A connection that cuts the first `short` log data packets down to `keep` bytes (block
/// id and part of the timestamp), as a glitched or hostile drone could send them.
struct Truncating {
    inner: Connection,
    short: AtomicUsize,
    keep: usize,
}

#[async_trait]
impl ConnectionTrait for Truncating {
    async fn wait_close(&self) -> String {
        self.inner.wait_close().await
    }

    async fn close(&self) {
        self.inner.close().await;
    }

    async fn status(&self) -> ConnectionStatus {
        self.inner.status().await
    }

    async fn wait_disconnect(&self) {
        self.inner.wait_disconnect().await;
    }

    async fn send_packet(&self, packet: Packet) -> crazyflie_link::error::Result<()> {
        self.inner.send_packet(packet).await
    }

    async fn recv_packet(&self) -> crazyflie_link::error::Result<Packet> {
        let packet = self.inner.recv_packet().await?;
        let log_data = packet.get_port() == LOG_PORT && packet.get_channel() == LOG_DATA;
        if log_data
            && self.short.fetch_update(Ordering::SeqCst, Ordering::SeqCst, |n| n.checked_sub(1)).is_ok()
        {
            let data = packet.get_data();
            let keep = self.keep.min(data.len());
            return Ok(Packet::new(LOG_PORT, LOG_DATA, data[..keep].to_vec()));
        }
        Ok(packet)
    }

    async fn link_statistics(&self) -> Option<RadioLinkStatistics> {
        self.inner.link_statistics().await
    }
}

async fn telemetry_through(keep: usize) {
    let radio = LoopbackRadio::new(RadioConfig::default());
    let firmware = SimFirmware::new(SimCrazyflie::new(CrazyflieConfig::default(), Vector3::zeros()), 0xE7);
    let (link, _drone) = radio.connect(firmware);
    let link = Connection::new(Box::new(Truncating { inner: link, short: AtomicUsize::new(2), keep }));
    let uri = "radio://0/80/2M/E7E7E7E7E7";
    let link = DroneLink::connect_from_link(link, uri, crazyflie_lib::NoTocCache, Timeouts::default())
        .await
        .expect("connects");
    let telemetry = link.start_telemetry(Duration::from_millis(10)).await.expect("telemetry starts");
    for _ in 0..2 {
        match telemetry.next().await {
            Err(e @ LinkError::Malformed { .. }) => {
                let text = e.to_string();
                assert!(text.contains("telemetry sample") && text.contains("panicked"), "{text}");
            }
            other => panic!("keep {keep}: a short log packet gave {other:?}"),
        }
    }
    // The stream goes on: the next, whole packet decodes.
    let sample = telemetry.next().await.expect("the next sample decodes");
    assert!(sample.battery_v > 3.0, "{sample:?}");
}

#[tokio::test]
async fn a_log_packet_shorter_than_its_block_is_an_error_not_a_panic() {
    // The block holds 7 bytes of values (pm.vbat f32, pm.state i8, supervisor.info u16)
    // after the block id and a 3-byte timestamp. crazyflie-lib's dispatcher drops packets
    // of a byte or less itself; from 2 bytes on, `LogStream::next` panicked: in the
    // timestamp (2, 3 bytes) or in the values (4 to 10 bytes).
    for keep in [2, 3, 4, 6, 10] {
        telemetry_through(keep).await;
    }
}

/// A firmware with no log memory free refuses the block (`ENOMEM`): `start_telemetry` is
/// an error naming the drone and the step, which the station turns into a refusal before
/// arming (`rpf sim --no-telemetry`, docs/failsafes.md).
#[tokio::test]
async fn telemetry_does_not_start_when_the_firmware_has_no_log_memory() {
    let radio = LoopbackRadio::new(RadioConfig::default());
    let mut firmware =
        SimFirmware::new(SimCrazyflie::new(CrazyflieConfig::default(), Vector3::zeros()), 0xE7);
    firmware.set_log_memory_full(true);
    let (link, _drone) = radio.connect(firmware);
    let uri = "radio://0/80/2M/E7E7E7E7E7";
    let link = DroneLink::connect_from_link(link, uri, crazyflie_lib::NoTocCache, Timeouts::default())
        .await
        .expect("connects");
    match link.start_telemetry(Duration::from_millis(100)).await {
        Err(e @ LinkError::Lib { .. }) => {
            let text = e.to_string();
            assert!(text.contains(uri) && text.contains("create telemetry block"), "{text}");
        }
        Err(other) => panic!("unexpected error: {other}"),
        Ok(_) => panic!("telemetry started on a firmware without log memory"),
    }
}

/// The pose log block (`[mocap] source = "onboard"`) reads the drone's own estimate and yaw:
/// a drone positioned on board, reset away from the origin, reports where it stands once
/// its deck has settled the filter.
#[tokio::test]
async fn the_pose_log_reads_the_drones_own_estimate() {
    let radio = LoopbackRadio::new(RadioConfig::default());
    let at = Vector3::new(1.25, -0.5, 0.0);
    let config = CrazyflieConfig { onboard_positioning: true, ..CrazyflieConfig::default() };
    let firmware = SimFirmware::new(SimCrazyflie::new(config, at), 0xE7);
    let (link, _drone) = radio.connect(firmware);
    let uri = "radio://0/80/2M/E7E7E7E7E7";
    let link = DroneLink::connect_from_link(link, uri, crazyflie_lib::NoTocCache, Timeouts::default())
        .await
        .expect("connects");
    link.set_param("kalman.resetEstimation", 1u8).await.expect("reset");
    let poses = link.start_pose_log(Duration::from_millis(20)).await.expect("the pose log starts");
    let mut last = None;
    for _ in 0..25 {
        last = Some(poses.next().await.expect("a pose sample"));
    }
    let p = last.unwrap();
    let [x, y, z] = p.position_m;
    assert!((x - 1.25).abs() < 1e-3 && (y + 0.5).abs() < 1e-3 && z.abs() < 1e-3, "{p:?}");
    assert!(p.yaw_rad.abs() < 1e-6, "{p:?}");
}
