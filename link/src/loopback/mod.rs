//! The loopback backend: simulated Crazyflies reached through crazyflie-lib exactly like
//! real ones, with only the radio replaced by a model of it.

pub mod connection;
pub mod firmware;
pub mod radio;
pub mod toc;
