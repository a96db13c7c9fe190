//! rpf-mocap: rigid-body poses from OptiTrack Motive, live, simulated or replayed.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

mod error;
pub mod motive;
mod net;
mod pose;
mod record;
mod replay;
mod session;
mod stats;

pub use error::Error;
pub use natnet;
pub use net::{
    ClientConfig, DEFAULT_COMMAND_PORT, DEFAULT_DATA_PORT, DEFAULT_MULTICAST_GROUP, LiveClient, now,
};
pub use pose::{BodyPose, PoseFrame, UpAxis};
pub use record::{DATAGRAM_TOPIC, NATNET_ENCODING, POSES_TOPIC, Recorder, TRANSFORMS_TOPIC, WORLD_FRAME};
pub use replay::{Pacing, PoseSource, Recording, Replay};
pub use session::{Counters, Event, Mode, Session, SessionConfig, Transmit};
pub use stats::FrameStats;
