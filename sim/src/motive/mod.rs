//! A simulated Motive: a NatNet server for dry runs and CI.
//!
//! [`spec`] parses the scene's bodies and occlusions from `rpf mocap serve`'s flags.
//!
//! [`MotiveCore`] is the sans-IO server: it answers NAT_CONNECT and NAT_REQUEST_MODELDEF,
//! keeps the unicast clients that send keepalives, and encodes one frame per
//! [`MotiveCore::handle_tick`] from a [`Scene`], with the configured noise, occlusions, loss
//! and latency applied ([`Impairments`]). [`SimMotive`] runs it on tokio sockets.
//! The bytes are NatNet 3.0 or 4.1 bitstreams encoded with the `natnet` crate, the same
//! crate rpf-mocap's client decodes with, so encode and decode are tested against each other
//! (in `sim/tests/integration/`: `motive_virtual_time.rs` in memory, `motive_loopback.rs` over
//! UDP).
//!
//! # Example
//! The simulated Motive's core and a client session, joined in memory, in virtual time:
//! ```
//! use std::net::SocketAddr;
//! use std::time::Duration;
//! use rpf_mocap::{Event, Mode, NatNetSession, NatNetConfig, natnet::Version};
//! use rpf_sim::motive::{FixedScene, MotiveConfig, MotiveCore, SceneBody};
//!
//! let server: SocketAddr = "10.0.0.1:1510".parse().unwrap();
//! let client: SocketAddr = "10.0.0.2:5000".parse().unwrap();
//! let scene = FixedScene(vec![SceneBody::at(1, "cf1", [0.5, 0.0, 1.0])]);
//! let mut motive = MotiveCore::new(MotiveConfig::new(Version::V4_1, 120.0, Mode::Unicast), Box::new(scene))?;
//! let mut session = NatNetSession::new(NatNetConfig::new(server, Mode::Unicast));
//! let now = Duration::ZERO;
//! session.handle_timeout(now); // queues NAT_CONNECT
//! while let Some(t) = session.poll_transmit() {
//!     motive.handle_datagram(now, client, &t.payload)?;
//! }
//! while let Some(reply) = motive.poll_reply() {
//!     session.handle_datagram(now, server, &reply.payload)?; // SERVERINFO
//! }
//! while let Some(t) = session.poll_transmit() {
//!     motive.handle_datagram(now, client, &t.payload)?; // NAT_REQUEST_MODELDEF
//! }
//! while let Some(reply) = motive.poll_reply() {
//!     session.handle_datagram(now, server, &reply.payload)?; // MODELDEF
//! }
//! motive.handle_tick(now)?;
//! let (frame, _destinations) = motive.poll_frame(now).expect("a frame");
//! session.handle_datagram(now, server, &frame)?;
//! let frame = std::iter::from_fn(|| session.poll_event())
//!     .find_map(|e| if let Event::Frame(f) = e { Some(f) } else { None })
//!     .expect("decoded");
//! assert_eq!(frame.body("cf1").unwrap().position, [0.5, 0.0, 1.0]);
//! # Ok::<(), rpf_mocap::MocapError>(())
//! ```

mod core;
#[cfg(feature = "clap")]
mod flags;
mod scene;
mod server;
pub mod spec;

pub use self::core::{Impairments, MotiveConfig, MotiveCore, MotiveCounters, Occlusion};
#[cfg(feature = "clap")]
pub use flags::MotiveFlags;
pub use scene::{FixedScene, FnScene, Scene, SceneBody};
pub use server::SimMotive;
pub use spec::{BodySpecError, OcclusionSpecError};
