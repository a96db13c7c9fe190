use super::*;
use crate::mission::Refusal;

use Phase::*;

/// One tick: per drone, its phase and horizontal position.
type Tick = Vec<(Phase, Option<(f64, f64)>)>;

/// The test fleet (r = 0.1 m, so contact below 0.2 m) with cf3 disabled.
fn fleet() -> Fleet {
    let mut fleet = crate::check_str(crate::testkit::BASE, "t.toml").fleet.unwrap();
    fleet.drones[2].enabled = false;
    fleet
}

/// Feeds one tick every 0.1 s: `ticks[k][i]` is drone i's phase and horizontal position
/// (z: 1 m while airborne but for the takeoff's first tick, 0.03 m on the ground).
fn fly(log: &mut FlightLog, ticks: &[Tick]) {
    for (k, tick) in ticks.iter().enumerate() {
        let positions: Vec<Option<Vec3>> = tick
            .iter()
            .map(|(phase, p)| p.map(|(x, y)| Vec3::new(x, y, if airborne(*phase) { 1.0 } else { 0.03 })))
            .collect();
        let phases: Vec<Phase> = tick.iter().map(|(phase, _)| *phase).collect();
        log.observe(k as f64 * 0.1, &positions, &phases, &vec![0; phases.len()]);
    }
}

const UNSEEN: (Phase, Option<(f64, f64)>) = (Connecting, None);

/// cf1 flies straight along +x and arrives; cf2 flies +y then turns 90° to −x, lands short.
fn two_drone_flight() -> Vec<Tick> {
    let cf1 = [
        (Ready, (-1.0, -1.0)),
        (TakingOff, (-1.0, -1.0)),
        (Flying, (-1.0, -1.0)),
        (Flying, (-0.9, -1.0)),
        (Flying, (-0.8, -1.0)),
        (Flying, (-0.7, -1.0)),
        (Holding, (-0.6, -1.0)),
        (Landing, (-0.6, -0.98)),
        (Done, (-0.6, -0.98)),
    ];
    let cf2 = [
        (Ready, (1.0, -1.0)),
        (TakingOff, (1.0, -1.0)),
        (Flying, (1.0, -1.0)),
        (Flying, (1.0, -0.9)),
        (Flying, (1.0, -0.8)),
        (Flying, (0.9, -0.8)),
        (Flying, (0.8, -0.8)),
        (Landing, (0.8, -0.8)),
        (Disarming, (0.8, -0.8)),
    ];
    cf1.iter().zip(&cf2).map(|(a, b)| vec![(a.0, Some(a.1)), (b.0, Some(b.1)), UNSEEN]).collect()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

fn flown() -> (Fleet, FlightLog, Vec<Phase>) {
    let fleet = fleet();
    let mut log = FlightLog::new(&fleet);
    let ticks = two_drone_flight();
    fly(&mut log, &ticks);
    let last = ticks.last().unwrap().iter().map(|(phase, _)| *phase).collect();
    (fleet, log, last)
}

#[test]
fn distances_smoothness_and_separation_match_the_hand_computed_flight() {
    let (_, log, phases) = flown();
    let s = log.summary(&phases);
    let [cf1, cf2, cf3] = &s.drones[..] else { panic!("{s:?}") };
    // cf1: four 0.1 m steps while flying, then a 0.02 m drift while holding.
    assert!(close(cf1.flying_distance_m, 0.4) && close(cf1.distance_m, 0.42), "{cf1:?}");
    assert!(close(cf1.smoothness.unwrap(), 0.0), "a straight line is smooth");
    // cf2: v = (0, 1), (0, 1), (−1, 0), (−1, 0) m/s: one turn of ‖Δv‖/‖v‖ = √2 over T = 4.
    assert!(close(cf2.flying_distance_m, 0.4) && close(cf2.distance_m, 0.4), "{cf2:?}");
    assert!(close(cf2.smoothness.unwrap(), 2f64.sqrt() / 4.0), "{cf2:?}");
    assert!(close(s.mean_smoothness.unwrap(), 2f64.sqrt() / 8.0));
    assert!(close(s.mean_flying_distance_m.unwrap(), 0.4));
    // Closest while both airborne: the landing tick, (−0.6, −0.98) and (0.8, −0.8).
    let least = 1.4f64.hypot(0.18);
    assert!(close(s.min_separation_m.unwrap(), least), "{s:?}");
    assert!(close(cf1.min_separation_m.unwrap(), least) && close(cf2.min_separation_m.unwrap(), least));
    assert_eq!(s.collisions, 0);
    assert!(close(s.duration_s, 0.8));
    assert_eq!(cf3.min_separation_m, None);
    assert_eq!(cf1.final_position, Some([-0.6, -0.98, 0.03]));
    // Trajectories: from the takeoff to the tick it was seen down.
    assert_eq!(log.trajectory(0).len(), 8);
    assert_eq!(log.trajectory(0)[0], Vec2::new(-1.0, -1.0));
    assert!(log.trajectory(2).is_empty());
}

#[test]
fn arrival_landing_and_outcome_come_from_the_phases() {
    let (_, log, phases) = flown();
    let s = log.summary(&phases);
    let outcomes: Vec<_> = s.drones.iter().map(|d| (d.outcome.as_str(), d.arrived, d.landed)).collect();
    assert_eq!(
        outcomes,
        [("landed", true, true), ("landed short of its goal", false, true), ("disabled", false, false)]
    );
    assert_eq!((s.arrived, s.landed), (1, 2));
    assert!(!s.drones[2].enabled);
    // How other endings read.
    let ended = |phase| log.summary(&[phase, Done, Connecting]).drones[0].outcome.clone();
    assert_eq!(ended(Refused(Refusal::NotAtStart(0.3217))), "refused: not at its start (0.32 m)");
    assert_eq!(ended(LinkLost), "link lost in flight");
    assert_eq!(ended(LandTimeout), "landing timed out");
    assert_eq!(ended(Flying), "still flying");
    assert_eq!(ended(Ready), "ended while ready");
    assert!(!log.summary(&[LandTimeout, Done, Connecting]).drones[0].landed);
}

#[test]
fn a_contact_counts_once_while_it_lasts_and_again_after_separating() {
    let fleet = fleet();
    let mut fleet3 = fleet.clone();
    fleet3.drones[2].enabled = true;
    let mut log = FlightLog::new(&fleet3);
    // cf1 hovers at the origin; cf2 comes and goes along x; cf3 sits on the ground beside
    // cf1, closer than anyone, and counts for nothing.
    let xs = [0.5, 0.15, 0.1, 0.19, 0.3, 0.15, 0.5];
    let ticks: Vec<_> = xs
        .iter()
        .map(|&x| vec![(Flying, Some((0.0, 0.0))), (Flying, Some((x, 0.0))), (Ready, Some((0.0, 0.05)))])
        .collect();
    fly(&mut log, &ticks);
    let s = log.summary(&[Flying, Flying, Ready]);
    assert_eq!(s.collisions, 2);
    assert!(close(s.min_separation_m.unwrap(), 0.1));
    assert_eq!(s.drones[2].min_separation_m, None);
    // Landing ends a contact: a pair that touches again after one was on the ground counts.
    let mut log = FlightLog::new(&fleet3);
    let on = |p: Phase| vec![(Flying, Some((0.0, 0.0))), (p, Some((0.1, 0.0))), UNSEEN];
    fly(&mut log, &[on(Flying), on(Flying), on(Ready), on(TakingOff)]);
    assert_eq!(log.summary(&[Flying, TakingOff, Connecting]).collisions, 2);
}

#[test]
fn a_hover_while_flying_is_not_a_turn() {
    let mut log = FlightLog::new(&fleet());
    // +x at 1 m/s, a hold jittering by a millimetre, then +x again: ξ stays 0, and the
    // hover's steps are not steps of motion.
    let path = [(0.0, 0.0), (0.1, 0.0), (0.2, 0.0), (0.201, 0.001), (0.2, 0.0), (0.3, 0.0), (0.4, 0.0)];
    let ticks: Vec<_> = path.iter().map(|&p| vec![(Flying, Some(p)), UNSEEN, UNSEEN]).collect();
    fly(&mut log, &ticks);
    let d = &log.summary(&[Flying, Connecting, Connecting]).drones[0];
    assert!(close(d.smoothness.unwrap(), 0.0), "{d:?}");
    assert!(close(d.flying_distance_m, 0.4 + 2.0 * 2f64.sqrt() * 0.001), "{d:?}");
}

#[test]
fn the_summary_serialises_with_every_figure_and_reads_back() {
    let (_, log, phases) = flown();
    let mut s = log.summary(&phases);
    s.recording = Some("flights/test.mcap".to_owned());
    let v = serde_json::to_value(&s).unwrap();
    let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
    for k in [
        "duration_s",
        "drones",
        "arrived",
        "landed",
        "collisions",
        "min_separation_m",
        "mean_flying_distance_m",
        "mean_smoothness",
        "recording",
    ] {
        assert!(keys.contains(&k), "{k} missing from {keys:?}");
    }
    let cf1 = &v["drones"][0];
    assert_eq!((cf1["name"].as_str(), cf1["outcome"].as_str()), (Some("cf1"), Some("landed")));
    assert_eq!(cf1["final_position"].as_array().map(Vec::len), Some(3));
    assert!(v["drones"][2]["smoothness"].is_null());
    let back: Summary = serde_json::from_str(&serde_json::to_string_pretty(&s).unwrap()).unwrap();
    assert_eq!((back.arrived, back.landed, back.collisions), (1, 2, 0));
    assert_eq!(back.recording, s.recording);
    assert!(close(back.drones[1].smoothness.unwrap(), 2f64.sqrt() / 4.0));
    assert_eq!(
        back.drones.iter().map(|d| &d.outcome).collect::<Vec<_>>(),
        s.drones.iter().map(|d| &d.outcome).collect::<Vec<_>>()
    );
}

#[test]
fn the_summary_prints_a_line_per_drone_and_the_totals() {
    let (_, log, phases) = flown();
    let mut s = log.summary(&phases);
    s.recording = Some("flights/test.mcap".to_owned());
    let text = s.to_string();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "flight of 0.8 s: 1/2 arrived, 2/2 landed, 0 collisions, min separation 1.41 m");
    assert_eq!(
        lines[1],
        "  cf1  landed                    arrived      0.42 m (0.40 m flying)  ξ 0.000  sep 1.41 m"
    );
    assert_eq!(
        lines[2],
        "  cf2  landed short of its goal  not arrived  0.40 m (0.40 m flying)  ξ 0.354  sep 1.41 m"
    );
    assert_eq!(lines[3], "  cf3  disabled");
    assert_eq!(lines[4], "  mean flying distance 0.40 m, mean smoothness ξ 0.177");
    assert_eq!(lines[5], "  recording: flights/test.mcap");
}

#[test]
fn the_plot_shows_the_arena_its_fence_and_a_path_a_start_and_goals_per_enabled_drone() {
    let (fleet, log, _) = flown();
    let t = log.trajectories(&fleet);
    assert_eq!(t.arena, (fleet.arena.min, fleet.arena.max));
    assert_eq!(t.fence, crate::Geofence::of(&fleet));
    assert_eq!(t.obstacles, &fleet.arena.obstacles[..]);
    let indices: Vec<usize> = t.drones.iter().map(|d| d.index).collect();
    assert_eq!(indices, [0, 1], "cf3 is disabled and left out; each keeps its fleet index");
    for d in &t.drones {
        let drone = &fleet.drones[d.index];
        assert_eq!((d.name, d.start, d.goals), (&drone.name[..], drone.start, &drone.legs[..]));
        assert!(!d.path.is_empty() && d.path == log.trajectory(d.index), "{}'s path", d.name);
    }
    assert_eq!(t.title, "2 drones · 0.8 s · 1/2 arrived · 0 collisions · min separation 1.41 m");
}

#[test]
fn a_drone_the_operator_redirects_arrives_at_the_operators_goal() {
    let fleet = fleet();
    let mut log = FlightLog::new(&fleet);
    let mut legs = [0, 0, 0];
    let tick = |log: &mut FlightLog, t: f64, phase: Phase, x: f64, legs: &[usize]| {
        let positions = [Some(Vec3::new(x, -1.0, 1.0)), None, None];
        log.observe(t, &positions, &[phase, Connecting, Connecting], legs);
    };
    tick(&mut log, 0.0, Flying, -1.0, &legs);
    tick(&mut log, 0.1, Holding, -0.9, &legs);
    assert!(log.summary(&[Holding, Connecting, Connecting]).drones[0].arrived);
    // Sent on from its goal: a second leg, to (0.5, -1).
    log.redirected(0, 1, Vec2::new(0.5, -1.0));
    legs[0] = 1;
    tick(&mut log, 0.2, Flying, -0.5, &legs);
    let s = log.summary(&[Flying, Connecting, Connecting]);
    assert!(!s.drones[0].arrived, "not yet at the operator's goal");
    tick(&mut log, 0.3, Holding, 0.5, &legs);
    let s = log.summary(&[Holding, Connecting, Connecting]);
    assert!(s.drones[0].arrived);
    let goals: Vec<[f64; 2]> = s.drones[0].legs.iter().map(|l| l.goal).collect();
    assert_eq!(goals, [[1.0, 1.0], [0.5, -1.0]]);
    assert!(s.drones[0].legs[1].arrived_s.is_some_and(|t| close(t, 0.3)));
    log.redirected(9, 0, Vec2::zeros()); // not the fleet's: ignored
}

#[test]
fn a_scripts_waypoints_are_each_legs_goal_and_a_failsafe_says_why_a_drone_landed_short() {
    let fleet = fleet();
    let mut log = FlightLog::new(&fleet);
    let tick = |log: &mut FlightLog, t: f64, phase: Phase, x: f64, leg: usize| {
        let positions = [Some(Vec3::new(x, -1.0, 1.0)), None, None];
        log.observe(t, &positions, &[phase, Connecting, Connecting], &[leg, 0, 0]);
    };
    tick(&mut log, 0.0, Holding, -1.0, 0);
    for (leg, x) in [(1, -0.5), (2, 0.0)] {
        log.redirected(0, leg, Vec2::new(x, -1.0));
        tick(&mut log, f64::from(leg as u8), Holding, x, leg);
    }
    let goals: Vec<[f64; 2]> =
        log.summary(&[Holding, Connecting, Connecting]).drones[0].legs.iter().map(|l| l.goal).collect();
    assert_eq!(goals, [[1.0, 1.0], [-0.5, -1.0], [0.0, -1.0]], "each waypoint its leg's goal");
    // Sent on again, a failsafe lands it short of the goal: the outcome says why.
    log.redirected(0, 3, Vec2::new(0.5, -1.0));
    tick(&mut log, 3.0, Flying, 0.2, 3);
    let land = crate::FlightEvent::Safety(crate::SafetyEvent::Land {
        drone: 0,
        reason: crate::LandReason::PoseLost,
    });
    log.note(&land);
    log.note(&crate::FlightEvent::Command(crate::OperatorCommand::Land { drone: 0 })); // the first reason counts
    let s = log.summary(&[Phase::Done, Connecting, Connecting]);
    assert_eq!(s.drones[0].outcome, "landed short of its goal: pose lost");
}
