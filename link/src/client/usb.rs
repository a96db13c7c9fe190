//! USB, before crazyflie-link touches it: whether libusb starts, which Crazyradios are
//! plugged in and whether this user may open them, and a guard that keeps the USB layer's
//! panics from reaching the terminal.
//!
//! rusb 0.9 panics when libusb cannot start ("Can't init Global usb context", e.g. no
//! `/dev/bus/usb` in a container), on crazyradio's opener thread; crazyradio 0.7 then
//! unwraps the dead thread's channel ("called `Result::unwrap()` on an `Err` value:
//! Disconnected") in the caller. Both are caught where the link is opened, but the process's
//! panic hook prints them first. So libusb is started here first, with a context of our own
//! whose failure is an error rather than a panic; and the calls into crazyflie-link that open
//! USB run under [`quietly`], which keeps the hook quiet for panics raised inside rusb and
//! crazyradio while such a call is in flight. docs/link.md, "USB permissions", has the
//! reproduction.

use std::future::Future;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, Once};

use futures::FutureExt;

/// The Crazyradio's USB vendor and product ids (Crazyradio PA and 2.0).
pub const CRAZYRADIO_ID: (u16, u16) = (0x1915, 0x7777);

/// What to do when a Crazyradio is there but may not be opened: Bitcraze's udev rule.
pub const UDEV_HINT: &str = "add the udev rule `SUBSYSTEM==\"usb\", ATTRS{idVendor}==\"1915\", \
     ATTRS{idProduct}==\"7777\", MODE=\"0664\", GROUP=\"plugdev\"` to /etc/udev/rules.d/99-bitcraze.rules, \
     run `sudo udevadm control --reload-rules && sudo udevadm trigger`, join the plugdev group and \
     re-plug the radio (docs/link.md, \"USB permissions\")";

/// What to do when libusb cannot start at all.
pub const USB_HINT: &str = "rpf needs /dev/bus/usb (in a container, pass it through: `--device /dev/bus/usb`) \
     and, for the Crazyradios, the Bitcraze udev rule (docs/link.md, \"USB permissions\")";

/// libusb could not start: no USB at all for this process.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "USB unavailable (libusb could not start: {reason}), so no Crazyradio can be found (looked for USB 1915:7777)"
)]
pub struct UsbUnavailable {
    /// libusb's reason.
    pub reason: String,
}

/// One Crazyradio on the bus.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RadioPresent {
    /// Its index among the Crazyradios, as a `radio://N/…` URI counts them.
    pub index: usize,
    /// USB bus and address, to tell two apart.
    pub bus: u8,
    /// Address on the bus.
    pub address: u8,
    /// Whether this process may open it; `Err` holds libusb's reason (`Access`: the udev rule).
    pub access: Result<(), String>,
}

impl RadioPresent {
    /// Whether opening it failed for want of permission (fixed by [`UDEV_HINT`]).
    pub fn denied(&self) -> bool {
        self.access.as_ref().is_err_and(|e| e.contains("Access"))
    }
}

/// Starts libusb with a context of our own: `Err` where rusb's global context would panic.
pub fn check() -> Result<(), UsbUnavailable> {
    rusb::Context::new().map(drop).map_err(|e| UsbUnavailable { reason: e.to_string() })
}

/// Every Crazyradio attached, in the order crazyradio numbers them, each opened once to see
/// whether this user may (and closed again).
pub fn radios() -> Result<Vec<RadioPresent>, UsbUnavailable> {
    use rusb::UsbContext as _;
    let context = rusb::Context::new().map_err(|e| UsbUnavailable { reason: e.to_string() })?;
    let devices = context.devices().map_err(|e| UsbUnavailable { reason: e.to_string() })?;
    let mut found = Vec::new();
    for device in devices.iter() {
        let Ok(descriptor) = device.device_descriptor() else { continue };
        if (descriptor.vendor_id(), descriptor.product_id()) != CRAZYRADIO_ID {
            continue;
        }
        let access = device.open().map(drop).map_err(|e| format!("{e:?}: {e}"));
        found.push(RadioPresent {
            index: found.len(),
            bus: device.bus_number(),
            address: device.address(),
            access,
        });
    }
    Ok(found)
}

/// USB-opening calls in flight: while any is, panics raised in rusb or crazyradio are not
/// printed (they are caught and returned as errors by the caller).
static IN_FLIGHT: AtomicUsize = AtomicUsize::new(0);
/// The last panic kept quiet, for the error that replaces it.
static QUIETED: Mutex<Option<String>> = Mutex::new(None);
static HOOK: Once = Once::new();

/// Whether a panic at `file` was raised inside the USB layer.
fn in_usb_layer(file: &str) -> bool {
    file.split(['/', '\\']).any(|part| part.starts_with("rusb-") || part.starts_with("crazyradio-"))
}

fn install_hook() {
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            let usb = info.location().is_some_and(|l| in_usb_layer(l.file()));
            if usb && IN_FLIGHT.load(Ordering::SeqCst) > 0 {
                let text = info
                    .payload()
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| info.payload().downcast_ref::<&str>().map(|s| (*s).to_owned()));
                if let Ok(mut slot) = QUIETED.lock() {
                    // The first panic is the cause; the unwraps after it only follow from it.
                    slot.get_or_insert(text.unwrap_or_else(|| "the USB layer panicked".to_owned()));
                }
                return;
            }
            previous(info)
        }));
    });
}

/// Runs `call`, which opens USB through crazyflie-link, with libusb checked first, and its
/// panics caught and kept off the terminal: `Err(reason)` when libusb cannot start or the
/// call panicked, the reason being libusb's or the first panic's message.
pub async fn quietly<T>(call: impl Future<Output = T>) -> Result<T, String> {
    check().map_err(|e| e.reason)?;
    install_hook();
    IN_FLIGHT.fetch_add(1, Ordering::SeqCst);
    let outcome = std::panic::AssertUnwindSafe(call).catch_unwind().await;
    IN_FLIGHT.fetch_sub(1, Ordering::SeqCst);
    outcome.map_err(|panic| {
        let quieted = QUIETED.lock().ok().and_then(|mut slot| slot.take());
        quieted.unwrap_or_else(|| super::panic_text(&*panic))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn panics_are_placed_in_the_usb_layer_by_their_crate_folder() {
        assert!(in_usb_layer("/home/u/.cargo/registry/src/index.crates.io-1/rusb-0.9.4/src/context.rs"));
        assert!(in_usb_layer("C:\\cargo\\registry\\src\\x\\crazyradio-0.7.0\\src\\lib.rs"));
        assert!(!in_usb_layer("link/src/client.rs"));
        assert!(!in_usb_layer("/x/crazyflie-lib-0.8.2/src/subsystems/log.rs"));
    }

    /// A panic inside the guarded call comes back as its text, and the hook stays as it was
    /// for every other panic.
    #[tokio::test]
    async fn a_panicking_call_is_an_error_with_its_message() {
        if check().is_err() {
            // Without libusb the call is not even made; that is the other half of the contract.
            let e = quietly(async { 1 }).await.unwrap_err();
            assert!(!e.is_empty());
            return;
        }
        let e = quietly(async { panic!("boom") }).await.unwrap_err();
        assert_eq!(e, "boom");
        assert_eq!(quietly(async { 7 }).await, Ok(7));
    }

    #[test]
    fn the_hint_names_the_device_and_the_rule_file() {
        assert!(UDEV_HINT.contains("1915") && UDEV_HINT.contains("7777") && UDEV_HINT.contains("udevadm"));
    }
}
