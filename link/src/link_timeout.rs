//! How long crazyflie-link waits for an ack before it gives a radio link up, against the
//! firmware's setpoint watchdog.

use crate::session::WATCHDOG_SHUTDOWN;

/// `uri` with crazyflie-link's link `timeout` (ms without an ack before the link object
/// gives up; 1000 by default) raised past the station's recovery window, unless the fleet
/// file sets one: `silence_s` (the drone's `link_lost_s`), then the firmware's 2 s setpoint
/// watchdog, and a second to spare. Within it a stalled radio keeps its link and its queued
/// packets (the landing), which go out as soon as the drone answers, without a new
/// handshake (docs/failsafes.md, "Link silent in flight").
pub fn with_link_timeout(uri: &str, silence_s: f64) -> String {
    if uri.contains("timeout=") {
        return uri.to_owned();
    }
    // The fleet check bounds both terms; the clamp keeps a NaN from reaching the cast.
    let silence_s = if silence_s.is_finite() { silence_s.clamp(0.0, 10.0) } else { 10.0 };
    let window_s = silence_s + WATCHDOG_SHUTDOWN.as_secs_f64() + 1.0;
    let ms = (window_s * 1000.0).ceil() as u64;
    let sep = if uri.contains('?') { '&' } else { '?' };
    format!("{uri}{sep}timeout={ms}")
}

#[cfg(test)]
mod tests {
    use super::with_link_timeout;

    #[test]
    fn radio_links_outlast_the_recovery_window_unless_the_fleet_file_says_otherwise() {
        assert_eq!(
            with_link_timeout("radio://0/80/2M/E7E7E7E701", 0.5),
            "radio://0/80/2M/E7E7E7E701?timeout=3500"
        );
        assert_eq!(
            with_link_timeout("radio://0/80/2M/E7E7E7E701?safelink=0", 1.5),
            "radio://0/80/2M/E7E7E7E701?safelink=0&timeout=4500"
        );
        let own = "radio://0/80/2M/E7E7E7E701?timeout=800";
        assert_eq!(with_link_timeout(own, 0.5), own);
        assert!(with_link_timeout("radio://0/80", f64::NAN).ends_with("timeout=13000"));
    }
}
