//! The progress watch in virtual time (docs/failsafes.md, "No progress"): a drone that
//! comes no closer to its goal lands where it is after `stall_after_s`, a drone refused on
//! its pad is an obstacle, and the operator's hold is no stall.

use super::tests::{Ideal, edit, lanes};
use super::*;
use crate::pose_store::Vec3;
use crate::safety::LandReason;

fn no_progress(events: &[FlightEvent]) -> Vec<usize> {
    events
        .iter()
        .filter_map(|e| match e {
            FlightEvent::Safety(SafetyEvent::Land { drone, reason: LandReason::NoProgress }) => Some(*drone),
            _ => None,
        })
        .collect()
}

/// The layout in small: cf3's goal is cf2's pad, and cf2 is refused on it (Motive
/// never sees it, so it is `Untracked`). cf3 keeps clear of the pad, stalls short of it,
/// and lands within `stall_after_s` of its last progress; the flight ends.
#[test]
fn a_drone_whose_goal_is_a_refused_drones_pad_keeps_clear_and_lands_after_the_bound() {
    let text = edit("goal = [0.0, 1.0]", "goal = [1.0, -1.0]");
    let mut f = Ideal::new(&text);
    let pad = f.at[1];
    // cf2 is where the file says, but Motive cannot see it: its poses are far off and refused.
    f.pin[1] = Some(Vec3::new(500.0, 500.0, 0.03));
    let r = 0.1;
    let (mut events, mut closest, mut flying_since) = (vec![], f64::INFINITY, None);
    for _ in 0..1200 {
        f.step();
        events.extend(f.events());
        if f.phases()[2] == Phase::Flying {
            flying_since.get_or_insert(f.now);
            closest = closest.min((f.at[2].xy() - pad.xy()).norm());
        }
        if f.flight.finished() {
            break;
        }
    }
    assert!(f.flight.finished(), "{:?} at {}", f.phases(), f.now);
    assert!(matches!(f.phases()[1], Phase::Refused(crate::Refusal::Untracked)), "{:?}", f.phases());
    assert_eq!((f.phases()[0], f.phases()[2]), (Phase::Done, Phase::Done));
    // The pad is a neighbour: cf3 never came within 2r of it.
    assert!(closest >= 2.0 * r, "cf3 came within {closest:.3} m of cf2's pad");
    assert_eq!(no_progress(&events), [2], "{events:?}");
    // It stalled at most stall_after_s after it stopped getting closer, and from taking off
    // to landing the flight took the 2 m flight, the bound and the landing, not a battery.
    let flying_since = flying_since.unwrap();
    assert!(f.now - flying_since < 2.0 / 0.5 + 20.0 + 5.0, "{} s after take-off", f.now - flying_since);
    assert!(!events.iter().any(|e| matches!(e, FlightEvent::Safety(SafetyEvent::Land { reason, .. }) if *reason != LandReason::NoProgress)));
}

/// A drone held in place (wind, a prop guard caught on the net) while its setpoints go on:
/// it lands after `stall_after_s`, the others are untouched, and a longer bound waits longer.
#[test]
fn a_pinned_drone_lands_after_stall_after_s_and_the_others_arrive() {
    for (bound, text) in [(20.0, lanes()), (40.0, format!("{}[safety]\nstall_after_s = 40\n", lanes()))] {
        let mut f = Ideal::new(&text);
        while f.phases() != vec![Phase::Flying; 3] {
            f.step();
            assert!(f.now < 30.0, "never flying: {:?}", f.phases());
        }
        let pinned_at = f.now;
        f.pin[0] = Some(f.at[0]);
        let mut events = vec![];
        let mut landed_at = None;
        while !f.flight.finished() {
            f.step();
            let new = f.events();
            if landed_at.is_none() && !no_progress(&new).is_empty() {
                landed_at = Some(f.now);
                f.pin[0] = None; // free to land
            }
            events.extend(new);
            assert!(f.now < pinned_at + bound + 30.0, "{:?}", f.phases());
        }
        assert_eq!(no_progress(&events), [0], "{events:?}");
        let after = landed_at.unwrap() - pinned_at;
        assert!(
            (bound - 0.5..=bound + 0.5).contains(&after),
            "landed {after} s after it was pinned (bound {bound})"
        );
        assert_eq!(f.phases(), vec![Phase::Done; 3]);
        assert!(events.contains(&FlightEvent::LandArrived { drones: 2 }), "{events:?}");
    }
}

/// The operator's hold is no stall: 60 s held, then resumed, and every drone arrives.
#[test]
fn the_operators_hold_pauses_the_watch() {
    let mut f = Ideal::new(&lanes());
    while f.phases() != vec![Phase::Flying; 3] {
        f.step();
    }
    f.flight.command(f.now, OperatorCommand::HoldAll).unwrap();
    let mut events = vec![];
    let until = f.now + 60.0;
    while f.now < until {
        f.step();
        events.extend(f.events());
    }
    f.flight.command(f.now, OperatorCommand::ResumeAll).unwrap();
    while !f.flight.finished() {
        f.step();
        events.extend(f.events());
        assert!(f.now < until + 60.0, "{:?}", f.phases());
    }
    assert_eq!(no_progress(&events), [] as [usize; 0], "{events:?}");
    assert!(events.contains(&FlightEvent::LandArrived { drones: 3 }), "{events:?}");
}
