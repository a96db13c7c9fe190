use super::*;
use crate::pose_store::Vec3;
use crate::preflight::DroneStatus;
use std::time::Duration;

fn mission() -> (Mission, crate::Fleet) {
    let fleet = crate::check_str(crate::testkit::BASE, "t.toml").fleet.unwrap();
    (Mission::new(&fleet.drones[0], &fleet.safety, 0.0), fleet)
}

fn pose(t: f64, x: f64, y: f64, z: f64) -> Pose {
    Pose { time: t, position: Vec3::new(x, y, z), orientation: None }
}

fn secs(s: f64) -> Duration {
    Duration::from_secs_f64(s)
}

fn drain(m: &mut Mission) -> Vec<MissionCommand> {
    std::iter::from_fn(|| m.poll_command()).collect()
}

fn healthy(at: Vec3) -> DroneStatus {
    DroneStatus {
        battery_v: 4.1,
        estimate: at,
        position_variance_m2: [2e-5; 3],
        supervisor: crate::preflight::SupervisorState::READY,
    }
}

/// On its start, a drone waits in `Checking` for the gates; one whose filter never settles
/// is refused at `connect_timeout_s` with the variance, one that fails a gate at once.
#[test]
fn the_gates_hold_a_drone_on_its_start_until_they_pass_or_refuse() {
    let start = pose(1.0, -1.0, -1.0, 0.03);
    let (mut m, fleet) = mission();
    drain(&mut m);
    m.handle_input(0.5, MissionInput::Connected);
    m.handle_input(1.0, MissionInput::Configured);
    drain(&mut m);
    let unsettled = DroneStatus { position_variance_m2: [0.5; 3], ..healthy(start.position) };
    let mut t = 1.0;
    while m.phase() != Phase::Refused(Refusal::EstimatorUnsettled(0.5)) {
        m.handle_status(t, &unsettled);
        m.handle_pose(t, Some(&Pose { time: t, ..start }), Freshness::Fresh);
        m.handle_timeout(t, Freshness::Fresh, Some(0.03));
        let sent = drain(&mut m);
        assert!(sent.is_empty(), "never armed: {sent:?} at {t}, {:?}", m.phase());
        assert!(t < 1.1 + fleet.safety.connect_timeout_s, "{:?} at {t}", m.phase());
        t += 0.1;
    }
    assert!(t > fleet.safety.connect_timeout_s, "it waited for the filter until the timeout");
    // Samples from before the estimator reset do not count.
    let (mut m, _) = mission();
    drain(&mut m);
    m.handle_input(0.5, MissionInput::Connected);
    for k in 0..20 {
        m.handle_status(0.5 + 0.05 * f64::from(k), &healthy(start.position));
    }
    m.handle_input(1.5, MissionInput::Configured);
    assert_eq!(drain(&mut m), [MissionCommand::Configure]);
    m.handle_pose(1.6, Some(&pose(1.6, -1.0, -1.0, 0.03)), Freshness::Fresh);
    assert_eq!(m.phase(), Phase::Checking);
    // A tumbled drone is refused at once, with the reason.
    let tumbled =
        crate::preflight::SupervisorState { tumbled: true, ..crate::preflight::SupervisorState::READY };
    m.handle_status(1.7, &DroneStatus { supervisor: tumbled, ..healthy(start.position) });
    m.handle_pose(1.7, Some(&pose(1.7, -1.0, -1.0, 0.03)), Freshness::Fresh);
    assert_eq!(
        m.phase().to_string(),
        "refused: supervisor: tumbled (supervisor.info 0x0020; put it upright)"
    );
    assert!(drain(&mut m).is_empty());
}

/// cf1 starts at (-1, -1) and takes off to 1 m.
fn to_ready(m: &mut Mission) {
    assert_eq!(drain(m), [MissionCommand::Connect]);
    m.handle_input(0.05, MissionInput::Connected);
    assert_eq!(drain(m), [MissionCommand::Configure]);
    m.handle_input(0.1, MissionInput::Configured);
    assert_eq!(m.phase(), Phase::AwaitingPose);
    for k in 1..=11 {
        m.handle_status(0.1 * f64::from(k), &healthy(Vec3::new(-1.04, -0.98, 0.03)));
    }
    m.handle_pose(1.1, Some(&pose(1.1, -1.05, -0.97, 0.03)), Freshness::Fresh);
    // Auto-armed (the stock Crazyflie 2.1, 0x000E): no arming request.
    assert_eq!(drain(m), []);
    assert!(m.preflight_passed().is_some_and(|p| p.estimate_off < 0.02 && !p.needs_arming));
    assert_eq!(m.phase(), Phase::Ready);
}

/// A sample of a drone in the air, or landing, at `z`.
fn flying(z: f64) -> DroneStatus {
    let supervisor = crate::preflight::SupervisorState {
        flying: true,
        high_level_active: true,
        ..crate::preflight::SupervisorState::READY
    };
    DroneStatus { supervisor, ..healthy(Vec3::new(1.0, 1.0, z)) }
}

/// A drone whose build requires arming (0x0001) is armed, and is ready only once it
/// reports itself armed; after landing it is disarmed, and only once the firmware says
/// it is down.
#[test]
fn an_arming_required_drone_is_armed_by_its_report_and_disarmed_only_when_down() {
    use crate::preflight::SupervisorState;
    let (mut m, f) = mission();
    assert_eq!(drain(&mut m), [MissionCommand::Connect]);
    m.handle_input(0.05, MissionInput::Connected);
    m.handle_input(0.1, MissionInput::Configured);
    drain(&mut m);
    let waiting =
        DroneStatus { supervisor: SupervisorState::AWAITING_ARMING, ..healthy(Vec3::new(-1.0, -1.0, 0.03)) };
    for k in 1..=11 {
        m.handle_status(0.1 * f64::from(k), &waiting);
    }
    m.handle_pose(1.1, Some(&pose(1.1, -1.0, -1.0, 0.03)), Freshness::Fresh);
    assert_eq!(drain(&mut m), [MissionCommand::Arm]);
    // The request's sending is not the drone's word.
    m.handle_input(1.15, MissionInput::Armed);
    assert_eq!(m.phase(), Phase::Arming);
    m.handle_status(1.2, &waiting);
    assert_eq!(m.phase(), Phase::Arming);
    let armed = SupervisorState {
        can_be_armed: false,
        armed: true,
        can_fly: true,
        ..SupervisorState::AWAITING_ARMING
    };
    m.handle_status(1.3, &DroneStatus { supervisor: armed, ..waiting });
    assert_eq!(m.phase(), Phase::Ready);
    m.take_off(2.0);
    m.handle_pose(4.4, Some(&pose(4.4, -1.0, -1.0, 0.95)), Freshness::Fresh);
    m.land(12.0, 1.0);
    drain(&mut m);
    // Low, but the firmware still says flying (its thrust not idle for 2 s yet): no disarm.
    m.handle_pose(15.0, Some(&pose(15.0, 1.0, 1.0, 0.04)), Freshness::Fresh);
    m.handle_status(15.0, &flying(0.04));
    assert_eq!((m.phase(), drain(&mut m)), (Phase::Landing, vec![]));
    let down = DroneStatus { supervisor: armed, ..healthy(Vec3::new(1.0, 1.0, 0.02)) };
    m.handle_status(17.2, &down);
    assert_eq!(drain(&mut m), [MissionCommand::Disarm]);
    // An arming request the drone never takes refuses it at the timeout, naming it.
    let (mut m, _) = mission();
    drain(&mut m);
    m.handle_input(0.05, MissionInput::Connected);
    m.handle_input(0.1, MissionInput::Configured);
    for k in 1..=11 {
        m.handle_status(0.1 * f64::from(k), &waiting);
    }
    m.handle_pose(1.1, Some(&pose(1.1, -1.0, -1.0, 0.03)), Freshness::Fresh);
    m.handle_input(1.15, MissionInput::Armed);
    m.handle_timeout(1.2 + f.safety.connect_timeout_s, Freshness::Fresh, Some(0.03));
    assert_eq!(m.phase(), Phase::Refused(Refusal::Supervisor(crate::preflight::SupervisorRefusal::NotArmed)));
}

#[test]
fn the_whole_mission_in_order() {
    let (mut m, _) = mission();
    to_ready(&mut m);
    m.take_off(2.0);
    assert_eq!(drain(&mut m), [MissionCommand::Takeoff { height: 1.0, duration: secs(2.5) }]);
    m.handle_pose(3.0, Some(&pose(3.0, -1.0, -1.0, 0.5)), Freshness::Fresh);
    assert_eq!(m.phase(), Phase::TakingOff);
    m.handle_pose(4.4, Some(&pose(4.4, -1.0, -1.0, 0.95)), Freshness::Fresh);
    assert!(m.streams_setpoints());
    m.arrived(10.0);
    assert_eq!(m.phase(), Phase::Holding);
    m.land(12.0, 1.0);
    assert_eq!(drain(&mut m), [MissionCommand::Land { duration: secs(1.0 / LAND_SPEED) }]);
    m.handle_pose(14.0, Some(&pose(14.0, 1.0, 1.0, 0.4)), Freshness::Fresh);
    assert_eq!(m.phase(), Phase::Landing);
    // Below 0.1 m is not down while the firmware says flying.
    m.handle_pose(15.0, Some(&pose(15.0, 1.0, 1.0, 0.04)), Freshness::Fresh);
    m.handle_status(15.0, &flying(0.04));
    assert_eq!(m.phase(), Phase::Landing);
    // Down by its word: auto-armed, so it is not disarmed (it re-arms itself anyway).
    m.handle_status(17.3, &healthy(Vec3::new(1.0, 1.0, 0.02)));
    assert_eq!(drain(&mut m), []);
    assert_eq!(m.phase(), Phase::Done);
    assert!(m.finished() && !m.airborne());
}

#[test]
fn takeoff_is_refused_off_the_start_or_untracked() {
    let (mut m, _) = mission();
    m.handle_input(0.5, MissionInput::Connected);
    m.handle_input(1.0, MissionInput::Configured);
    // A stale pose decides nothing; a fresh one 0.3 m off the start refuses.
    m.handle_pose(1.1, Some(&pose(0.9, -1.3, -1.0, 0.03)), Freshness::Stale);
    assert_eq!(m.phase(), Phase::AwaitingPose);
    m.handle_pose(1.2, Some(&pose(1.2, -1.3, -1.0, 0.03)), Freshness::Fresh);
    assert!(matches!(m.phase(), Phase::Refused(Refusal::NotAtStart(d)) if (d - 0.3).abs() < 1e-9));
    m.take_off(2.0);
    assert!(!drain(&mut m).contains(&MissionCommand::Arm));
    let (mut m, f) = mission();
    m.handle_input(0.5, MissionInput::Connected);
    m.handle_input(1.0, MissionInput::Configured);
    assert_eq!(m.poll_timeout(), Some(1.0 + f.safety.connect_timeout_s));
    m.handle_timeout(5.0, Freshness::Never, None);
    assert_eq!(m.phase(), Phase::AwaitingPose);
    m.handle_timeout(11.0, Freshness::Never, None);
    assert_eq!(m.phase(), Phase::Refused(Refusal::Untracked));
}

#[test]
fn a_takeoff_that_never_reaches_its_height_lands() {
    let (mut m, f) = mission();
    to_ready(&mut m);
    m.take_off(2.0);
    drain(&mut m);
    m.handle_timeout(2.0 + f.safety.takeoff_timeout_s, Freshness::Fresh, Some(0.3));
    assert_eq!(m.phase(), Phase::Landing);
    assert_eq!(drain(&mut m), [MissionCommand::Land { duration: secs(1.0) }]);
}

/// Without the gates or telemetry (a replay), armed on its start and ready.
fn to_ready_without_telemetry(m: &mut Mission) {
    m.skip_preflight();
    drain(m);
    m.handle_input(0.05, MissionInput::Connected);
    m.handle_input(0.1, MissionInput::Configured);
    m.handle_pose(1.1, Some(&pose(1.1, -1.0, -1.0, 0.03)), Freshness::Fresh);
    m.handle_input(1.2, MissionInput::Armed);
    drain(m);
    assert_eq!(m.phase(), Phase::Ready);
}

/// With telemetry, a landing ends only when the firmware says the drone is down: a drone
/// that never says so times out at `land_timeout_s` and is never disarmed.
#[test]
fn a_landing_the_firmware_never_reports_down_times_out_without_a_disarm() {
    let (mut m, f) = mission();
    to_ready(&mut m);
    m.take_off(2.0);
    m.handle_pose(4.0, Some(&pose(4.0, -1.0, -1.0, 1.0)), Freshness::Fresh);
    m.land(5.0, 1.0);
    drain(&mut m);
    assert_eq!(m.poll_timeout(), Some(5.0 + f.safety.land_timeout_s));
    m.handle_pose(6.0, Some(&pose(6.0, -1.0, -1.0, 0.02)), Freshness::Fresh);
    m.handle_status(6.0, &flying(0.02));
    m.handle_timeout(5.0 + f.safety.land_timeout_s, Freshness::Lost, None);
    assert_eq!((m.phase(), drain(&mut m)), (Phase::LandTimeout, vec![]));
    // Down by the firmware's flags but the estimate still high: not taken as landed.
    let (mut m, _) = mission();
    to_ready(&mut m);
    m.take_off(2.0);
    m.land(5.0, 1.0);
    m.handle_status(9.0, &healthy(Vec3::new(1.0, 1.0, 0.6)));
    assert_eq!(m.phase(), Phase::Landing);
}

#[test]
fn a_landing_without_poses_ends_by_its_duration_and_with_poses_times_out() {
    let (mut m, f) = mission();
    to_ready_without_telemetry(&mut m);
    m.take_off(2.0);
    m.handle_pose(4.0, Some(&pose(4.0, -1.0, -1.0, 1.0)), Freshness::Fresh);
    m.land(5.0, 1.0);
    drain(&mut m);
    let lands_by = 5.0 + 1.0 / LAND_SPEED + 1.0;
    assert_eq!(m.poll_timeout(), Some(lands_by));
    m.handle_timeout(lands_by, Freshness::Lost, Some(1.0));
    assert_eq!(drain(&mut m), [MissionCommand::Disarm]);
    let (mut m, _) = mission();
    to_ready_without_telemetry(&mut m);
    m.take_off(2.0);
    m.handle_pose(4.0, Some(&pose(4.0, -1.0, -1.0, 1.0)), Freshness::Fresh);
    m.land(5.0, 1.0);
    m.handle_timeout(lands_by, Freshness::Fresh, Some(0.8));
    assert_eq!(m.phase(), Phase::Landing);
    m.handle_timeout(5.0 + f.safety.land_timeout_s, Freshness::Fresh, Some(0.8));
    assert_eq!(m.phase(), Phase::LandTimeout);
}

#[test]
fn link_loss_refuses_on_the_ground_and_is_reported_in_the_air() {
    let (mut m, _) = mission();
    m.handle_input(0.5, MissionInput::LinkLost);
    assert_eq!(m.phase(), Phase::Refused(Refusal::LinkLost));
    let (mut m, _) = mission();
    to_ready(&mut m);
    m.take_off(2.0);
    m.handle_pose(4.0, Some(&pose(4.0, -1.0, -1.0, 1.0)), Freshness::Fresh);
    m.handle_input(5.0, MissionInput::LinkLost);
    assert_eq!(m.phase(), Phase::LinkLost);
    assert!(m.airborne() && m.finished());
    assert_eq!(m.poll_command(), None);
}

/// A drone whose telemetry did not start is never armed: no Arm command follows, and
/// its pose at the start changes nothing (issue 16).
#[test]
fn a_drone_without_telemetry_is_refused_before_arming() {
    let (mut m, _) = mission();
    assert_eq!(drain(&mut m), [MissionCommand::Connect]);
    m.handle_input(0.5, MissionInput::NoTelemetry);
    assert_eq!(m.phase(), Phase::Refused(Refusal::NoTelemetry));
    assert!(m.finished() && !m.airborne());
    m.handle_input(0.6, MissionInput::Connected);
    m.handle_pose(1.1, Some(&pose(1.1, -1.0, -1.0, 0.03)), Freshness::Fresh);
    m.take_off(2.0);
    assert_eq!(drain(&mut m), []);
    assert_eq!(m.phase().to_string(), "refused: telemetry did not start");
    // Later than that it still never flies: armed and ready, it disarms; in the air, it lands.
    let (mut m, _) = mission();
    to_ready(&mut m);
    m.handle_input(1.5, MissionInput::NoTelemetry);
    assert_eq!(m.phase(), Phase::Refused(Refusal::NoTelemetry));
    assert_eq!(drain(&mut m), [MissionCommand::Disarm]);
    let (mut m, _) = mission();
    to_ready(&mut m);
    m.take_off(2.0);
    drain(&mut m);
    m.handle_input(2.5, MissionInput::NoTelemetry);
    assert_eq!(m.phase(), Phase::Landing);
    assert!(matches!(drain(&mut m)[..], [MissionCommand::Land { .. }]));
}

/// A spoofed or glitched Motive height (issue 16: z = 1e25 m) lands within
/// `land_timeout_s`, and no height makes a duration that panics.
#[test]
fn a_huge_height_lands_within_the_timeout() {
    for height in [1e25, f64::MAX, f64::INFINITY, f64::NAN, -1e25] {
        let (mut m, f) = mission();
        to_ready(&mut m);
        m.take_off(2.0);
        m.handle_pose(4.0, Some(&pose(4.0, -1.0, -1.0, 1.0)), Freshness::Fresh);
        drain(&mut m);
        m.land(5.0, height);
        let land = drain(&mut m).into_iter().find_map(|c| match c {
            MissionCommand::Land { duration } => Some(duration),
            _ => None,
        });
        let limit = f.safety.land_timeout_s;
        assert!(land.is_some_and(|d| d.as_secs_f64() + LAND_CONFIRM_S <= limit), "{height}: {land:?}");
        assert!(m.poll_timeout().is_some_and(|t| t <= 5.0 + limit), "{height}");
        // The firmware reports it down in time: landed.
        m.handle_status(5.0 + limit - 0.5, &healthy(Vec3::new(1.0, 1.0, 0.02)));
        assert_eq!(m.phase(), Phase::Done, "{height}");
        // Without telemetry or poses it counts as landed by its deadline.
        let (mut m, _) = mission();
        to_ready_without_telemetry(&mut m);
        m.take_off(2.0);
        drain(&mut m);
        m.land(5.0, height);
        let deadline = m.poll_timeout().unwrap_or(f64::INFINITY);
        assert!(deadline <= 5.0 + limit, "{height}");
        m.handle_timeout(deadline, Freshness::Lost, None);
        assert_eq!(m.phase(), Phase::Disarming, "{height}");
    }
    // A takeoff to a height no fleet file allows is bounded by its timeout too.
    let (_, fleet) = mission();
    let mut drone = fleet.drones[0].clone();
    drone.takeoff_height = 1e25;
    let mut m = Mission::new(&drone, &fleet.safety, 0.0);
    to_ready(&mut m);
    m.take_off(2.0);
    let takeoff = drain(&mut m);
    let limit = secs(fleet.safety.takeoff_timeout_s);
    assert!(
        matches!(takeoff[..], [MissionCommand::Takeoff { duration, .. }] if duration <= limit),
        "{takeoff:?}"
    );
}

#[test]
fn landing_before_takeoff_cancels() {
    let (mut m, _) = mission();
    to_ready(&mut m);
    m.land(1.5, 0.0);
    assert_eq!(m.phase(), Phase::Refused(Refusal::Cancelled));
    assert_eq!(drain(&mut m), [MissionCommand::Disarm]);
    let (mut m, _) = mission();
    m.handle_timeout(0.0 + 10.0, Freshness::Never, None);
    assert_eq!(m.phase(), Phase::Refused(Refusal::Timeout));
}

/// Without the gates (a replay) a drone on its start is armed at once, no `Checking`.
#[test]
fn a_mission_without_preflight_arms_on_its_start_at_once() {
    let (mut m, _) = mission();
    m.skip_preflight();
    drain(&mut m);
    m.handle_input(0.5, MissionInput::Connected);
    m.handle_input(1.0, MissionInput::Configured);
    assert_eq!(drain(&mut m), [MissionCommand::Configure]);
    m.handle_pose(1.1, Some(&pose(1.1, -1.0, -1.0, 0.03)), Freshness::Fresh);
    assert_eq!(m.phase(), Phase::Arming);
    assert_eq!(drain(&mut m), [MissionCommand::Arm]);
    assert_eq!(m.preflight_passed(), None);
}

#[test]
fn a_redirect_is_the_goal_of_the_leg_flown_and_the_last() {
    let (mut m, f) = mission();
    let file_goal = f.drones[0].legs[0];
    to_ready(&mut m);
    m.take_off(2.0);
    m.handle_pose(4.4, Some(&pose(4.4, -1.0, -1.0, 0.95)), Freshness::Fresh);
    assert_eq!((m.goal_of_leg(0), m.goal_of_leg(1)), (Some(file_goal), None));
    let to = Vec2::new(0.4, -0.3);
    assert!(m.redirect(5.0, to));
    // What the live view draws as the legs left is what the planner flies to.
    assert_eq!((m.goal(), m.goal_of_leg(m.leg()), m.goal_of_leg(m.leg() + 1)), (to, Some(to), None));
    assert!(m.last_leg() && m.final_goal() == to);
}
