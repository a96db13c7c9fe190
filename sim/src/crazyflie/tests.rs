//! The firmware behaviours of the simulated Crazyflie, in virtual time.

use super::*;

fn ms(t: u64) -> Duration {
    Duration::from_millis(t)
}

fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
    Vector3::new(x, y, z)
}

fn armed_drone() -> SimCrazyflie {
    let mut cf =
        SimCrazyflie::new(CrazyflieConfig { requires_arming: true, ..Default::default() }, v(0.0, 0.0, 0.0));
    assert_eq!(cf.state(), FlightState::Idle);
    assert!(cf.handle(ms(0), FirmwareCommand::Arm(true)));
    assert_eq!(cf.state(), FlightState::Armed);
    // The supervisor moves to ReadyToFly at its next update (25 Hz).
    cf.advance(ms(100));
    assert_eq!(cf.supervisor_state(), FirmwareSupervisorState::ReadyToFly);
    cf
}

/// Takes off to 1 m over 2 s and returns at t = 3 s, hovering.
fn hovering_drone() -> SimCrazyflie {
    let mut cf = armed_drone();
    assert!(cf.handle(ms(100), FirmwareCommand::Takeoff { height: 1.0, yaw: None, duration_s: 2.0 }));
    assert_eq!(cf.state(), FlightState::TakingOff);
    cf.advance(ms(3000));
    assert_eq!(cf.state(), FlightState::Flying);
    cf
}

fn close(a: Vector3<f64>, b: Vector3<f64>, tolerance: f64) -> bool {
    (a - b).norm() < tolerance
}

#[test]
fn a_disarmed_drone_ignores_flight_commands() {
    let mut cf =
        SimCrazyflie::new(CrazyflieConfig { requires_arming: true, ..Default::default() }, v(0.0, 0.0, 0.0));
    assert!(!cf.handle(ms(0), FirmwareCommand::Takeoff { height: 1.0, yaw: None, duration_s: 2.0 }));
    assert!(!cf.handle(ms(0), FirmwareCommand::Position { position: v(0.0, 0.0, 1.0), yaw: 0.0 }));
    cf.advance(ms(2000));
    assert_eq!(cf.position(), v(0.0, 0.0, 0.0));
    assert_eq!(cf.supervisor_bits() & 0b10, 0, "not armed");
}

#[test]
fn a_stock_crazyflie_2_1_boots_armed() {
    let cf = SimCrazyflie::new(CrazyflieConfig::default(), v(1.0, 2.0, 0.0));
    assert_eq!(cf.state(), FlightState::Armed);
    assert_eq!(cf.supervisor_state(), FirmwareSupervisorState::ReadyToFly);
    assert_eq!(cf.supervisor_bits(), 0x000E, "armed, auto-arming, can fly; not 'can be armed'");
}

#[test]
fn takeoff_rises_to_the_height_and_hovers() {
    let cf = hovering_drone();
    assert!(close(cf.position(), v(0.0, 0.0, 1.0), 0.01), "{:?}", cf.position());
    assert_ne!(cf.supervisor_bits() & (1 << 4), 0, "flying");
    assert_ne!(cf.supervisor_bits() & (1 << 9), 0, "trajectory finished");
}

#[test]
fn go_to_reaches_its_target_and_lands() {
    let mut cf = hovering_drone();
    assert!(cf.handle(
        ms(3000),
        FirmwareCommand::GoTo {
            position: v(1.0, -0.5, 1.2),
            yaw: 0.0,
            duration_s: 3.0,
            relative: false,
            linear: false
        }
    ));
    cf.advance(ms(7000));
    assert!(close(cf.position(), v(1.0, -0.5, 1.2), 0.02), "{:?}", cf.position());
    assert!(cf.handle(ms(7000), FirmwareCommand::Land { height: 0.0, yaw: None, duration_s: 2.0 }));
    assert_eq!(cf.state(), FlightState::Landing);
    cf.advance(ms(9500));
    assert_eq!(cf.state(), FlightState::Armed);
    assert!(close(cf.position(), v(1.0, -0.5, 0.0), 0.05), "{:?}", cf.position());
}

#[test]
fn streamed_setpoints_disable_the_high_level_commander_until_notify_stop() {
    let mut cf = hovering_drone();
    let mut t = 3000;
    // 10 Hz along x to 1.45 m, then the final setpoint for another second to settle.
    for i in 0..40 {
        let x = 0.05 * f64::from(i.min(29));
        assert!(cf.handle(ms(t), FirmwareCommand::Position { position: v(x, 0.0, 1.0), yaw: 0.0 }));
        t += 100;
    }
    assert_ne!(cf.supervisor_bits() & (1 << 10), 0, "high level disabled");
    // The planner takes the landing, but the stream outranks it: nothing lands until
    // notify-setpoint-stop relaxes the priority.
    assert!(cf.handle(ms(t), FirmwareCommand::Land { height: 0.0, yaw: None, duration_s: 2.0 }));
    cf.advance(ms(t + 300));
    assert!(cf.position().z > 0.99, "still on the streamed setpoint: {:?}", cf.position());
    t += 300;
    assert!(cf.handle(ms(t), FirmwareCommand::NotifySetpointsStop));
    assert_eq!(cf.state(), FlightState::Landing, "the landing takes over");
    let again = FirmwareCommand::Land { height: 0.0, yaw: None, duration_s: 2.0 };
    assert_eq!(cf.high_level_command(ms(t), again), 1, "plan_land refuses while landing");
    cf.advance(ms(t + 3000));
    assert_eq!(cf.state(), FlightState::Armed);
    assert!(close(cf.position(), v(1.45, 0.0, 0.0), 0.03), "{:?}", cf.position());
}

#[test]
fn after_500_ms_without_a_setpoint_it_levels_out_and_holds_height() {
    let mut cf = hovering_drone();
    cf.handle(ms(3000), FirmwareCommand::Velocity { velocity: v(0.5, 0.0, 0.0), yaw_rate: 0.0 });
    cf.advance(ms(3500));
    assert!(!cf.is_leveling_out(), "exactly 500 ms is still fresh");
    let z = cf.position().z;
    // The supervisor sees the age at its next update (25 Hz).
    cf.advance(ms(3550));
    assert!(cf.is_leveling_out());
    let speed = cf.velocity().x;
    cf.advance(ms(4500));
    assert_eq!(cf.state(), FlightState::Flying);
    assert!((cf.position().z - z).abs() < 0.01, "height held");
    assert!(cf.velocity().x < speed, "no tilt: the drone coasts and slows");
    // A fresh setpoint takes over again.
    cf.handle(ms(4500), FirmwareCommand::Position { position: v(1.0, 0.0, 1.0), yaw: 0.0 });
    cf.advance(ms(4550));
    assert!(!cf.is_leveling_out());
}

#[test]
fn after_2_s_without_a_setpoint_the_motors_cut_and_it_locks_until_reboot() {
    let mut cf = hovering_drone();
    cf.handle(ms(3000), FirmwareCommand::Position { position: v(0.0, 0.0, 1.0), yaw: 0.0 });
    cf.advance(ms(4990));
    assert_eq!(cf.state(), FlightState::Flying);
    cf.advance(ms(5100));
    assert_eq!(cf.state(), FlightState::Locked);
    assert_eq!(cf.lock_reason(), Some(LockReason::SetpointTimeout));
    cf.advance(ms(6000));
    assert_eq!(cf.position().z, 0.0, "fell");
    cf.handle(ms(6000), FirmwareCommand::NotifySetpointsStop);
    cf.advance(ms(6100));
    assert_eq!(cf.state(), FlightState::Locked, "notify-stop does not unlock");
    assert!(!cf.handle(ms(6000), FirmwareCommand::Takeoff { height: 1.0, yaw: None, duration_s: 2.0 }));
    assert_ne!(cf.supervisor_bits() & (1 << 6), 0, "locked bit");
    cf.reboot(ms(7000));
    assert_eq!(cf.state(), FlightState::Idle);
    assert!(cf.handle(ms(7000), FirmwareCommand::Arm(true)));
}

#[test]
fn notify_stop_alone_leaves_the_watchdog_running() {
    let mut cf = hovering_drone();
    cf.handle(ms(3000), FirmwareCommand::Position { position: v(0.0, 0.0, 1.0), yaw: 0.0 });
    cf.handle(ms(3000), FirmwareCommand::NotifySetpointsStop);
    cf.advance(ms(5100));
    assert_eq!(cf.state(), FlightState::Locked);
}

#[test]
fn a_high_level_flight_never_trips_the_watchdog() {
    let mut cf = hovering_drone();
    cf.advance(ms(20_000));
    assert_eq!(cf.state(), FlightState::Flying);
}

#[test]
fn a_stop_setpoint_on_the_ground_does_not_lock() {
    let mut cf = armed_drone();
    cf.handle(ms(0), FirmwareCommand::StopSetpoint);
    cf.advance(ms(5000));
    assert_eq!(cf.state(), FlightState::Armed);
}

#[test]
fn emergency_stop_drops_and_locks() {
    let mut cf = hovering_drone();
    cf.handle(ms(3000), FirmwareCommand::EmergencyStop);
    cf.advance(ms(4000));
    assert_eq!(cf.state(), FlightState::Locked);
    assert_eq!(cf.lock_reason(), Some(LockReason::EmergencyStop));
    assert_eq!(cf.position().z, 0.0);
}

#[test]
fn the_emergency_stop_watchdog_trips_after_a_missed_keepalive() {
    let mut cf = hovering_drone();
    for t in [3000, 3900, 4800] {
        cf.handle(ms(t), FirmwareCommand::EmergencyStopKeepalive);
    }
    cf.advance(ms(5700));
    assert_eq!(cf.state(), FlightState::Flying);
    cf.advance(ms(5900));
    assert_eq!(cf.lock_reason(), Some(LockReason::EmergencyStopWatchdog));
}

#[test]
fn external_poses_move_the_estimate_and_so_the_drone() {
    let mut cf = hovering_drone();
    // Mocap says the drone is 0.1 m further in x than the truth: the estimate follows and
    // the controller brings the estimate (not the truth) back to the plan's end point.
    for i in 0..50 {
        let t = 3000 + 10 * i;
        cf.advance(ms(t));
        cf.handle(ms(t), FirmwareCommand::ExternalPosition(cf.position() + v(0.1, 0.0, 0.0)));
    }
    cf.advance(ms(6000));
    assert!(close(cf.estimate(), v(0.0, 0.0, 1.0), 0.01), "{:?}", cf.estimate());
    assert!(close(cf.position(), v(-0.1, 0.0, 1.0), 0.01), "{:?}", cf.position());
}

#[test]
fn flying_drains_the_battery_faster_than_idling() {
    let mut idle = armed_drone();
    let mut flying = hovering_drone();
    idle.advance(ms(60_000));
    flying.advance(ms(60_000));
    assert!(flying.battery_voltage() < idle.battery_voltage() - 0.2);
    assert_eq!(flying.power_state(), PowerState::Battery);
}

#[test]
fn the_same_inputs_give_the_same_flight() {
    let run = || {
        let mut cf = hovering_drone();
        for i in 0..20u32 {
            let t = 3000 + 100 * u64::from(i);
            cf.handle(
                ms(t),
                FirmwareCommand::Position { position: v(0.1 * f64::from(i), 0.0, 1.0), yaw: 0.3 },
            );
        }
        cf.advance(ms(6000));
        (cf.position(), cf.velocity(), cf.yaw())
    };
    assert_eq!(run(), run());
}

#[test]
fn non_finite_commands_are_refused_and_change_nothing() {
    let mut cf = hovering_drone();
    let before = (cf.position(), cf.estimate(), cf.state(), cf.supervisor_bits());
    let nan = f64::NAN;
    for command in [
        FirmwareCommand::ExternalPosition(v(nan, 0.0, 0.0)),
        FirmwareCommand::Position { position: v(0.0, f64::INFINITY, 1.0), yaw: 0.0 },
        FirmwareCommand::Velocity { velocity: v(0.0, 0.0, 0.0), yaw_rate: nan },
        FirmwareCommand::Hover { velocity_body: [0.0, 0.0], yaw_rate: 0.0, height: nan },
        FirmwareCommand::Land { height: 0.0, yaw: Some(nan), duration_s: 1.0 },
        FirmwareCommand::GoTo {
            position: v(0.0, 0.0, 1.0),
            yaw: 0.0,
            duration_s: nan,
            relative: false,
            linear: false,
        },
    ] {
        assert!(!command.is_finite());
        assert!(!cf.handle(ms(3000), command), "{command:?}");
    }
    assert_eq!((cf.position(), cf.estimate(), cf.state(), cf.supervisor_bits()), before);
    cf.advance(ms(6000));
    assert!(close(cf.position(), v(0.0, 0.0, 1.0), 0.01), "{:?}", cf.position());
    assert!(FirmwareCommand::Takeoff { height: 1.0, yaw: None, duration_s: 2.0 }.is_finite());
}

#[test]
fn relative_go_tos_that_overflow_f64_are_refused() {
    let mut cf = hovering_drone();
    let far = FirmwareCommand::GoTo {
        position: v(1e308, 0.0, 0.0),
        yaw: 0.0,
        duration_s: 0.0,
        relative: true,
        linear: true,
    };
    assert!(cf.handle(ms(3000), far));
    assert!(!cf.handle(ms(3002), far), "1e308 + 1e308 is infinite");
    cf.advance(ms(4000));
    assert!(cf.position().iter().all(|c| c.is_finite()));
}

#[test]
fn onboard_positioning_settles_the_filter_without_external_poses() {
    let at = v(1.5, -2.0, 0.0);
    let config = CrazyflieConfig { onboard_positioning: true, ..Default::default() };
    let mut cf = SimCrazyflie::new(config, at);
    cf.reset_estimator(ms(0));
    assert!(close(cf.estimate(), v(0.0, 0.0, 0.0), 1e-9), "the reset puts the estimate on the origin");
    cf.advance(ms(500));
    assert!(close(cf.estimate(), at, 1e-3), "{:?}", cf.estimate());
    assert!(cf.position_variance_m2().iter().all(|p| *p < 1e-4), "{:?}", cf.position_variance_m2());
    // Without the deck the same reset never settles: no pose reaches the filter.
    let mut cf = SimCrazyflie::new(CrazyflieConfig::default(), at);
    cf.reset_estimator(ms(0));
    cf.advance(ms(500));
    assert!(close(cf.estimate(), v(0.0, 0.0, 0.0), 1e-9));
    assert!(cf.position_variance_m2().iter().all(|p| *p > 1e-3), "{:?}", cf.position_variance_m2());
    // A deck whose fixes never reach the filter is the NoPoses fault too.
    let config = CrazyflieConfig {
        onboard_positioning: true,
        estimator: EstimatorFault::NoPoses,
        ..Default::default()
    };
    let mut cf = SimCrazyflie::new(config, at);
    cf.reset_estimator(ms(0));
    cf.advance(ms(500));
    assert!(cf.position_variance_m2().iter().all(|p| *p > 1e-3));
}

/// An auto-arming drone at 2026.08 through take-off, go-to and landing: `supervisor.info`
/// step by step as `updateLogData` computes it.
#[test]
fn supervisor_info_through_a_high_level_flight() {
    let mut cf = SimCrazyflie::new(CrazyflieConfig::default(), v(0.0, 0.0, 0.0));
    assert_eq!(cf.supervisor_bits(), 0x000E);
    assert!(cf.handle(ms(0), FirmwareCommand::Takeoff { height: 0.5, yaw: None, duration_s: 1.0 }));
    cf.advance(ms(500));
    assert_eq!(cf.supervisor_bits(), 0x011E, "flying, high-level active");
    cf.advance(ms(1500));
    assert_eq!(cf.supervisor_bits(), 0x031E, "hovering: trajectory finished");
    cf.handle(
        ms(1500),
        FirmwareCommand::GoTo {
            position: v(0.5, 0.0, 0.5),
            yaw: 0.0,
            duration_s: 1.0,
            relative: false,
            linear: false,
        },
    );
    cf.advance(ms(2000));
    assert_eq!(cf.supervisor_bits(), 0x011E);
    cf.handle(ms(3000), FirmwareCommand::Land { height: 0.0, yaw: None, duration_s: 1.0 });
    cf.advance(ms(3500));
    assert_eq!(cf.supervisor_bits(), 0x011E, "landing counts as active");
    cf.advance(ms(4100));
    // Down: the planner idles and stops the motors; the flying bit lasts 2 s more.
    assert!(cf.position().z < 0.01, "{:?}", cf.position());
    assert_eq!((cf.state(), cf.planner_state()), (FlightState::Armed, high_level::PlannerState::Idle));
    assert_eq!(cf.supervisor_bits(), 0x021E);
    cf.advance(ms(5900));
    assert_eq!(cf.supervisor_bits() & 0x0010, 0x0010, "is-flying hysteresis: 2 s after the thrust");
    cf.advance(ms(6200));
    assert_eq!((cf.supervisor_state(), cf.supervisor_bits()), (FirmwareSupervisorState::Landed, 0x020E));
    cf.advance(ms(9500));
    assert_eq!((cf.supervisor_state(), cf.supervisor_bits()), (FirmwareSupervisorState::ReadyToFly, 0x020E));
    // And it takes off again from there.
    assert!(cf.handle(ms(9500), FirmwareCommand::Takeoff { height: 0.5, yaw: None, duration_s: 1.0 }));
}

#[test]
fn releases_before_2025_09_have_no_high_level_bits() {
    let config = CrazyflieConfig { release: FirmwareRelease::R2025_02, ..Default::default() };
    let mut cf = SimCrazyflie::new(config, v(0.0, 0.0, 0.0));
    cf.handle(ms(0), FirmwareCommand::Takeoff { height: 0.5, yaw: None, duration_s: 1.0 });
    cf.advance(ms(2000));
    assert_eq!(cf.supervisor_bits(), 0x001E);
}

#[test]
fn an_arming_required_build_flies_once_armed() {
    let config = CrazyflieConfig::with_firmware("2026.08-brushless".parse().unwrap());
    let mut cf = SimCrazyflie::new(config, v(0.0, 0.0, 0.0));
    assert_eq!(cf.supervisor_bits(), 0x0001, "can be armed, nothing else");
    assert_eq!(
        cf.high_level_command(ms(0), FirmwareCommand::Takeoff { height: 0.5, yaw: None, duration_s: 1.0 }),
        16
    );
    assert!(cf.handle(ms(0), FirmwareCommand::Arm(true)));
    cf.advance(ms(100));
    assert_eq!(cf.supervisor_bits(), 0x000A);
    assert!(cf.handle(ms(100), FirmwareCommand::Takeoff { height: 0.5, yaw: None, duration_s: 1.0 }));
    cf.advance(ms(2000));
    assert!((cf.position().z - 0.5).abs() < 0.01);
}

#[test]
fn a_disarm_in_flight_stops_the_motors_where_the_drone_is() {
    for (release, after) in [
        (FirmwareRelease::R2026_08, FirmwareSupervisorState::PreFlChecksPassed),
        (FirmwareRelease::R2024_10, FirmwareSupervisorState::Locked),
    ] {
        let config = CrazyflieConfig { release, requires_arming: true, ..Default::default() };
        let mut cf = SimCrazyflie::new(config, v(0.0, 0.0, 0.0));
        cf.handle(ms(0), FirmwareCommand::Arm(true));
        cf.advance(ms(100));
        cf.handle(ms(100), FirmwareCommand::Takeoff { height: 1.0, yaw: None, duration_s: 1.0 });
        cf.advance(ms(2000));
        assert!(cf.handle(ms(2000), FirmwareCommand::Arm(false)), "a disarm is always taken");
        cf.advance(ms(3000));
        assert_eq!((cf.supervisor_state(), cf.position().z), (after, 0.0), "{release}: fell");
    }
}

#[test]
fn a_drone_that_ignores_its_emergency_stop_keeps_flying() {
    let deaf =
        CrazyflieConfig { supervisor: Some(SupervisorFault::IgnoresEmergencyStop), ..Default::default() };
    let packets = CrazyflieConfig {
        supervisor: Some(SupervisorFault::IgnoresEmergencyStopPackets),
        ..Default::default()
    };
    for config in [deaf, packets] {
        let mut cf = SimCrazyflie::new(config, v(0.0, 0.0, 0.0));
        cf.handle(ms(0), FirmwareCommand::Takeoff { height: 0.5, yaw: None, duration_s: 1.0 });
        cf.advance(ms(1500));
        cf.handle(ms(1500), FirmwareCommand::EmergencyStop);
        cf.advance(ms(2500));
        assert_eq!(cf.state(), FlightState::Flying, "{config:?}");
        assert_eq!(cf.supervisor_bits() & 0x0040, 0);
        cf.handle(ms(2500), FirmwareCommand::StopParam(true));
        cf.advance(ms(3000));
        let stopped = cf.state() == FlightState::Locked;
        assert_eq!(stopped, config == packets, "the param stops only the packet-deaf one");
    }
}

#[test]
fn a_crashed_drone_flies_again_after_a_recovery_request() {
    let config = CrazyflieConfig { supervisor: Some(SupervisorFault::Crashed), ..Default::default() };
    let mut cf = SimCrazyflie::new(config, v(0.0, 0.0, 0.0));
    assert_eq!((cf.state(), cf.supervisor_bits()), (FlightState::Crashed, 0x0084));
    assert!(!cf.handle(ms(0), FirmwareCommand::Takeoff { height: 0.5, yaw: None, duration_s: 1.0 }));
    assert!(cf.handle(ms(0), FirmwareCommand::RecoverCrash));
    cf.advance(ms(200));
    assert_eq!(cf.supervisor_bits(), 0x000E);
    assert!(cf.handle(ms(200), FirmwareCommand::Takeoff { height: 0.5, yaw: None, duration_s: 1.0 }));
}

#[test]
fn a_stop_setpoint_in_flight_ends_locked_unless_setpoints_go_on() {
    // cflib's "send zero setpoints until landed" (crazyflie-lib-python PR #529): a single
    // stop setpoint in flight lets the setpoint age while the supervisor still counts the
    // drone as flying, and the watchdog locks it.
    let mut cf = hovering_drone();
    cf.handle(ms(3000), FirmwareCommand::Position { position: v(0.0, 0.0, 1.0), yaw: 0.0 });
    cf.handle(ms(3100), FirmwareCommand::StopSetpoint);
    cf.advance(ms(6000));
    assert_eq!(cf.state(), FlightState::Locked);
    let mut cf = hovering_drone();
    cf.handle(ms(3000), FirmwareCommand::Position { position: v(0.0, 0.0, 1.0), yaw: 0.0 });
    for t in (3100..6000).step_by(100) {
        cf.handle(ms(t), FirmwareCommand::StopSetpoint);
    }
    cf.advance(ms(6000));
    assert_eq!(cf.supervisor_state(), FirmwareSupervisorState::Landed);
}
