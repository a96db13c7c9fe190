//! The lab of `rpf sim --serve`, with no station: simulated Crazyflies over UDP
//! ([`crate::udp`]) for stock cflib scripts to fly, and the scene a simulated Motive
//! streams of them, read from where their firmware flies them.
//!
//! Served drones position themselves too (a simulated deck), so a station may fly them on
//! the simulated Motive's poses or on their own estimates, whichever its fleet file says.

use std::sync::Arc;
use std::time::Duration;

use nalgebra::Vector3;

use crate::crazyflie::firmware::SimFirmware;
use crate::crazyflie::{CrazyflieConfig, FirmwareBuild, SimCrazyflie, SupervisorFault};
use crate::motive::{FnScene, Scene, SceneBody};
use crate::udp::{self, ServeConfig, UdpServer};

/// One drone to serve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ServedDrone {
    /// Where it stands on the floor, m.
    pub start: [f64; 2],
    /// The radio address's last byte its firmware answers to.
    pub radio_id: u8,
    /// The firmware it runs (`--firmware`; the default is 2026.08 on a Crazyflie 2.1).
    pub firmware: FirmwareBuild,
    /// A supervisor fault it boots with, if any.
    pub fault: Option<SupervisorFault>,
}

impl ServedDrone {
    /// A stock Crazyflie 2.1 on the default firmware, standing at `start`.
    pub fn new(start: [f64; 2], radio_id: u8) -> Self {
        Self { start, radio_id, firmware: FirmwareBuild::default(), fault: None }
    }
}

/// `drones` as simulated Crazyflies with a positioning deck, drone n on UDP port
/// `base_port + n` of 127.0.0.1.
pub async fn serve_drones(drones: &[ServedDrone], base_port: u16) -> std::io::Result<UdpServer> {
    serve_drones_with(drones, base_port, ServeConfig::default()).await
}

/// [`serve_drones`] with the server's settings (`rpf sim --serve`'s flags).
pub async fn serve_drones_with(
    drones: &[ServedDrone],
    base_port: u16,
    config: ServeConfig,
) -> std::io::Result<UdpServer> {
    let firmware = drones
        .iter()
        .map(|d| {
            let at = Vector3::new(d.start[0], d.start[1], 0.0);
            let config = CrazyflieConfig {
                onboard_positioning: true,
                supervisor: d.fault,
                ..CrazyflieConfig::with_firmware(d.firmware)
            };
            SimFirmware::new(SimCrazyflie::new(config, at), d.radio_id)
        })
        .collect();
    udp::serve_with(firmware, base_port, config).await
}

/// The scene of `server`'s drones: drone n as the rigid body `bodies[n]` (id, name), where
/// its simulated body is at the time of the frame.
pub fn scene(server: Arc<UdpServer>, bodies: Vec<(i32, String)>) -> impl Scene {
    FnScene(move |_t: Duration, out: &mut Vec<SceneBody>| {
        for (n, (id, name)) in bodies.iter().enumerate() {
            if let Some(p) = server.with_drone(n, |f| f.drone().position()) {
                out.push(SceneBody::at(*id, name.clone(), [p.x as f32, p.y as f32, p.z as f32]));
            }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn the_scene_shows_each_served_drone_where_it_stands() {
        let drones = [ServedDrone::new([1.0, -0.5], 1), ServedDrone::new([0.0, 2.0], 2)];
        let server = Arc::new(serve_drones(&drones, 0).await.unwrap());
        assert_eq!(server.addresses().len(), 2);
        let mut scene = scene(Arc::clone(&server), vec![(1, "cf1".into()), (2, "cf2".into())]);
        let mut out = Vec::new();
        scene.poses(Duration::ZERO, &mut out);
        let seen: Vec<_> =
            out.iter().map(|b| (b.id, b.name.as_str(), [b.position[0], b.position[1]])).collect();
        assert_eq!(seen, [(1, "cf1", [1.0, -0.5]), (2, "cf2", [0.0, 2.0])]);
    }
}
