//! The radio link to Crazyflies: the CRTP codec, the per-drone client the station uses,
//! the real-radio extras, and a loopback backend whose far end is a simulated Crazyflie.
//!
//! - [`codec`]: pure, typed CRTP packets both ways ([`codec::Uplink`], [`codec::Downlink`]),
//!   byte-identical to cflib's and crazyflie-lib's; decoding never panics.
//! - [`client`]: [`client::DroneLink`] wraps crazyflie-lib's `Crazyflie`, bounding every
//!   await that could hang (crazyflie-lib's handshake waits have no timeout of their own).
//! - [`session`]: the sans-IO per-drone decisions (hand-over rule, emergency-stop
//!   keepalive, lost/locked/low-battery events) between the station and a `DroneLink`.
//! - [`radio`]: a TOC cache on disk, packed external-pose broadcasts through the shared
//!   Crazyradio's no-ack send, scan.
//! - [`loopback`]: a `crazyflie-link` `ConnectionTrait` over a model of the radio
//!   (budget, loss, latency, jitter), answered by a simulated firmware that drives
//!   rpf-sim's [`rpf_sim::crazyflie::SimCrazyflie`]. The same crazyflie-lib code runs in
//!   tests and in the lab.
//! - [`udp`]: the same simulated drones as raw CRTP over UDP, for cflib's `udp://`.
//!
//! Not here: choosing what to send each tick (the station), mocap (rpf-mocap), and
//! `rpf scan`/`rpf sim --serve` themselves (the binary calls [`radio::scan`] and
//! [`udp::serve`]). Protocol notes and the simulator's behaviour: `docs/link.md`.
//!
//! ```
//! # #[cfg(feature = "loopback")] {
//! use std::time::Duration;
//! use nalgebra::Vector3;
//! use rpf_link::client::{DroneLink, Timeouts};
//! use rpf_link::loopback::{connection::LoopbackRadio, firmware::SimFirmware, radio::RadioConfig};
//! use rpf_sim::crazyflie::{CrazyflieConfig, SimCrazyflie};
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
//! # }
//! ```
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod client;
pub mod codec;
#[cfg(feature = "loopback")]
pub mod loopback;
pub mod radio;
pub mod session;
#[cfg(feature = "loopback")]
pub mod udp;

pub use client::{ConnectError, DroneLink, LinkError, LinkStatistics, Telemetry, Timeouts};
