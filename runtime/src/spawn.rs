//! Starting the tasks around the station loop: one per drone link, one per broadcasting
//! radio.

use rpf_link::radio::PoseBroadcaster;
use rpf_station::duration::{MAX_SECONDS, bounded};
use tokio::sync::mpsc;

use crate::drone::{self, Connector, DroneConfig, DroneHandle};
use crate::record::RecordTx;
use crate::{Options, broadcast};

/// The radios' broadcast tasks, one per radio that has a broadcaster.
pub(crate) fn spawn_radios(
    radios: usize,
    broadcasters: Vec<Option<PoseBroadcaster>>,
    records: Option<&RecordTx>,
    joins: &mut Vec<tokio::task::JoinHandle<()>>,
) -> Vec<Option<broadcast::RadioPoses>> {
    let mut broadcasters = broadcasters.into_iter();
    (0..radios)
        .map(|r| {
            let b = broadcasters.next().flatten()?;
            let (tx, join) = broadcast::spawn(b, r, records.cloned());
            joins.push(join);
            Some(broadcast::RadioPoses::new(tx))
        })
        .collect()
}

/// The drone tasks, one per enabled drone that has a connector; `unicast[i]`: drone `i`'s
/// forwarded poses go on its own link (the flight's [`rpf_station::Flight::forwards_via`]).
pub(crate) fn spawn_drones(
    options: &Options,
    connectors: Vec<Option<Connector>>,
    unicast: &[bool],
    reports: &mpsc::UnboundedSender<(usize, drone::Report)>,
    records: Option<&RecordTx>,
    joins: &mut Vec<tokio::task::JoinHandle<()>>,
) -> Vec<Option<DroneHandle>> {
    let fleet = &options.fleet;
    let onboard = fleet.mocap.onboard();
    let mut drones = Vec::with_capacity(fleet.drones.len());
    for (i, (d, connect)) in fleet.drones.iter().zip(connectors).enumerate() {
        let Some(connect) = connect.filter(|_| d.enabled) else {
            drones.push(None);
            continue;
        };
        // crazyflie-lib takes log periods of 10 ms to 2.55 s (the fleet check keeps
        // log_rate_hz within 0.4–100 Hz).
        let telemetry = bounded(1.0 / d.log_rate_hz, 0.01, 2.5);
        let config = DroneConfig {
            index: i,
            connect,
            telemetry,
            link_lost: bounded(fleet.safety.link_lost_s, 0.0, MAX_SECONDS).max(telemetry * 3),
            bench: options.bench,
            unicast_poses: unicast.get(i).copied().unwrap_or(false),
            // The log subsystem's periods are whole 10 ms up to 2.55 s (the fleet check
            // keeps the onboard rate_hz within 1–100 Hz).
            pose_log: onboard.then(|| bounded(1.0 / fleet.mocap.rate_hz, 0.01, 2.5)),
            probe: options.latency.clone(),
            name: d.name.clone(),
            speed: options.speed,
        };
        let (handle, join) = drone::spawn(config, reports.clone(), records.cloned());
        drones.push(Some(handle));
        joins.push(join);
    }
    drones
}
