//! What the `rpf` binary's commands share, re-exported so that they and the end-to-end
//! tests name one path:
//!
//! - [`runtime`]: the station loop shared by `rpf fly`, `rpf sim` and `rpf replay`, one
//!   task per drone link, the recorder, the live status and the summary (the `rpf-runtime`
//!   crate).
//! - [`dryrun`]: the dry run's wiring: the fleet file as rpf-sim's dry-run world (a
//!   simulated Motive over NatNet on loopback and simulated Crazyflies behind loopback
//!   radios, reached through crazyflie-lib like real ones, with the faults `rpf sim` can
//!   inject), its links as the station's connectors. Here, not in the runtime, because
//!   nothing but the binary and tests may depend on rpf-sim.
//! - [`recording`]: the flight recording (the `rpf-record` crate): the station's channels
//!   (setpoints, CRTP bytes, gains, phases, events, ticks) and the fleet in the MCAP file
//!   beside the mocap ones, read back and compared with a replay's setpoints
//!   (docs/recording.md).
//!
//! The binary (`src/main.rs`) parses the command line and calls these.
#![forbid(unsafe_code)]

pub mod dryrun;
pub use rpf_record as recording;
pub use rpf_runtime as runtime;
