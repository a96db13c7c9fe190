//! The lab, simulated, for the dry run and CI: what the station talks to, behind the same
//! protocols as the real thing.
//!
//! - [`crazyflie`]: a Crazyflie 2.1's firmware (commander, supervisor, high-level
//!   commander, setpoint watchdog, battery) over a credible body
//!   ([`crazyflie::SimCrazyflie`]), and its CRTP interface
//!   ([`crazyflie::firmware::SimFirmware`]), decoded with rpf-link's codec.
//! - [`loopback`]: a model of a Crazyradio's airtime and a crazyflie-link
//!   `ConnectionTrait` over it, so crazyflie-lib reaches simulated drones exactly as real
//!   ones.
//! - [`udp`]: the same simulated drones as raw CRTP over UDP, for cflib's `udp://`
//!   (`rpf sim --serve`).
//! - [`standalone_lab`]: those drones over UDP and a Motive scene that follows them, the lab
//!   `rpf sim --serve` runs with no station.
//! - [`motive`]: a simulated OptiTrack Motive, a NatNet 3.0/4.1 server, for rpf-mocap's
//!   client.
//! - [`dryrun`]: the dry run's world (`rpf sim`): all of the above joined on one clock, and
//!   the faults it injects.
//!
//! The paper's kinematic world, which `rpf train` and `rpf eval` use, is rpf-kinematic:
//! it shares nothing with this lab, and keeping it out of this crate keeps crazyflie-lib,
//! tokio and NatNet out of the trainer's and the evaluation's builds.
//!
//! Depends on rpf-link (the CRTP codec) and rpf-mocap (NatNet types and the client's
//! clock); nothing but the binary and tests depends on this crate. The sans-IO cores (the
//! Crazyflie model and its firmware, the radio model, Motive's core) take time as an
//! argument; the tokio adapters around them read a clock that may be sped up or simulated.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod crazyflie;
pub mod dryrun;
pub mod loopback;
pub mod motive;
pub mod range;
pub mod standalone_lab;
pub mod udp;
