//! The loopback backend: simulated Crazyflies reached through crazyflie-lib exactly like
//! real ones, with only the radio replaced by a model of it.
//!
//! [`radio::RadioModel`] is the sans-IO airtime model; [`connection::LoopbackRadio`] the
//! thin tokio adapter that joins it with each drone's
//! [`SimFirmware`](crate::crazyflie::firmware::SimFirmware) (the sans-IO CRTP side of a
//! simulated drone) behind crazyflie-link's `ConnectionTrait`, for
//! `Crazyflie::connect_from_link`.
//!
//! ```
//! use std::time::Duration;
//! use nalgebra::Vector3;
//! use rpf_link::client::{DroneLink, Timeouts};
//! use rpf_sim::crazyflie::firmware::SimFirmware;
//! use rpf_sim::crazyflie::{CrazyflieConfig, SimCrazyflie};
//! use rpf_sim::loopback::{connection::LoopbackRadio, radio::RadioConfig};
//!
//! # #[tokio::main(flavor = "current_thread")] async fn main() {
//! let radio = LoopbackRadio::new(RadioConfig::default());
//! let drone = SimFirmware::new(SimCrazyflie::new(CrazyflieConfig::default(), Vector3::zeros()), 0x01);
//! let (link, _sim) = radio.connect(drone);
//! let uri = "radio://0/80/2M/E7E7E7E701";
//! let cf = DroneLink::connect_from_link(link, uri, crazyflie_lib::NoTocCache, Timeouts::default())
//!     .await
//!     .expect("the simulated drone answers the handshake");
//! cf.take_off(0.5, Duration::from_secs(2)).await.expect("queued");
//! # }
//! ```

pub mod connection;
pub mod radio;
