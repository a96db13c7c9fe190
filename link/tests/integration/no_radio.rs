//! Without a Crazyradio, connecting by radio URI fails fast with an error naming what was
//! looked for (this machine and CI have none; the test is skipped where one is plugged in).

use std::time::Duration;

use crazyflie_lib::NoTocCache;
use crazyflie_lib::crazyflie_link::LinkContext;
use rpf_link::client::{ConnectError, DroneLink, Timeouts};

#[tokio::test]
async fn a_radio_uri_without_a_crazyradio_is_a_clear_error() {
    let context = LinkContext::new();
    let timeouts = Timeouts { connect: Duration::from_secs(20), ..Timeouts::default() };
    let outcome = DroneLink::connect_uri(&context, "radio://0/80/2M/E7E7E7E701", NoTocCache, timeouts).await;
    match outcome {
        Err(error @ ConnectError::NoRadio { .. }) => {
            let message = error.to_string();
            assert!(message.contains("no Crazyradio found") && message.contains("E7E7E7E701"), "{message}");
        }
        // Where libusb cannot start at all (containers without /dev/bus/usb).
        Err(error @ ConnectError::Usb { .. }) => {
            let message = error.to_string();
            assert!(message.contains("USB unavailable") && message.contains("1915:7777"), "{message}");
        }
        Err(other) => panic!("expected NoRadio, got: {other}"),
        Ok(_) => eprintln!("a Crazyradio and a Crazyflie answered: nothing to check here"),
    }
}
