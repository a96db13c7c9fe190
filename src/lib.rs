//! The rpf station's runtime: the tokio tasks that feed `rpf_station::Flight` (the sans-IO
//! flight) with mocap frames, link reports and the clock, and carry out what it decides.
//!
//! - [`runtime`]: the station loop shared by `rpf fly`, `rpf sim` and `rpf replay`, one
//!   task per drone link, the recorder, the live status and the summary.
//! - [`runtime::sim`]: the dry run's wiring: the fleet file as rpf-sim's dry-run world (a
//!   simulated Motive over NatNet on loopback and simulated Crazyflies behind loopback
//!   radios, reached through crazyflie-lib like real ones, with the faults `rpf sim` can
//!   inject), its links as the station's connectors.
//!
//! - [`recording`]: the flight recording (the `rpf-record` crate, re-exported): the
//!   station's channels (setpoints, CRTP bytes, gains, phases, events, ticks) and the fleet
//!   in the MCAP file beside the mocap ones, read back and compared with a replay's
//!   setpoints (docs/recording.md).
//!
//! The binary (`src/main.rs`) parses the command line and calls these.
#![forbid(unsafe_code)]

pub use rpf_record as recording;
pub mod runtime;
