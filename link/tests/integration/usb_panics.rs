//! The upstream bug `client::usb` contains (docs/link.md, "Upstream bugs"): where libusb
//! cannot start, opening a radio link through crazyflie-link panics instead of returning an
//! error, and the guarded open returns one clear error instead. Runs only on a machine
//! without USB (this one and CI, containers without /dev/bus/usb); elsewhere it says so.
//! Its own test binary: the unguarded open poisons rusb's global context for the process.

use std::time::Duration;

use crazyflie_lib::NoTocCache;
use crazyflie_lib::crazyflie_link::LinkContext;
use futures::FutureExt;
use rpf_link::client::usb;
use rpf_link::client::{ConnectError, DroneLink, Timeouts};

#[tokio::test]
async fn without_usb_crazyflie_link_panics_and_the_guarded_open_is_one_error() {
    if usb::check().is_ok() {
        eprintln!("libusb starts on this machine: the bug needs a machine without USB");
        return;
    }
    let uri = "radio://0/80/2M/E7E7E7E701";
    let context = LinkContext::new();
    // Guarded: no panic reaches the hook, one error with the hint.
    let timeouts = Timeouts { connect: Duration::from_secs(20), ..Timeouts::default() };
    let e = DroneLink::connect_uri(&context, uri, NoTocCache, timeouts).await.err().expect("no USB, no link");
    assert!(matches!(e, ConnectError::Usb { .. }), "{e}");
    let message = e.to_string();
    assert!(message.contains("USB unavailable") && message.contains("/dev/bus/usb"), "{message}");
    assert!(!message.contains('\n'), "{message}");
    // Unguarded, as crazyflie-link 0.5.1 / crazyradio 0.7.0 / rusb 0.9.4 do it: a panic, the
    // caller's one being crazyradio's unwrap of its opener thread's closed channel.
    let raw = std::panic::AssertUnwindSafe(context.open_link(uri)).catch_unwind().await;
    let panic = raw.err().expect("the unguarded open panics");
    let text = panic
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| panic.downcast_ref::<&str>().map(|s| (*s).to_owned()))
        .unwrap_or_default();
    assert!(text.contains("Disconnected"), "{text}");
}
