//! The radio link to Crazyflies: the CRTP codec, the per-drone client the station uses and
//! the real-radio extras.
//!
//! - [`codec`]: pure, typed CRTP packets both ways ([`codec::Uplink`], [`codec::Downlink`]),
//!   byte-identical to cflib's and crazyflie-lib's; decoding never panics.
//! - [`client`]: [`client::DroneLink`] wraps crazyflie-lib's `Crazyflie`, bounding every
//!   await that could hang (crazyflie-lib's handshake waits have no timeout of their own).
//!   It runs over any crazyflie-link `Connection`: a Crazyradio's, or rpf-sim's loopback
//!   one to a simulated Crazyflie ([`client::DroneLink::connect_from_link`]).
//! - [`compat`]: firmware releases before protocol 12 through crazyflie-lib (which refuses
//!   them at connect): the connection wrapper that contains that check, and the facts of
//!   each release the link decides by ([`FirmwareInfo`]).
//! - [`telemetry`]: what the log blocks report ([`Telemetry`], [`PoseLogSample`]), shared by
//!   the client and the session.
//! - [`session`]: the sans-IO per-drone decisions (hand-over rule, emergency-stop
//!   keepalive, lost/locked/low-battery events) between the station and a `DroneLink`.
//! - [`stop`]: the emergency stop confirmed by the drone's own `supervisor.info`, retried
//!   by each means its release has until it is.
//! - [`radio`]: a TOC cache on disk, packed external-pose broadcasts through the shared
//!   Crazyradio's no-ack send, scan.
//! - [`channel`]: the one crazyflie-link `ConnectionTrait` of a link driven by a task over
//!   channels (the UDP link's and rpf-sim's loopback radio's).
//! - [`udp`]: a crazyflie-link `Connection` over UDP with cflib's framing, for drones that
//!   CrazySim or `rpf sim --serve` serve (`udp://HOST:PORT`): a probe and keep-alive the
//!   firmware answers (it never answers nulls), bounded retransmission of unanswered
//!   requests (UDP has no link-layer retries), the lost-link timer and statistics.
//!
//! Not here: choosing what to send each tick (the station), mocap (rpf-mocap), the
//! simulated Crazyflie, its loopback radio and its UDP serving for cflib (rpf-sim, whose
//! firmware model decodes with [`codec`]), and `rpf scan` itself (the binary calls
//! [`radio::scan`]). Protocol notes and the simulator's behaviour: `docs/link.md`.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod channel;
pub mod client;
pub mod codec;
pub mod compat;
pub mod link_timeout;
pub mod radio;
pub mod session;
pub mod stop;
pub mod telemetry;
pub mod udp;

pub use client::{
    ConnectError, DroneLink, LinkError, LinkStatistics, PoseLogSample, SupervisorInfo, Telemetry, Timeouts,
};
pub use compat::FirmwareInfo;
pub use stop::{StopMeans, StopOutcome};
