//! A simulated Motive: a NatNet server for dry runs and CI.
//!
//! [`MotiveCore`] is the sans-IO server: it answers NAT_CONNECT and NAT_REQUEST_MODELDEF,
//! keeps the unicast clients that send keepalives, and encodes one frame per
//! [`MotiveCore::handle_tick`] from a [`Scene`], with the configured noise, occlusions, loss
//! and latency applied ([`Impairments`]). [`SimMotive`] runs it on tokio sockets.
//! The bytes are NatNet 3.0 or 4.1 bitstreams encoded with the `natnet` crate, the same
//! crate the client decodes with, so round trips are tested in one place.

mod core;
mod scene;
mod server;

pub use self::core::{Impairments, MotiveConfig, MotiveCore, MotiveCounters, Occlusion};
pub use scene::{FixedScene, FnScene, Scene, SceneBody};
pub use server::SimMotive;
