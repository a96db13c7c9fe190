//! Everything simulated, in two worlds that share nothing:
//!
//! - [`kinematic`]: the world the RPF paper trains and evaluates in: point-mass robots
//!   stepped at dt = 0.1 s, the paper's scenarios and the families and suites `rpf eval`
//!   runs, and one episode's metrics. `rpf eval`, `rpf train` and rpf-train use it. Its
//!   items are re-exported here ([`Scenario`], [`run_episode`], …).
//! - The lab, simulated, for the dry run and CI: what the station talks to, behind the
//!   same protocols as the real thing.
//!   - [`crazyflie`]: a Crazyflie 2.1's firmware (commander, supervisor, high-level
//!     commander, setpoint watchdog, battery) over a credible body
//!     ([`crazyflie::SimCrazyflie`]), and its CRTP interface
//!     ([`crazyflie::firmware::SimFirmware`]), decoded with rpf-link's codec.
//!   - [`loopback`]: a model of a Crazyradio's airtime and a crazyflie-link
//!     `ConnectionTrait` over it, so crazyflie-lib reaches simulated drones exactly as real
//!     ones.
//!   - [`udp`]: the same simulated drones as raw CRTP over UDP, for cflib's `udp://`
//!     (`rpf sim --serve`).
//!   - [`served`]: those drones over UDP and a Motive scene that follows them, the lab
//!     `rpf sim --serve` runs with no station.
//!   - [`motive`]: a simulated OptiTrack Motive, a NatNet 3.0/4.1 server, for rpf-mocap's
//!     client.
//!   - [`dryrun`]: the dry run's world (`rpf sim`): all of the above joined on one clock,
//!     and the faults it injects.
//!
//! Depends on rpf-planner (the kinematic world's methods), rpf-link (the CRTP codec) and
//! rpf-mocap (NatNet types and the client's clock); nothing but the binary, rpf-train and
//! tests depends on this crate. The sans-IO cores (the Crazyflie model and its firmware, the
//! radio model, Motive's core, the kinematic world) take time as an argument; the tokio
//! adapters around them read a clock that may be sped up or simulated.
//!
//! ```
//! use rpf_sim::{Scenario, run_episode};
//! use rpf_planner::Orca;
//!
//! let scenario = Scenario::load("circle-8-r3").unwrap();
//! let episode = run_episode(&scenario, 0, &mut Orca::default(), false).unwrap();
//! assert_eq!(episode.metrics.robots, 8);
//! ```
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod crazyflie;
pub mod dryrun;
pub mod kinematic;
pub mod loopback;
pub mod motive;
pub mod range;
pub mod served;
pub mod udp;

pub use kinematic::{Episode, Layout, Metrics, Scenario, ScenarioError, World, run_episode, scenario};
