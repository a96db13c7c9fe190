//! The simulated lab against its clients (loopback radios, UDP serving, the simulated Motive
//! over UDP and in virtual time, telemetry, link pauses), as one test binary: each file was
//! a binary of its own, and each linked the crate and its dependencies again
//! (docs/development.md, "CI").

mod link_pause;
mod loopback;
mod motive_loopback;
mod motive_virtual_time;
mod telemetry;
mod udp;
mod udp_link;
mod udp_serve;
