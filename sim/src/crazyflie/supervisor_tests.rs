//! The supervisor's transitions and its bitfield, against `supervisor_state_machine.c` and
//! `updateLogData`.

use super::*;
use crate::crazyflie::release::FirmwareRelease;

use FirmwareSupervisorState::*;

const NEW: SupervisorRules =
    SupervisorRules { landing_timeout: true, disarm_resets: true, preflight_timeout: true };
const OLD: SupervisorRules =
    SupervisorRules { landing_timeout: false, disarm_resets: false, preflight_timeout: false };

fn idle() -> Inputs {
    Inputs { thrust_over_idle: false, tumbled: false, setpoint_age_s: 0.0 }
}

fn thrust() -> Inputs {
    Inputs { thrust_over_idle: true, ..idle() }
}

/// A supervisor booted and settled, then updated every 40 ms from `from_s` to `to_s`.
fn run(sup: &mut FirmwareSupervisor, from_s: f64, to_s: f64, inputs: Inputs) {
    let steps = ((to_s - from_s) / UPDATE_PERIOD_S).round() as u32;
    for k in 0..=steps {
        sup.update(from_s + f64::from(k) * UPDATE_PERIOD_S, inputs);
    }
}

fn booted(arming: Arming) -> FirmwareSupervisor {
    let mut sup = FirmwareSupervisor::new(NEW, arming);
    sup.settle_at_boot(idle());
    sup
}

#[test]
fn an_auto_armed_idle_crazyflie_2_1_reads_0x000e_and_0x001e_flying() {
    let mut sup = booted(Arming::Auto);
    assert_eq!(sup.state(), ReadyToFly);
    assert_eq!(sup.info(0), 0x000E, "armed, auto-arming, can fly; can-be-armed is clear");
    run(&mut sup, 0.04, 0.2, thrust());
    assert_eq!((sup.state(), sup.info(0)), (Flying, 0x001E));
}

#[test]
fn an_arming_required_build_waits_in_pre_flight_checks_passed_reading_0x0001() {
    let mut sup = booted(Arming::Required);
    assert_eq!((sup.state(), sup.info(0)), (PreFlChecksPassed, 0x0001), "can be armed, nothing else");
    run(&mut sup, 0.04, 1.0, idle());
    assert_eq!(sup.state(), PreFlChecksPassed, "waits for an arming request");
    assert!(sup.request_arming(true));
    run(&mut sup, 1.04, 1.1, idle());
    assert_eq!((sup.state(), sup.info(0)), (ReadyToFly, 0x000A));
}

#[test]
fn arming_is_refused_outside_pre_flight_checks_passed() {
    let mut sup = FirmwareSupervisor::new(NEW, Arming::Required);
    sup.settle_at_boot(Inputs { tumbled: true, ..idle() });
    assert_eq!(sup.state(), PreFlChecksNotPassed);
    assert!(!sup.request_arming(true));
    assert_eq!(sup.info(0), 0x0020, "tumbled only");
    assert!(sup.request_arming(false), "asking for the state it has succeeds");
}

#[test]
fn a_tumbled_auto_arming_drone_reads_0x0024_and_recovers_when_righted() {
    let mut sup = FirmwareSupervisor::new(NEW, Arming::Auto);
    sup.settle_at_boot(Inputs { tumbled: true, ..idle() });
    assert_eq!((sup.state(), sup.info(0)), (PreFlChecksNotPassed, 0x0024));
    run(&mut sup, 0.04, 0.2, idle());
    assert_eq!((sup.state(), sup.info(0)), (ReadyToFly, 0x000E));
}

#[test]
fn the_flying_bit_outlasts_the_thrust_by_the_2_s_hysteresis_then_landed_resets_after_3_s() {
    let mut sup = booted(Arming::Auto);
    run(&mut sup, 0.04, 5.0, thrust());
    run(&mut sup, 5.04, 6.96, idle());
    assert_eq!(sup.state(), Flying, "2 s after the last thrust above idle");
    run(&mut sup, 7.0, 7.1, idle());
    assert_eq!((sup.state(), sup.info(0)), (Landed, 0x000E), "landed: armed, can fly, not flying");
    run(&mut sup, 7.12, 9.96, idle());
    assert_eq!(sup.state(), Landed, "the landing timeout is 3 s");
    run(&mut sup, 10.04, 10.4, idle());
    assert_eq!((sup.state(), sup.info(0)), (ReadyToFly, 0x000E), "reset, checks, auto-armed again");
}

#[test]
fn before_2024_10_landed_resets_at_once_and_an_arming_required_drone_is_disarmed() {
    let mut sup = FirmwareSupervisor::new(OLD, Arming::Required);
    sup.settle_at_boot(idle());
    sup.request_arming(true);
    run(&mut sup, 0.04, 1.0, thrust());
    run(&mut sup, 1.04, 3.2, idle());
    assert_eq!((sup.state(), sup.is_armed()), (PreFlChecksPassed, false));
}

#[test]
fn a_disarm_in_flight_resets_from_2025_02_and_locks_before() {
    for (rules, after) in [(NEW, PreFlChecksPassed), (OLD, Locked)] {
        let mut sup = FirmwareSupervisor::new(rules, Arming::Required);
        sup.settle_at_boot(idle());
        sup.request_arming(true);
        run(&mut sup, 0.04, 1.0, thrust());
        assert_eq!(sup.state(), Flying);
        assert!(sup.request_arming(false), "a disarm is always accepted");
        run(&mut sup, 1.04, 1.3, thrust());
        assert_eq!(sup.state(), after, "{rules:?}");
        assert!(!sup.motors_allowed());
    }
}

#[test]
fn the_commander_watchdog_levels_out_then_locks_in_flight_only() {
    let mut sup = booted(Arming::Auto);
    let aged = |age| Inputs { setpoint_age_s: age, ..thrust() };
    run(&mut sup, 0.04, 1.0, aged(0.0));
    run(&mut sup, 1.04, 1.2, aged(0.6));
    assert_eq!((sup.state(), sup.info(0)), (WarningLevelOut, 0x001E));
    run(&mut sup, 1.24, 1.3, aged(0.1));
    assert_eq!(sup.state(), Flying, "a fresh setpoint ends the level-out");
    run(&mut sup, 1.34, 1.5, aged(0.6));
    run(&mut sup, 1.54, 1.6, aged(2.1));
    assert_eq!((sup.state(), sup.info(0)), (Locked, 0x0044), "locked, auto-arming; disarmed");
    assert_eq!(sup.free_fall_cause(), Some(FreeFallCause::SetpointTimeout));
    // On the ground an old setpoint is harmless.
    let mut ground = booted(Arming::Auto);
    run(&mut ground, 0.04, 10.0, Inputs { setpoint_age_s: 5.0, ..idle() });
    assert_eq!(ground.state(), ReadyToFly);
}

#[test]
fn every_emergency_stop_locks_from_every_state_that_can_fly() {
    let stops: [fn(&mut FirmwareSupervisor, f64); 3] =
        [|s, _| s.emergency_stop(), |s, _| s.set_stop_param(true), |s, t| s.keepalive(t - 1.0)];
    for (i, stop) in stops.iter().enumerate() {
        for flying in [false, true] {
            let mut sup = booted(Arming::Auto);
            run(&mut sup, 0.04, 1.0, if flying { thrust() } else { idle() });
            stop(&mut sup, 1.0);
            run(&mut sup, 1.04, 1.2, thrust());
            assert_eq!((sup.state(), sup.info(0) & 0x0040), (Locked, 0x0040), "stop {i}, flying {flying}");
            run(&mut sup, 1.24, 30.0, idle());
            assert_eq!(sup.state(), Locked, "only a reboot clears it");
        }
    }
}

#[test]
fn the_estop_watchdog_runs_only_after_a_first_keepalive() {
    let mut sup = booted(Arming::Auto);
    run(&mut sup, 0.04, 5.0, thrust());
    assert_eq!(sup.state(), Flying, "no keepalive, no watchdog");
    sup.keepalive(5.0);
    run(&mut sup, 5.04, 5.96, thrust());
    assert_eq!(sup.state(), Flying);
    run(&mut sup, 6.0, 6.1, thrust());
    assert_eq!(sup.state(), Locked);
    assert_eq!(sup.free_fall_cause(), Some(FreeFallCause::EmergencyStopWatchdog));
}

#[test]
fn a_crash_in_flight_needs_a_recovery_request() {
    let mut sup = booted(Arming::Auto);
    run(&mut sup, 0.04, 1.0, thrust());
    run(&mut sup, 1.04, 1.1, Inputs { tumbled: true, ..thrust() });
    assert_eq!((sup.state(), sup.info(0)), (Crashed, 0x00A4), "crashed and tumbled, disarmed");
    assert!(!sup.request_crash_recovery(true), "not while still tumbled");
    run(&mut sup, 1.14, 4.0, idle());
    assert_eq!((sup.state(), sup.info(0)), (Crashed, 0x0084));
    assert!(sup.request_crash_recovery(false));
    run(&mut sup, 4.04, 4.3, idle());
    assert_eq!((sup.state(), sup.info(0)), (ReadyToFly, 0x000E));
}

#[test]
fn the_pre_flight_timeout_disarms_an_arming_required_drone_after_30_s() {
    let mut sup = booted(Arming::Required);
    sup.request_arming(true);
    run(&mut sup, 0.04, 30.0, idle());
    assert_eq!(sup.state(), ReadyToFly);
    run(&mut sup, 30.04, 30.2, idle());
    assert_eq!((sup.state(), sup.is_armed()), (PreFlChecksPassed, false));
    // An auto-arming build re-arms at once: one update in PreFlChecksPassed.
    let mut auto = booted(Arming::Auto);
    run(&mut auto, 0.04, 30.2, idle());
    assert_eq!(auto.state(), ReadyToFly);
}

#[test]
fn the_high_level_bits_pass_through_on_releases_with_them() {
    let sup = booted(Arming::Auto);
    assert_eq!(sup.info(0x0300), 0x030E);
    assert!(!FirmwareRelease::R2025_02.has_high_level_info());
    assert!(FirmwareRelease::R2025_09.has_high_level_info());
}

#[test]
fn locked_and_crashed_at_boot_read_as_the_firmware_would() {
    let mut locked = booted(Arming::Auto);
    locked.force(Locked);
    assert_eq!(locked.info(0), 0x0044);
    let mut crashed = booted(Arming::Auto);
    crashed.force(Crashed);
    assert_eq!(crashed.info(0), 0x0084);
}
