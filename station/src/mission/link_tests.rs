//! A silent link in virtual time (docs/failsafes.md, "Link silent in flight"): the drone
//! lands, nothing but the drone's own word ends that landing, and only the link's verdict
//! (lost) or the drone's report (locked) ends the mission otherwise.

use super::*;
use crate::pose_store::Vec3;
use crate::preflight::{DroneStatus, SupervisorState};

fn pose(t: f64, z: f64) -> Pose {
    Pose { time: t, position: Vec3::new(-1.0, -1.0, z), orientation: None }
}

fn drain(m: &mut Mission) -> Vec<MissionCommand> {
    std::iter::from_fn(|| m.poll_command()).collect()
}

fn status(z: f64, supervisor: SupervisorState) -> DroneStatus {
    DroneStatus {
        battery_v: 4.1,
        estimate: Vec3::new(-1.0, -1.0, z),
        position_variance_m2: [2e-5; 3],
        supervisor,
    }
}

const FLYING: SupervisorState = SupervisorState { flying: true, ..SupervisorState::READY };
const LANDING: SupervisorState = SupervisorState { high_level_active: true, ..FLYING };
const LOCKED: SupervisorState =
    SupervisorState { locked: true, armed: false, can_fly: false, ..SupervisorState::READY };

/// A drone of the test fleet, flying at 1 m from t = 4 s, its telemetry running.
fn flying() -> (Mission, crate::Fleet) {
    let fleet = crate::check_str(crate::testkit::BASE, "t.toml").fleet.unwrap();
    let mut m = Mission::new(&fleet.drones[0], &fleet.safety, 0.0);
    drain(&mut m);
    m.handle_input(0.05, MissionInput::Connected);
    m.handle_input(0.1, MissionInput::Configured);
    for k in 1..=11 {
        m.handle_status(0.1 * f64::from(k), &status(0.03, SupervisorState::READY));
    }
    m.handle_pose(1.1, Some(&pose(1.1, 0.03)), Freshness::Fresh);
    assert_eq!(m.phase(), Phase::Ready);
    m.take_off(2.0);
    m.handle_status(3.9, &status(1.0, LANDING));
    m.handle_pose(4.0, Some(&pose(4.0, 1.0)), Freshness::Fresh);
    assert_eq!(m.phase(), Phase::Flying);
    drain(&mut m);
    (m, fleet)
}

#[test]
fn a_silent_link_lands_the_drone_and_only_its_own_word_ends_the_landing() {
    let (mut m, fleet) = flying();
    m.handle_input(5.0, MissionInput::LinkSilent);
    assert_eq!(m.phase(), Phase::Landing);
    assert!(matches!(drain(&mut m)[..], [MissionCommand::Land { .. }]));
    // Motive sees it low (it may have fallen, or landed): no verdict while it is silent,
    // nor when the landing's own timeouts pass.
    m.handle_pose(6.0, Some(&pose(6.0, 0.02)), Freshness::Fresh);
    m.handle_timeout(5.0 + fleet.safety.land_timeout_s + 1.0, Freshness::Fresh, Some(0.02));
    assert_eq!(m.phase(), Phase::Landing);
    // Heard again: it says it is landing on board, then that it is down.
    m.handle_input(16.5, MissionInput::LinkFound);
    m.handle_status(16.5, &status(0.5, LANDING));
    assert_eq!(m.phase(), Phase::Landing);
    m.handle_status(18.0, &status(0.02, SupervisorState::READY));
    assert_eq!(m.phase(), Phase::Done, "landed under control");
}

#[test]
fn a_drone_that_comes_back_locked_has_fallen_and_is_lost_not_landed() {
    let (mut m, _) = flying();
    m.handle_input(5.0, MissionInput::LinkSilent);
    drain(&mut m);
    m.handle_pose(7.5, Some(&pose(7.5, 0.0)), Freshness::Fresh);
    m.handle_input(8.0, MissionInput::LinkFound);
    m.handle_status(8.0, &status(0.0, LOCKED));
    assert_eq!(m.phase(), Phase::LinkLost, "its motors are off: it fell");
    assert!(m.finished() && drain(&mut m).is_empty(), "no disarm: it takes nothing until a reboot");
}

#[test]
fn a_silence_past_the_watchdog_ends_the_mission_lost() {
    let (mut m, _) = flying();
    m.handle_input(5.0, MissionInput::LinkSilent);
    drain(&mut m);
    m.handle_input(7.0, MissionInput::LinkLost);
    assert_eq!(m.phase(), Phase::LinkLost);
    // What it says later changes nothing.
    m.handle_input(8.0, MissionInput::LinkFound);
    m.handle_status(8.0, &status(0.0, SupervisorState::READY));
    assert_eq!(m.phase(), Phase::LinkLost);
}

#[test]
fn a_silence_during_the_landing_or_on_the_ground_is_what_it_was() {
    // Landing already: it lands on board; its own word still ends it.
    let (mut m, _) = flying();
    m.land(5.0, 1.0);
    drain(&mut m);
    m.handle_input(5.5, MissionInput::LinkSilent);
    assert_eq!((m.phase(), drain(&mut m)), (Phase::Landing, vec![]), "no second landing command");
    m.handle_input(6.5, MissionInput::LinkFound);
    m.handle_status(9.0, &status(0.02, SupervisorState::READY));
    assert_eq!(m.phase(), Phase::Done);
    // On the ground it is refused, as a lost link was.
    let fleet = crate::check_str(crate::testkit::BASE, "t.toml").fleet.unwrap();
    let mut m = Mission::new(&fleet.drones[0], &fleet.safety, 0.0);
    m.handle_input(0.5, MissionInput::LinkSilent);
    assert_eq!(m.phase(), Phase::Refused(Refusal::LinkLost));
    // A take-off that goes silent lands.
    let (mut m, _) = flying();
    let mut taking_off = m.clone();
    taking_off.phase = Phase::TakingOff;
    taking_off.handle_input(5.0, MissionInput::LinkSilent);
    assert_eq!(taking_off.phase(), Phase::Landing);
    m.handle_input(5.0, MissionInput::LinkFound);
    assert_eq!(m.phase(), Phase::Flying, "found without a silence changes nothing");
}
