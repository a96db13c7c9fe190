//! The radio link to Crazyflies.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod client;
pub mod codec;
pub mod loopback;
pub mod radio;
pub mod udp;
