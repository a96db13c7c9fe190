//! rpf-mocap: rigid-body poses from OptiTrack Motive, live or replayed.
//!
//! Bytes become a [`PoseFrame`] here: Z-up, metres, each body named, each frame stamped with
//! Motive's mid-exposure time and our receive time. Everything the station needs from motion
//! capture comes as these frames:
//!
//! | source | how |
//! |---|---|
//! | Motive in the lab | [`LiveClient::connect`] with a [`ClientConfig`] (multicast or unicast) |
//! | simulated Motive | rpf-sim's `motive::SimMotive::spawn`, then a [`LiveClient`] as above: the same client code |
//! | a recording | a [`Recording`] from our MCAP (read by rpf-record's `read_mocap`), a pcap/pcapng capture or a Motive CSV export, which the station's replay plays on its recorded timeline (rpf-runtime) |
//!
//! The MCAP recording format (raw NatNet datagrams plus decoded poses, and the station's
//! channels beside them) is rpf-record's: its `Recorder` writes the mocap channels and its
//! `read_mocap` re-decodes them through [`Recording::from_datagrams`].
//!
//! # Layers
//! - [`NatNetSession`] is the NatNet client as a sans-IO state machine (quinn-proto style): connect
//!   handshake and retries, SERVERINFO's bitstream version, MODELDEF id → name (re-requested on
//!   the changed-models flag or an unknown id, rate-limited), unicast keepalives, trust by
//!   address, port and socket, each frame number passed on once (duplicates and older frames
//!   dropped and counted, resync on a restart), [`FrameStats`] (gaps, rate, latency). Time is
//!   an argument.
//! - [`LiveClient`] drives a `NatNetSession` over tokio UDP sockets (the multicast group is joined on a
//!   configured interface; ports are configurable, 1510/1511 by default).
//! - [`Recording`] re-decodes recorded datagrams (of a capture, or handed over by rpf-record's
//!   MCAP reader) through a passive `NatNetSession`.
//!
//! # What it does not do
//! No skeletons, markers, force plates or devices (decoded by `natnet`, not turned into poses);
//! no NatNet before 3.0; no clock synchronisation with the server (the echo requests), so the
//! receive delay is measured relative to the quickest frame, not absolutely; no data
//! subscriptions or bitstream switching; recordings are loaded whole for replay.
//!
//! # Why the `natnet` crate decodes the wire format
//! We read `natnet` 0.1.0's source before depending on it. Its reader is bounds-checked and
//! returns typed errors with byte offsets; every count is checked non-negative and against
//! the bytes left (count × smallest entry) before anything is allocated, and preallocation is
//! capped at 256 entries; in 4.1 every section's `nBytes` is checked against what its entries
//! consume; its lints warn on `unwrap`, `expect`, `panic` and string slicing. It decodes all
//! the real Motive 2.1 fixtures to the documented values (tests/decode.rs), every truncation of
//! them is an error, and property tests over random and mutated datagrams find no panic. It
//! covers NatNet 3.0, 3.1, 4.0 and 4.1 frames, MODELDEF and SERVERINFO, and encodes them too,
//! which the simulated Motive (in rpf-sim) uses, so encode and decode are tested against each
//! other there.
//! Its one gap for us: it refuses NatNet 4.2+, whose frames keep the 4.1 layout (only MODELDEF
//! gained a rotation offset); [`NatNetSession`] decodes 4.2+ frames with the 4.1 layout and reads
//! MODELDEF leniently (names and ids only), tested with a 4.2-style MODELDEF.
//!
//! pcap/pcapng parsing is `pcap-file` 2.0, with one correction: it returns a pcapng packet's
//! raw timestamp ticks as nanoseconds whatever the interface's `if_tsresol` (microseconds by
//! default), so our capture reader applies the resolution itself. Ethernet/IP/UDP headers are
//! `etherparse`, which takes the payload from the UDP length (tcpdump pads short frames).
//!
//! # Example
//! rpf-sim's `motive` module joins its simulated Motive's core and a [`NatNetSession`] in memory,
//! in virtual time: the sans-IO client without a socket.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

#[cfg(feature = "clap")]
mod client_flags;
mod describe;
mod error;
mod live_client;
mod pose;
mod ratelimit;
mod replay;
mod session;
mod stats;

#[cfg(feature = "clap")]
pub use client_flags::{ClientFlags, ServerAddrError};
pub use error::MocapError;
pub use live_client::{
    ClientConfig, Clock, DEFAULT_COMMAND_PORT, DEFAULT_DATA_PORT, DEFAULT_MULTICAST_GROUP, LiveClient, now,
};
pub use natnet;
pub use pose::{BodyPose, PoseFrame, UpAxis};
pub use ratelimit::WarnLimiter;
pub use replay::Recording;
pub use session::{
    Counters, DatagramVerdict, DropReason, Event, Inbound, Mode, NatNetConfig, NatNetSession, Transmit,
};
pub use stats::FrameStats;
