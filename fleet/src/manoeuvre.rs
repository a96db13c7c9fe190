//! The take-off and landing the station flies, in the figures a fleet file is checked
//! against: a takeoff height must clear the landed height by the take-off tolerance, and the
//! take-off and landing timeouts must leave room for the climb and the descent at these
//! rates. The station's mission flies by the same constants (it re-exports them as
//! `rpf_station::mission::*`), so that the check and the flight cannot drift apart; they
//! live here, below both, because the fleet file may not depend on the station.

/// Climb rate of the high-level takeoff, m/s: gentle enough that the Kalman filter and the
/// external poses keep up (Crazyswarm2's examples take off at about 0.5 m/s).
pub const TAKEOFF_SPEED: f64 = 0.4;
/// Descent rate of the high-level landing, m/s.
pub const LAND_SPEED: f64 = 0.3;
/// The takeoff is complete within this distance of the takeoff height, m.
pub const TAKEOFF_TOLERANCE: f64 = 0.1;
/// A drone whose markers are below this height has landed, m (a Crazyflie's markers sit a
/// few centimetres above the floor).
pub const LANDED_HEIGHT: f64 = 0.1;
/// How long after its duration the firmware may take to report a landing done, s: it
/// clears its flying bit only once the thrust has been idle for 2 s
/// (`IS_FLYING_HYSTERESIS_THRESHOLD`, supervisor.c), and the report comes with the next
/// telemetry sample.
pub const LAND_CONFIRM_S: f64 = 3.0;
