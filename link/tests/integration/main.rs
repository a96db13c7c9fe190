//! The link against crazyflie-lib and the radio (release compatibility, no radio, contained
//! USB panics), as one test binary: each file was a binary of its own, and each linked the
//! crate and its dependencies again (docs/development.md, "CI").

mod compat;
mod no_radio;
mod usb_panics;
