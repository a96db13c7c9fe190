//! rpf-mocap: rigid-body poses from OptiTrack Motive, live, simulated or replayed.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

mod error;
mod pose;
mod session;
mod stats;

pub use error::Error;
pub use pose::{BodyPose, PoseFrame, UpAxis};
pub use session::{Counters, Event, Mode, Session, SessionConfig, Transmit};
pub use stats::FrameStats;
pub use natnet;
