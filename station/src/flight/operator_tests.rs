//! The operator's commands in virtual time, with the ideal drones of the flight's tests.

use super::tests::{Ideal, edit, lanes};
use super::*;
use crate::Setpoint;
use crate::mission::MissionCommand;
use crate::pose_store::Vec3;
use crate::safety::HoldReason;
use rpf_planner::Vec2;

fn flying(text: &str) -> Ideal {
    let mut f = Ideal::new(text);
    while f.phases() != vec![Phase::Flying; 3] {
        f.step();
        assert!(f.now < 30.0, "never flying: {:?}", f.phases());
    }
    f.events();
    f.sent.clear();
    f
}

fn run_to_end(f: &mut Ideal) -> Vec<FlightEvent> {
    let mut events = vec![];
    while !f.flight.finished() {
        f.step();
        events.extend(f.events());
        assert!(f.now < 120.0, "never ends: {:?}", f.phases());
    }
    events
}

fn goal(drone: usize, x: f64, y: f64) -> OperatorCommand {
    OperatorCommand::Goal { drone, goal: Vec2::new(x, y), z: None }
}

/// What a refused command must leave as it was.
type State = (Vec<Phase>, Vec<Vec2>, Vec<usize>, bool, bool, Vec<(usize, LinkCommand)>, usize);

fn state(f: &Ideal) -> State {
    let m = f.flight.missions();
    (
        m.iter().map(Mission::phase).collect(),
        m.iter().map(Mission::goal).collect(),
        m.iter().map(Mission::leg_count).collect(),
        f.flight.held(),
        f.flight.stopping(),
        f.flight.commands.iter().copied().collect(),
        f.flight.events.len(),
    )
}

fn refused(f: &mut Ideal, command: OperatorCommand) -> String {
    let before = state(f);
    let why = f.flight.command(f.now, command).expect_err("refused");
    assert_eq!(state(f), before, "{command:?} was refused but changed or reported something");
    why.to_string()
}

#[test]
fn a_goal_outside_the_geofence_is_refused_and_changes_nothing() {
    let mut f = flying(&lanes());
    let fleet = crate::check_str(&lanes(), "t.toml").fleet.unwrap();
    let fence = crate::Geofence::of(&fleet);
    let (lo, hi) = (fence.min(), fence.max());
    let why = refused(&mut f, goal(2, 9.0, 1.0));
    let fence = format!("keep x in [{}, {}] and y in [{}, {}]", lo.x, hi.x, lo.y, hi.y);
    assert_eq!(why, format!("drone \"cf3\"'s goal [9, 1] is outside the geofence ({fence})"));
    assert_eq!(refused(&mut f, goal(2, f64::NAN, 0.0)), "the goal is not a finite point");
    assert_eq!(refused(&mut f, goal(2, 0.0, f64::INFINITY)), "the goal is not a finite point");
    // The fleet flies on to the file's goals.
    run_to_end(&mut f);
    assert!(
        f.flight.goal_distance(2).is_some_and(|d| d < 0.1) && (f.at[2].y - 1.0).abs() < 0.1,
        "{:?}",
        f.at
    );
}

#[test]
fn a_goal_inside_or_near_an_obstacle_is_refused_by_the_rule_rpf_check_applies() {
    // The base fleet's obstacle: a circle of 0.3 m at the origin; r = 0.1 m.
    let mut f = Ideal::new(crate::testkit::BASE);
    f.step();
    let why = refused(&mut f, goal(0, 0.1, 0.0));
    assert_eq!(why, "drone \"cf1\"'s goal is inside obstacle 1 (surface distance -0.200 m < r = 0.1 m)");
    let why = refused(&mut f, goal(0, 0.35, 0.0));
    assert!(
        why.starts_with("drone \"cf1\"'s goal is too close to obstacle 1 (surface distance 0.050 m"),
        "{why}"
    );
    // The same goal in the file: the same rule.
    let text = crate::testkit::edit("goal = [1.0, 1.0]", "goal = [0.1, 0.0]");
    let (_, message) = crate::testkit::one_error(&text);
    assert!(
        message.starts_with("drone \"cf1\"'s goal is inside obstacle 1 (surface distance -0.200 m"),
        "{message}"
    );
    // Clear of it, a goal before take-off is taken.
    f.flight.command(f.now, goal(0, 1.0, 0.5)).unwrap();
    assert_eq!(f.flight.missions()[0].goal(), Vec2::new(1.0, 0.5));
}

#[test]
fn an_accepted_goal_is_flown_to_and_the_fleet_lands_there() {
    let mut f = flying(&lanes());
    f.step();
    let to = Vec2::new(-1.5, 0.2);
    f.flight.command(f.now, OperatorCommand::Goal { drone: 0, goal: to, z: None }).unwrap();
    assert_eq!(f.flight.poll_event(), Some((f.now, FlightEvent::Command(goal(0, -1.5, 0.2)))));
    let m = &f.flight.missions()[0];
    assert!(m.last_leg() && m.goal() == to && m.final_goal() == to && m.phase() == Phase::Flying);
    let events = run_to_end(&mut f);
    assert_eq!(f.phases(), vec![Phase::Done; 3]);
    assert!((f.at[0].xy() - to).norm() < 0.1, "cf1 landed at {:?}", f.at[0]);
    assert!((f.at[1].xy() - Vec2::new(1.0, 1.0)).norm() < 0.1, "cf2 kept its goal: {:?}", f.at[1]);
    assert!(events.contains(&FlightEvent::LandArrived { drones: 3 }), "{events:?}");
}

#[test]
fn a_goal_sends_a_drone_holding_at_its_goal_on_and_keeps_clear_of_the_others_goals() {
    // cf1's lane is half as long as the others'.
    let text = lanes().replacen("goal = [-1.0, 1.0]", "goal = [-1.0, 0.0]", 1);
    let mut f = flying(&text);
    while f.phases()[0] != Phase::Holding {
        f.step();
        assert!(f.now < 60.0);
    }
    assert_eq!(f.phases()[2], Phase::Flying, "cf3's lane is longer: it still flies");
    f.events();
    // 0.12 m from cf3's goal (0, 1).
    let why = refused(&mut f, goal(0, 0.12, 1.0));
    let min = crate::check_str(&text, "t.toml").fleet.unwrap().safety.min_separation;
    assert_eq!(
        why,
        format!("drone \"cf1\"'s goal is 0.12 m from drone \"cf3\"'s goal (min_separation {min} m)")
    );
    f.flight.command(f.now, goal(0, -1.0, -0.5)).unwrap();
    let events = f.events();
    assert_eq!(
        events,
        [FlightEvent::Command(goal(0, -1.0, -0.5)), FlightEvent::Phase { drone: 0, phase: Phase::Flying }]
    );
    let m = &f.flight.missions()[0];
    assert_eq!((m.leg(), m.leg_count()), (1, 2), "a new leg, numbered after the one it held at");
    run_to_end(&mut f);
    assert!((f.at[0].xy() - Vec2::new(-1.0, -0.5)).norm() < 0.1, "{:?}", f.at[0]);
    assert_eq!(f.phases(), vec![Phase::Done; 3]);
}

#[test]
fn landing_one_drone_lands_only_it() {
    let mut f = flying(&lanes());
    f.flight.command(f.now, OperatorCommand::Land { drone: 1 }).unwrap();
    assert_eq!(
        f.events(),
        [
            FlightEvent::Command(OperatorCommand::Land { drone: 1 }),
            FlightEvent::Phase { drone: 1, phase: Phase::Landing }
        ]
    );
    let sent: Vec<_> = f.flight.commands.iter().copied().collect();
    assert!(matches!(sent[..], [(1, LinkCommand::Mission(MissionCommand::Land { .. }))]), "{sent:?}");
    assert_eq!(f.phases(), [Phase::Flying, Phase::Landing, Phase::Flying]);
    assert_eq!(refused(&mut f, OperatorCommand::Land { drone: 1 }), "drone \"cf2\" is already landing");
    assert_eq!(refused(&mut f, goal(1, 1.0, 0.0)), "drone \"cf2\" is landing: it takes no goal");
    // The drone lands; the others go on to their goals, arrive and land.
    let events = run_to_end(&mut f);
    assert_eq!(f.phases(), vec![Phase::Done; 3]);
    let held = |i: usize| events.contains(&FlightEvent::Phase { drone: i, phase: Phase::Holding });
    assert!(held(0) && !held(1) && held(2), "{events:?}");
    assert!(events.contains(&FlightEvent::LandArrived { drones: 2 }), "{events:?}");
    assert!((f.at[1].y - -1.0).abs() < 0.3, "cf2 landed where it was: {:?}", f.at[1]);
    assert_eq!(
        refused(&mut f, OperatorCommand::Land { drone: 1 }),
        "drone \"cf2\" is on the ground (done): there is nothing to land"
    );
}

#[test]
fn a_hold_keeps_every_setpoint_and_a_resume_flies_on() {
    let mut f = flying(&lanes());
    f.step();
    f.flight.command(f.now, OperatorCommand::HoldAll).unwrap();
    assert!(f.flight.held());
    assert_eq!(f.events(), [FlightEvent::Command(OperatorCommand::HoldAll)]);
    assert_eq!(refused(&mut f, OperatorCommand::HoldAll), "already holding");
    f.step();
    let held: Vec<Setpoint> = f.flight.actions().iter().map(|a| *a.setpoint().expect("streams")).collect();
    let at = f.at.clone();
    for _ in 0..30 {
        f.step();
        let now: Vec<Setpoint> = f.flight.actions().iter().map(|a| *a.setpoint().expect("streams")).collect();
        assert_eq!(now, held, "a held drone streams the same setpoint");
    }
    // Where Motive saw it when the hold began (its f32 pose), not a setpoint ahead of it.
    let moved = f.at.iter().zip(&at).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
    assert!(moved < 1e-6, "and stays where it was: moved {moved} m");
    assert_eq!(f.phases(), vec![Phase::Flying; 3], "nobody arrives while held");
    assert!(f.flight.gains().iter().all(Option::is_none), "nobody is planned");
    // A goal while held is taken, and flown once the hold ends.
    f.flight.command(f.now, goal(0, -1.5, 0.0)).unwrap();
    f.step();
    assert_eq!(f.flight.actions()[0].setpoint(), Some(&held[0]));
    f.flight.command(f.now, OperatorCommand::ResumeAll).unwrap();
    assert!(!f.flight.held());
    assert_eq!(refused(&mut f, OperatorCommand::ResumeAll), "not holding");
    f.events();
    f.step();
    let moved = f.flight.actions().iter().zip(&held).filter(|(a, h)| a.setpoint() != Some(h)).count();
    assert_eq!(moved, 3, "{:?}", f.flight.actions());
    run_to_end(&mut f);
    assert_eq!(f.phases(), vec![Phase::Done; 3]);
    assert!((f.at[0].xy() - Vec2::new(-1.5, 0.0)).norm() < 0.1);
}

#[test]
fn the_failsafes_still_judge_held_drones() {
    let mut f = flying(&lanes());
    f.flight.command(f.now, OperatorCommand::HoldAll).unwrap();
    f.step();
    // A gust puts cf2 15 cm from cf1 while held: both hold for separation, then land.
    f.pin[0] = Some(f.at[0]);
    f.pin[1] = Some(f.at[0] + Vec3::new(0.15, 0.0, 0.0));
    f.step();
    let separated =
        |f: &Ideal, i: usize| matches!(f.flight.actions()[i], Action::Hold(_, HoldReason::Separation));
    assert!(separated(&f, 0) && separated(&f, 1), "{:?}", f.flight.actions());
    let t0 = f.now;
    while f.phases()[0] != Phase::Landing {
        f.step();
        assert!(f.now - t0 < SEPARATION_LAND_S + 0.25, "{:?}", f.phases());
    }
    assert_eq!(f.phases()[1], Phase::Landing);
    assert_eq!(f.phases()[2], Phase::Flying, "cf3 still holds");
}

#[test]
fn land_all_is_the_stop_and_a_hold_does_not_keep_the_drones_up() {
    let mut a = flying(&lanes());
    let mut b = flying(&lanes());
    a.flight.command(a.now, OperatorCommand::HoldAll).unwrap();
    a.step();
    b.step();
    a.events();
    b.events();
    a.flight.command(a.now, OperatorCommand::LandAll).unwrap();
    b.flight.stop(b.now);
    let (ea, eb) = (a.events(), b.events());
    assert_eq!(ea[0], FlightEvent::Command(OperatorCommand::LandAll));
    assert_eq!(ea[1..], eb[..], "LandAll reports what a stop does");
    assert!(eb.contains(&FlightEvent::Stop));
    assert_eq!(a.phases(), vec![Phase::Landing; 3]);
    assert_eq!(a.phases(), b.phases());
    assert!(!a.flight.held(), "a stop ends the hold");
    assert_eq!(refused(&mut a, OperatorCommand::LandAll), "the fleet is landing (a stop was asked)");
    assert_eq!(refused(&mut a, OperatorCommand::HoldAll), "the fleet is landing (a stop was asked)");
    assert_eq!(refused(&mut a, goal(0, -1.0, 0.0)), "the fleet is landing (a stop was asked)");
    run_to_end(&mut a);
    assert_eq!(a.phases(), vec![Phase::Done; 3]);
}

#[test]
fn an_emergency_stop_stops_every_connected_drone_once() {
    let mut f = flying(&lanes());
    f.flight.command(f.now, OperatorCommand::EmergencyStop).unwrap();
    assert_eq!(
        f.events(),
        [FlightEvent::Command(OperatorCommand::EmergencyStop), FlightEvent::EmergencyStop]
    );
    let stops: Vec<_> = std::iter::from_fn(|| f.flight.poll_command()).collect();
    assert_eq!(stops, (0..3).map(|i| (i, LinkCommand::EmergencyStop)).collect::<Vec<_>>());
    assert!(f.flight.emergency() && f.flight.actions().is_empty());
    assert!(!f.flight.finished(), "not over before the drones said what became of the stop");
    for drone in 0..3 {
        let report =
            crate::StopReport::Confirmed { means: "the supervisor port", after_s: 0.1, locked: true };
        f.flight.handle_link(f.now, drone, crate::LinkReport::Stop(report));
    }
    assert!(f.flight.finished());
    assert_eq!(refused(&mut f, OperatorCommand::EmergencyStop), "an emergency stop was already sent");
    let over = "an emergency stop was sent: the flight is over";
    assert_eq!(refused(&mut f, OperatorCommand::LandAll), over);
    assert_eq!(refused(&mut f, OperatorCommand::Land { drone: 0 }), over);
    assert_eq!(refused(&mut f, OperatorCommand::ResumeAll), "not holding");
}

#[test]
fn commands_for_unknown_disabled_or_grounded_drones_are_refused() {
    let text = edit("goal = [1.0, 1.0]\n", "goal = [1.0, 1.0]\nenabled = false\n");
    let mut f = Ideal::new(&text);
    f.step();
    assert_eq!(refused(&mut f, goal(7, 0.0, 0.0)), "no drone 7 in the fleet (3 drones)");
    assert_eq!(
        refused(&mut f, OperatorCommand::Land { drone: usize::MAX }),
        format!("no drone {} in the fleet (3 drones)", usize::MAX)
    );
    assert_eq!(refused(&mut f, goal(1, 0.0, 0.0)), "drone \"cf2\" is disabled in fleet.toml");
    assert_eq!(
        refused(&mut f, OperatorCommand::Land { drone: 1 }),
        "drone \"cf2\" is disabled in fleet.toml"
    );
    assert_eq!(refused(&mut f, OperatorCommand::ResumeAll), "not holding");
    // A drone still on the ground is cancelled by a land, and then takes no goal.
    f.flight.command(f.now, OperatorCommand::Land { drone: 0 }).unwrap();
    assert_eq!(f.phases()[0], Phase::Refused(crate::Refusal::Cancelled));
    let why = refused(&mut f, goal(0, -1.0, 0.0));
    assert_eq!(why, "drone \"cf1\" is on the ground (refused: cancelled): it takes no goal");
    // The other drone flies on alone.
    run_to_end(&mut f);
    assert_eq!(f.phases()[2], Phase::Done);
}

#[test]
fn a_goal_sent_before_take_off_is_flown_after_it() {
    let mut f = Ideal::new(&lanes());
    f.step();
    assert!(!f.flight.missions()[2].airborne());
    f.flight.command(f.now, goal(2, 0.5, 0.0)).unwrap();
    run_to_end(&mut f);
    assert_eq!(f.phases(), vec![Phase::Done; 3]);
    assert!((f.at[2].xy() - Vec2::new(0.5, 0.0)).norm() < 0.1, "cf3 landed at {:?}", f.at[2]);
    let m = &f.flight.missions()[2];
    assert_eq!((m.leg(), m.leg_count()), (0, 1));
}
