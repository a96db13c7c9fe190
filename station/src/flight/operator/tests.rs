//! The commands a script sends beyond one goal: batches, heights, one drone's emergency
//! stop, a take-off again, and what the operator reads of a held or disabled drone.

use super::super::tests::{Ideal, edit, lanes};
use super::*;
use crate::mission::{Mission, MissionCommand};

fn flying(text: &str) -> Ideal {
    let mut f = Ideal::new(text);
    while f.phases().iter().any(|p| *p != Phase::Flying) {
        f.step();
        assert!(f.now < 30.0, "never flying: {:?}", f.phases());
    }
    f.events();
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

fn part(drone: usize, x: f64, y: f64, part: usize, parts: usize) -> OperatorCommand {
    OperatorCommand::BatchGoal { drone, goal: Vec2::new(x, y), z: None, part, parts }
}

fn goals(f: &Ideal) -> Vec<Vec2> {
    f.flight.missions().iter().map(Mission::final_goal).collect()
}

#[test]
fn goals_refused_one_by_one_are_taken_as_one_batch() {
    // cf1 to cf3's goal (0, 1), cf3 out of its way to (0.5, 0): alone, cf1's goal ends on
    // cf3's. (A head-on swap is the e2e test's, with RPF: these tests' APF deadlocks.)
    let mut f = flying(&lanes());
    let alone =
        f.flight.command(f.now, OperatorCommand::Goal { drone: 0, goal: Vec2::new(0.0, 1.0), z: None });
    let why = alone.unwrap_err().to_string();
    assert!(why.starts_with("drone \"cf1\"'s goal is 0.00 m from drone \"cf3\"'s goal"), "{why}");
    let before = goals(&f);
    // The first part only stages: nothing changes, nothing is reported.
    f.flight.command(f.now, part(0, 0.0, 1.0, 0, 2)).unwrap();
    assert_eq!((goals(&f), f.events()), (before.clone(), vec![]));
    f.flight.command(f.now, part(2, 0.5, 0.0, 1, 2)).unwrap();
    let goal =
        |drone, x, y| FlightEvent::Command(OperatorCommand::Goal { drone, goal: Vec2::new(x, y), z: None });
    assert_eq!(f.events(), [goal(0, 0.0, 1.0), goal(2, 0.5, 0.0)]);
    assert_eq!(goals(&f), [Vec2::new(0.0, 1.0), before[1], Vec2::new(0.5, 0.0)]);
    let events = run_to_end(&mut f);
    assert_eq!(f.phases(), vec![Phase::Done; 3]);
    assert!((f.at[0].xy() - Vec2::new(0.0, 1.0)).norm() < 0.1, "cf1 landed at {:?}: {events:?}", f.at[0]);
    assert!((f.at[2].xy() - Vec2::new(0.5, 0.0)).norm() < 0.1, "cf3 landed at {:?}", f.at[2]);
}

#[test]
fn a_batch_is_refused_whole_when_its_goals_meet_or_its_parts_are_amiss() {
    let mut f = flying(&lanes());
    let before = goals(&f);
    let mut refused = |commands: &[OperatorCommand]| {
        let mut last = Ok(());
        for c in commands {
            last = f.flight.command(f.now, *c);
            if last.is_err() {
                break;
            }
        }
        assert_eq!(goals(&f), before, "{commands:?} changed a goal");
        assert!(f.events().is_empty(), "{commands:?} reported");
        last.unwrap_err().to_string()
    };
    // Two goals of the batch 0.05 m apart.
    let why = refused(&[part(0, 0.0, 0.0, 0, 2), part(2, 0.05, 0.0, 1, 2)]);
    assert!(why.starts_with("drone \"cf1\"'s goal is 0.05 m from drone \"cf3\"'s goal"), "{why}");
    // One goal of it against a drone outside it.
    let why = refused(&[part(0, 1.0, 1.05, 0, 2), part(2, -1.0, 1.0, 1, 2)]);
    assert!(why.contains("from drone \"cf2\"'s goal"), "{why}");
    // A part alone out of the fence refuses the batch at once.
    let why = refused(&[part(0, 9.0, 0.0, 0, 2)]);
    assert!(why.contains("outside the geofence"), "{why}");
    let why = refused(&[part(0, 0.0, 0.0, 0, 2), part(0, 0.5, 0.0, 1, 2)]);
    assert_eq!(why, "a batch of goals names drone \"cf1\" twice: nothing was sent");
    let why = refused(&[part(0, 0.0, 0.0, 1, 2)]);
    assert!(why.starts_with("a batch of goals came out of order"), "{why}");
    let why = refused(&[part(0, 0.0, 0.0, 0, 4)]);
    assert_eq!(why, "a batch of goals has 4 goals, for a fleet of 3: nothing was sent");
    // After a refusal, a last part alone finds nothing staged.
    let why = refused(&[part(0, 0.0, 0.0, 0, 2), part(2, 0.05, 0.0, 1, 2), part(2, -0.5, 0.0, 1, 2)]);
    assert!(why.contains("0.05 m"), "{why}");
    let why = refused(&[part(2, -0.5, 0.0, 1, 2)]);
    assert!(why.contains("out of order"), "{why}");
}

#[test]
fn a_legs_height_is_flown_along_the_leg_at_the_climb_rate_and_checked() {
    let mut f = flying(&lanes());
    let top = {
        let fleet = crate::check_str(&lanes(), "t.toml").fleet.unwrap();
        crate::Geofence::of(&fleet).top_m()
    };
    let to = |z| OperatorCommand::Goal { drone: 0, goal: Vec2::new(-1.0, 1.0), z: Some(z) };
    for z in [top, 0.1, f64::NAN] {
        let why = f.flight.command(f.now, to(z)).unwrap_err().to_string();
        assert!(
            why.starts_with(&format!("drone \"cf1\"'s height z = {z} m is outside [0.3, {top})")),
            "{why}"
        );
    }
    for _ in 0..5 {
        f.step(); // past the take-off's tolerance: at its take-off height
    }
    let start = f.flight.actions()[0].setpoint().expect("streams").position.z;
    let z = start + 0.4;
    f.flight.command(f.now, to(z)).unwrap();
    let mut last = start;
    let step = crate::mission::LEG_CLIMB_SPEED * 0.1;
    while f.flight.missions()[0].phase() == Phase::Flying {
        f.step();
        let sz = f.flight.actions()[0].setpoint().map_or(last, |s| s.position.z);
        assert!(sz - last <= step + 1e-9 && sz >= last - 1e-9, "climbs {last} → {sz}, at most {step} a tick");
        last = sz;
        assert!(f.now < 60.0);
    }
    assert!((last - z).abs() < 1e-9, "reached {last}, not {z}");
    assert!((f.at[1].z - start).abs() < 1e-9, "cf2 kept its height");
    run_to_end(&mut f);
    assert!((f.at[0].xy() - Vec2::new(-1.0, 1.0)).norm() < 0.1, "{:?}", f.at[0]);
}

#[test]
fn one_drones_emergency_stop_cuts_only_its_motors() {
    let mut f = flying(&lanes());
    f.flight.poll_command();
    f.flight.command(f.now, OperatorCommand::StopDrone { drone: 1 }).unwrap();
    assert_eq!(
        f.events(),
        [
            FlightEvent::Command(OperatorCommand::StopDrone { drone: 1 }),
            FlightEvent::Phase { drone: 1, phase: Phase::Stopped }
        ]
    );
    let sent: Vec<_> = std::iter::from_fn(|| f.flight.poll_command()).collect();
    assert_eq!(sent, [(1, LinkCommand::EmergencyStop)]);
    assert!(!f.flight.emergency() && !f.flight.stopping(), "the others fly on");
    let why = f.flight.command(f.now, OperatorCommand::StopDrone { drone: 1 }).unwrap_err();
    assert_eq!(why.to_string(), "drone \"cf2\" is emergency stopped: there is no motor to stop");
    let why = f.flight.command(f.now, OperatorCommand::Land { drone: 1 }).unwrap_err();
    assert!(why.to_string().contains("out of the station's hands"), "{why}");
    f.step();
    assert!(f.flight.actions()[1].setpoint().is_none(), "nothing streamed to it");
    run_to_end(&mut f);
    assert_eq!(f.phases(), [Phase::Done, Phase::Stopped, Phase::Done]);
}

#[test]
fn a_landed_drone_takes_off_again_and_hovers_where_it_stands() {
    let mut f = flying(&lanes());
    f.flight.command(f.now, OperatorCommand::HoldAll).unwrap();
    let why = f.flight.command(f.now, OperatorCommand::TakeOff { drone: 1 }).unwrap_err();
    assert!(why.to_string().starts_with("drone \"cf2\" is flying: only a drone that landed"), "{why}");
    f.flight.command(f.now, OperatorCommand::Land { drone: 1 }).unwrap();
    while f.phases()[1] != Phase::Done {
        f.step();
        assert!(f.now < 60.0, "{:?}", f.phases());
    }
    // The others still hold in the air, and read as held; the landed one does not.
    assert_eq!([f.phases()[0], f.phases()[2]], [Phase::Flying; 2]);
    assert!(f.flight.held_drone(0) && !f.flight.held_drone(1));
    assert_eq!((f.flight.state_words(0), f.flight.state_words(1)), ("held".into(), "done".into()));
    let down = f.at[1];
    f.events();
    f.sent.clear();
    f.flight.command(f.now, OperatorCommand::TakeOff { drone: 1 }).unwrap();
    assert_eq!(f.events()[0], FlightEvent::Command(OperatorCommand::TakeOff { drone: 1 }));
    while f.phases()[1] != Phase::Flying {
        f.step();
        assert!(f.now < 90.0, "{:?}", f.phases());
    }
    assert!(f.sent.iter().any(|c| matches!(c, (1, LinkCommand::Mission(MissionCommand::Takeoff { .. })))));
    // Up while the hold is on: it is held too, where it took off.
    for _ in 0..5 {
        f.step();
    }
    assert!(f.flight.held_drone(1));
    assert!(
        (f.at[1].xy() - down.xy()).norm() < 0.1 && f.at[1].z > 0.5,
        "hovers where it landed: {:?}",
        f.at[1]
    );
    f.flight.command(f.now, OperatorCommand::ResumeAll).unwrap();
    while f.phases()[1] != Phase::Holding {
        f.step();
        assert!(f.now < 90.0, "{:?}", f.phases());
    }
    assert!((f.at[1].xy() - down.xy()).norm() < 0.1, "its goal is where it took off: {:?}", f.at[1]);
    run_to_end(&mut f);
    assert_eq!(f.phases(), vec![Phase::Done; 3]);
}

#[test]
fn a_disabled_drone_reads_as_disabled() {
    let text = edit("goal = [1.0, 1.0]\n", "goal = [1.0, 1.0]\nenabled = false\n");
    let f = Ideal::new(&text);
    assert_eq!(f.flight.state_words(1), "disabled");
    assert_eq!(f.flight.state_words(0), "connecting");
}
