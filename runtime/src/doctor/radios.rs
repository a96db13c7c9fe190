//! The fleet's Crazyradios against what is on the USB bus.

use rpf_fleet::Fleet;
use rpf_link::client::usb::{self, RadioPresent, UsbUnavailable};

use super::{Check, Status};

/// The fleet's radios against what is on the bus (`None`: no drone flies through a radio).
pub fn radio_checks(
    fleet: &Fleet,
    present: Option<&Result<Vec<RadioPresent>, UsbUnavailable>>,
) -> Vec<Check> {
    let Some(present) = present else {
        return vec![Check::new(
            Status::Ok,
            "radios",
            "none needed: every enabled drone is reached over UDP",
        )];
    };
    let present = match present {
        Err(e) => return vec![Check::new(Status::Fail, "radios", format!("{e}; {}", usb::USB_HINT))],
        Ok(p) => p,
    };
    let mut out = Vec::new();
    for (i, r) in fleet.radios.iter().enumerate() {
        let what = format!("radio {} (channel {})", r.dongle, r.channel);
        if fleet.on_radio(i).next().is_none() {
            out.push(Check::new(Status::Skip, what, "no enabled drone flies through it"));
            continue;
        }
        let found = present.iter().find(|p| p.index == usize::from(r.dongle));
        out.push(match found {
            None => Check::new(
                Status::Fail,
                what,
                format!(
                    "no Crazyradio at index {} ({} of USB 1915:7777 plugged in); plug it in",
                    r.dongle,
                    present.len()
                ),
            ),
            Some(p) if p.denied() => Check::new(
                Status::Fail,
                what,
                format!(
                    "plugged in (bus {} address {}) but this user may not open it: {}",
                    p.bus,
                    p.address,
                    usb::UDEV_HINT
                ),
            ),
            Some(RadioPresent { access: Err(e), bus, address, .. }) => {
                Check::new(Status::Fail, what, format!("bus {bus} address {address} does not open: {e}"))
            }
            Some(p) => Check::new(
                Status::Ok,
                what,
                format!("present and permitted (bus {} address {})", p.bus, p.address),
            ),
        });
    }
    out
}
