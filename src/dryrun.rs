//! The dry run's wiring: the fleet file's drones, radios and Motive rate as rpf-sim's
//! dry-run world ([`rpf_sim::dryrun`]), its links as the station's connectors, and the
//! station's NatNet client of its simulated Motive.
//!
//! The world itself (the simulated Motive, the loopback radios and Crazyflies, the clock
//! they share, the faults) is rpf-sim's; its items are re-exported here.

use std::net::Ipv4Addr;

use anyhow::Context as _;
use rpf_fleet::Fleet;
use rpf_link::client::{DroneLink, Timeouts};
use rpf_mocap::{ClientConfig, LiveClient, Mode};
use rpf_sim::dryrun::{DroneSpec, WorldSpec};
pub use rpf_sim::dryrun::{DryRunClock, DryRunWorld, Faults};

use rpf_runtime::drone::Connector;

/// A drone's body in the simulated Motive: its rigid body id and name from the fleet file
/// (the runtime's, which names the recording's bodies the same way).
pub use rpf_runtime::body_of;

/// The simulated world of `fleet`: its enabled drones, their radios and Motive's rate. The
/// drones over UDP share one more simulated radio, standing in for the network: the dry
/// run flies them through the same loopback links as the others.
pub fn world_spec(fleet: &Fleet) -> WorldSpec {
    let drones = fleet
        .drones
        .iter()
        .enumerate()
        .map(|(i, d)| {
            d.enabled.then(|| DroneSpec {
                name: d.name.clone(),
                radio: d.radio.unwrap_or(fleet.radios.len()),
                radio_id: d.uri.radio_id().unwrap_or(0),
                start: [d.start.x, d.start.y],
                body: body_of(i, d),
            })
        })
        .collect();
    let network = usize::from(fleet.enabled().any(|d| d.radio.is_none()));
    WorldSpec {
        radios: fleet.radios.len() + network,
        mocap_rate_hz: fleet.mocap.motive_rate_hz(),
        drones,
        onboard_positioning: fleet.mocap.onboard(),
    }
}

/// Starts the world for `fleet`: its drones on their starts, on the floor. Returns the
/// world, a connector per drone for the station, and a NatNet client of the simulated
/// Motive, its handshake started.
///
/// Everything reads `clock`, which the station must read too ([`rpf_runtime::Options::clock`]):
/// on simulated time the flight is the same at any pace.
pub async fn start(
    fleet: &Fleet,
    faults: &Faults,
    clock: &DryRunClock,
) -> anyhow::Result<(DryRunWorld, Vec<Option<Connector>>, LiveClient)> {
    let (world, links) = rpf_sim::dryrun::start(&world_spec(fleet), faults, clock).await?;
    let connectors = links
        .into_iter()
        .zip(&fleet.drones)
        .map(|(link, d)| {
            let mut link = Some(link?);
            let uri = d.uri.to_string();
            // The simulated radio link is opened once; a second call (after it died: the
            // drone was powered off) finds nothing to connect to.
            let connect: Connector = Box::new(move || {
                let (link, uri) = (link.take(), uri.clone());
                Box::pin(async move {
                    match link {
                        Some(link) => {
                            DroneLink::connect_from_link(
                                link,
                                &uri,
                                crazyflie_lib::NoTocCache,
                                Timeouts::default(),
                            )
                            .await
                        }
                        None => {
                            Err(rpf_link::ConnectError::Timeout { uri, after: std::time::Duration::ZERO })
                        }
                    }
                })
            });
            Some(connect)
        })
        .collect();
    let mut client_config = ClientConfig::new(world.motive.command_addr(), Mode::Unicast);
    client_config.local = Ipv4Addr::LOCALHOST.into();
    client_config.clock = clock.mocap();
    // Opened, not connected: the station loop sees (and records) the handshake.
    let client = LiveClient::open(client_config).await.context("opening the NatNet client")?;
    Ok((world, connectors, client))
}
