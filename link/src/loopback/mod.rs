//! The loopback backend: simulated Crazyflies reached through crazyflie-lib exactly like
//! real ones, with only the radio replaced by a model of it.
//!
//! [`firmware::SimFirmware`] is the sans-IO CRTP side of a simulated drone (handshake,
//! TOCs in [`toc`], log blocks, params, commands); [`radio::RadioModel`] the sans-IO airtime
//! model; [`connection::LoopbackRadio`] the thin tokio adapter that joins them behind
//! crazyflie-link's `ConnectionTrait`, for `Crazyflie::connect_from_link`.

pub mod connection;
pub mod firmware;
pub mod radio;
pub mod toc;
