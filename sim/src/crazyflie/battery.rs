//! A 1S LiPo (the Crazyflie 2.1's 250 mAh cell) that discharges while the motors run.
//!
//! Charge falls at the hover rate (a full cell lasts [`BatteryConfig::flight_s`], about
//! seven minutes for a Crazyflie 2.1) while the motors spin and at a trickle otherwise.
//! Open-circuit voltage follows a piecewise-linear LiPo curve and the motors' load sags it
//! by [`LOAD_SAG_V`]. Below 3.2 V (the firmware's low-voltage threshold) `pm.state`
//! reports low power.

/// Voltage drop under hover load, V.
pub const LOAD_SAG_V: f64 = 0.25;
/// `pm.state` low-power threshold, V (firmware `LOW_VOLTAGE`).
pub const LOW_VOLTAGE_V: f64 = 3.2;

/// Open-circuit voltage at state of charge 1.0, 0.9, … 0.0.
const OCV_CURVE: [f64; 11] = [4.20, 4.06, 3.98, 3.92, 3.87, 3.82, 3.79, 3.75, 3.70, 3.60, 3.30];

/// Battery settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BatteryConfig {
    /// State of charge at boot, 0..1.
    pub initial_charge: f64,
    /// Seconds of flight from full to empty.
    pub flight_s: f64,
    /// Seconds from full to empty with the motors off (electronics and radio only).
    pub idle_s: f64,
}

impl Default for BatteryConfig {
    fn default() -> Self {
        Self { initial_charge: 1.0, flight_s: 420.0, idle_s: 4.0 * 3600.0 }
    }
}

/// The firmware's `pm.state` values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(i8)]
pub enum PowerState {
    /// On battery.
    Battery = 0,
    /// Charging.
    Charging = 1,
    /// Charged.
    Charged = 2,
    /// Battery low: land.
    LowPower = 3,
    /// About to shut down.
    Shutdown = 4,
}

/// The battery's state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Battery {
    config: BatteryConfig,
    charge: f64,
    loaded: bool,
}

impl Battery {
    /// A battery at its configured initial charge.
    pub fn new(config: BatteryConfig) -> Self {
        Self { config, charge: config.initial_charge.clamp(0.0, 1.0), loaded: false }
    }

    /// Drains it for `dt_s` seconds, with motors running or not.
    pub fn drain(&mut self, dt_s: f64, motors_on: bool) {
        let life = if motors_on { self.config.flight_s } else { self.config.idle_s };
        if life > 0.0 {
            self.charge = (self.charge - dt_s / life).max(0.0);
        }
        self.loaded = motors_on;
    }

    /// State of charge, 0..1.
    pub fn charge(&self) -> f64 {
        self.charge
    }

    /// Terminal voltage (`pm.vbat`), V.
    pub fn voltage(&self) -> f64 {
        let x = (1.0 - self.charge) * 10.0;
        let i = (x.floor() as usize).min(9);
        let frac = x - i as f64;
        let ocv = OCV_CURVE[i] + (OCV_CURVE[i + 1] - OCV_CURVE[i]) * frac;
        if self.loaded { ocv - LOAD_SAG_V } else { ocv }
    }

    /// `pm.state`.
    pub fn state(&self) -> PowerState {
        if self.charge <= 0.0 {
            PowerState::Shutdown
        } else if self.voltage() < LOW_VOLTAGE_V {
            PowerState::LowPower
        } else {
            PowerState::Battery
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_cell_reads_4_2_volts_at_rest() {
        assert!((Battery::new(BatteryConfig::default()).voltage() - 4.2).abs() < 1e-12);
    }

    #[test]
    fn flying_drains_it_in_the_flight_time_and_sags_the_voltage() {
        let mut battery = Battery::new(BatteryConfig::default());
        battery.drain(210.0, true);
        assert!((battery.charge() - 0.5).abs() < 1e-9);
        assert!((battery.voltage() - (3.82 - LOAD_SAG_V)).abs() < 1e-9);
        assert_eq!(battery.state(), PowerState::Battery);
        battery.drain(200.0, true);
        assert_eq!(battery.state(), PowerState::LowPower);
        battery.drain(20.0, true);
        assert_eq!(battery.state(), PowerState::Shutdown);
    }

    #[test]
    fn idling_drains_slowly() {
        let mut battery = Battery::new(BatteryConfig::default());
        battery.drain(60.0, false);
        assert!(battery.charge() > 0.99);
    }
}
