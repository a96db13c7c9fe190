//! The planner tick flown tick by tick in virtual time: whole flights, and every safety
//! verdict reached through the tick.

mod support;

use rpf_planner::method::Info;
use rpf_planner::{Command, Method, Orca, Params, Situation, Vec2};
use rpf_station::{Action, HoldReason, LandReason, Phase, SafetyEvent, Vec3, method_with_policy};
use support::{LoopHarness, six};

/// A method the test steers: the wrapped planner, or a fixed velocity, or NaN.
struct Scripted {
    inner: Orca,
    velocity: Option<Vec2>,
    calls: Vec<(Vec2, usize)>,
}

impl Scripted {
    fn new() -> Self {
        Scripted { inner: Orca::default(), velocity: None, calls: Vec::new() }
    }
}

impl Method for Scripted {
    fn plan(&mut self, params: &Params, s: &Situation<'_>) -> Command {
        self.calls.push((s.me.position, s.others.len()));
        match self.velocity {
            None => self.inner.plan(params, s),
            Some(velocity) => {
                Command { velocity, heading: velocity.y.atan2(velocity.x), info: Info::default() }
            }
        }
    }
}

fn flying_six() -> LoopHarness<Scripted> {
    let mut f = LoopHarness::new(six("orca"), Scripted::new());
    f.take_off();
    f.run_until(1.0, |_| false);
    f
}

fn all_holding<M>(f: &LoopHarness<M>) -> bool {
    f.missions.iter().all(|m| m.phase() == Phase::Holding)
}

/// The station's default planner, the product's `rpf` with the shipped policy. (ORCA, with
/// RVO2's reciprocity, deadlocks in this exactly symmetric room around the lamp stand:
/// docs/rpf.md, "Motion".)
#[test]
fn six_drones_reach_their_goals_without_coming_closer_than_2r_and_land() {
    let fleet = six("rpf");
    let policy = rpf_policy::policy_for(fleet.planner.method, &fleet.planner.policy).unwrap();
    assert!(policy.is_some(), "rpf flies a policy");
    let method = method_with_policy(&fleet.planner, policy).unwrap();
    let r = fleet.planner.params.safety_radius;
    let mut f = LoopHarness::new(fleet, method);
    f.take_off();
    assert!(f.run_until(60.0, all_holding), "not all arrived: {:?}", f.phases());
    for i in 0..6 {
        assert!(f.to_goal(i) < r, "drone {i} is {} m from its goal", f.to_goal(i));
        assert!(matches!(f.action(i), Action::Fly(s) if s.position.z == 1.0), "{:?}", f.action(i));
    }
    assert!(f.min_separation >= 2.0 * r, "two drones came within {} m", f.min_separation);
    assert!(f.events.is_empty(), "{:?}", f.events);
    // Arrived drones hold still until the fleet lands them.
    let held = f.positions.clone();
    f.run_until(2.0, |_| false);
    assert_eq!(f.positions, held);
    let now = f.now;
    f.missions.iter_mut().for_each(|m| m.land(now, 1.0));
    assert!(f.run_until(10.0, |f| f.missions.iter().all(|m| m.phase() == Phase::Done)), "{:?}", f.phases());
    assert!((0..6).all(|i| f.action(i) == Action::Idle));
}

#[test]
fn only_flying_drones_are_planned_and_every_tracked_drone_is_a_neighbour() {
    let mut f = LoopHarness::new(six("orca"), Scripted::new());
    f.go = false;
    assert!(f.run_until(2.0, |f| f.missions.iter().all(|m| m.phase() == Phase::Ready)));
    f.step();
    assert!(f.planning.method_mut().calls.is_empty(), "drones on the ground were planned");
    assert!((0..6).all(|i| f.action(i) == Action::Idle));
    f.go = true;
    f.take_off();
    f.missions[2].handle_input(f.now, rpf_station::MissionInput::LinkLost);
    f.linked[2] = false;
    let now = f.now;
    f.missions[3].land(now, 1.0);
    f.step();
    f.planning.method_mut().calls.clear();
    f.step();
    assert_eq!(f.missions[2].phase(), Phase::LinkLost);
    assert!(matches!(f.missions[3].phase(), Phase::Disarming | Phase::Done));
    let calls = std::mem::take(&mut f.planning.method_mut().calls);
    let planned: Vec<Vec2> = calls.iter().map(|c| c.0).collect();
    let expected: Vec<Vec2> = [0, 1, 4, 5].iter().map(|&i| f.fleet.drones[i].start).collect();
    assert_eq!(planned.len(), 4, "{calls:?}");
    for (p, e) in planned.iter().zip(&expected) {
        assert!((p - e).norm() < 0.2, "planned {p} for a drone starting at {e}");
    }
    assert!(calls.iter().all(|c| c.1 == 5), "each saw the five others: {calls:?}");
    for i in [2, 3] {
        assert_eq!(f.action(i), Action::Idle);
        assert_eq!(f.planning.gains()[i], None);
    }
}

#[test]
fn a_stale_pose_holds_then_lands_in_place() {
    let mut f = flying_six();
    let safety = f.fleet.safety.clone();
    let Action::Fly(last) = f.action(0) else { panic!("{:?}", f.action(0)) };
    f.tracked[0] = false;
    let seen = f.now;
    assert!(f.run_until(1.0, |f| !matches!(f.action(0), Action::Fly(_))));
    assert_eq!(f.action(0), Action::Hold(last, HoldReason::PoseStale));
    assert!(f.now - seen > safety.pose_stale_s && f.now - seen <= safety.pose_stale_s + f.dt + 1e-9);
    assert!(f.last_events().contains(&SafetyEvent::Hold { drone: 0, reason: HoldReason::PoseStale }));
    assert!(matches!(f.action(1), Action::Fly(_)), "the others fly on");
    assert!(f.run_until(2.0, |f| !matches!(f.action(0), Action::Hold(..))));
    assert_eq!(f.action(0), Action::Land(LandReason::PoseLost));
    assert!(f.now - seen > safety.pose_lost_s && f.now - seen <= safety.pose_lost_s + f.dt + 1e-9);
    assert_eq!(f.missions[0].phase(), Phase::Landing);
    assert!(f.last_events().contains(&SafetyEvent::Land { drone: 0, reason: LandReason::PoseLost }));
    // Latched: the landing goes on, and without poses it ends by its duration.
    f.step();
    assert_eq!(f.action(0), Action::Idle);
    assert!(f.run_until(10.0, |f| f.missions[0].phase() == Phase::Done), "{:?}", f.phases());
}

#[test]
fn a_drone_or_a_setpoint_outside_the_geofence_lands() {
    // The six-drone arena is ±2 m with the default 0.2 m margin: the fence is ±1.8 m.
    let mut f = flying_six();
    f.positions[0] = Vec3::new(1.85, 0.0, 1.0);
    f.step();
    assert_eq!(f.action(0), Action::Land(LandReason::Geofence));
    assert_eq!(f.missions[0].phase(), Phase::Landing);
    assert!(f.last_events().contains(&SafetyEvent::Land { drone: 0, reason: LandReason::Geofence }));
    assert!(matches!(f.action(1), Action::Fly(_)));
    // Inside, but the planned step would leave: 1.78 + 0.5 m/s × 0.1 s = 1.83 m.
    let mut f = flying_six();
    f.positions[1] = Vec3::new(1.78, 0.5, 1.0);
    f.planning.method_mut().velocity = Some(Vec2::new(0.5, 0.0));
    f.step();
    assert_eq!(f.action(1), Action::Land(LandReason::Geofence));
    assert!(matches!(f.action(0), Action::Fly(_)), "{:?}", f.action(0));
}

/// The station gives its planner the net at the geofence widened by r, so the safety layer
/// under rpf (which keeps r + 0.05 m from any surface) stops a drone pressed at the net
/// 0.05 m inside the fence. With the border at the net itself it let the drone on to 1.85 m,
/// past the fence at 1.8 m, and the geofence landed it (the soak did: docs/rpf.md).
#[test]
fn the_safety_layer_stops_a_drone_pressed_at_the_net_inside_the_fence() {
    let mut fleet = six("orca");
    fleet.planner.lookahead_s = 0.1;
    let shield = rpf_station::planning::station_rpf_options(0.1).shield;
    let mut f = LoopHarness::new(fleet, rpf_planner::Shielded::new(Scripted::new(), shield).unwrap());
    f.take_off();
    f.run_until(1.0, |_| false);
    f.positions[1] = Vec3::new(1.5, 0.5, 1.0);
    f.planning.method_mut().inner_mut().velocity = Some(Vec2::new(0.5, 0.0));
    let landed = f.run_until(10.0, |f| f.missions[1].phase() != Phase::Flying);
    assert!(!landed, "{:?} at {:?}", f.missions[1].phase(), f.positions[1]);
    let x = f.positions[1].x;
    assert!(x > 1.7 && x <= 1.75 + 1e-9, "stopped at x = {x}");
}

#[test]
fn a_setpoints_lead_is_pulled_inside_the_fence_while_the_next_step_stays_inside() {
    // With the default half-second lead, a drone 0.2 m inside the fence heading out at
    // 0.5 m/s has its setpoint 0.25 m ahead, beyond the fence; one tick takes it only
    // 0.05 m. The setpoint is clamped to the fence and the drone flies on.
    let mut fleet = six("orca");
    fleet.planner.lookahead_s = 0.5;
    let mut f = LoopHarness::new(fleet, Scripted::new());
    f.take_off();
    f.run_until(1.0, |_| false);
    f.positions[1] = Vec3::new(1.6, 0.5, 1.0);
    f.planning.method_mut().velocity = Some(Vec2::new(0.5, 0.0));
    let seen = f.positions[0];
    f.step();
    let Action::Fly(s) = f.action(1) else { panic!("{:?}", f.action(1)) };
    assert!((s.position.x - 1.8).abs() < 1e-12 && (s.position.y - 0.5).abs() < 1e-12, "{s:?}");
    // Away from the fence the lead is the whole half second.
    let Action::Fly(s0) = f.action(0) else { panic!("{:?}", f.action(0)) };
    assert!(((s0.position.xy() - seen.xy()).norm() - 0.25).abs() < 1e-9, "{s0:?} from {seen:?}");
}

#[test]
fn non_finite_planner_output_holds_the_last_setpoint() {
    let mut f = flying_six();
    let before: Vec<_> = (0..6).map(|i| *f.action(i).setpoint().unwrap()).collect();
    f.planning.method_mut().velocity = Some(Vec2::new(f64::NAN, 0.0));
    f.step();
    for (i, last) in before.iter().enumerate() {
        assert_eq!(f.action(i), Action::Hold(*last, HoldReason::NonFinite));
        assert!(f.last_events().contains(&SafetyEvent::Hold { drone: i, reason: HoldReason::NonFinite }));
    }
    assert_eq!(f.positions, before.iter().map(|s| s.position).collect::<Vec<_>>());
    f.planning.method_mut().velocity = None;
    f.step();
    assert!((0..6).all(|i| matches!(f.action(i), Action::Fly(_))));
}

#[test]
fn a_pair_closer_than_2r_is_reported_and_holds() {
    let mut f = flying_six();
    let last = [0, 3].map(|i| *f.action(i).setpoint().unwrap());
    let p = f.positions[0];
    f.positions[3] = p + Vec3::new(0.0, 0.15, 0.0);
    f.step();
    let close = f.last_events().into_iter().find_map(|e| match e {
        SafetyEvent::Separation { a: 0, b: 3, distance } => Some(distance),
        _ => None,
    });
    assert!(close.is_some_and(|d| (d - 0.15).abs() < 1e-9), "{:?}", f.last_events());
    for (i, last) in [0, 3].into_iter().zip(last) {
        assert_eq!(f.action(i), Action::Hold(last, HoldReason::Separation));
        assert!(f.last_events().contains(&SafetyEvent::Hold { drone: i, reason: HoldReason::Separation }));
    }
    assert!([1, 2, 4, 5].iter().all(|&i| matches!(f.action(i), Action::Fly(_))));
}

#[test]
fn a_low_battery_warns_and_a_critical_one_lands() {
    let mut f = flying_six();
    f.batteries[2] = Some(3.75);
    f.step();
    assert!(matches!(f.action(2), Action::Fly(_)));
    assert!(f.last_events().contains(&SafetyEvent::BatteryLow { drone: 2, volts: 3.75 }));
    f.batteries[2] = Some(3.6);
    f.step();
    assert_eq!(f.action(2), Action::Land(LandReason::BatteryCritical));
    assert_eq!(f.missions[2].phase(), Phase::Landing);
    assert!(f.run_until(5.0, |f| f.missions[2].phase() == Phase::Done), "{:?}", f.phases());
    assert!(matches!(f.action(1), Action::Fly(_)));
}

/// Drone 0 crosses the arena along y = 0; drone 1 hovers just off its path, at (0, 0.05).
fn crossing(method: &str) -> rpf_station::Fleet {
    let mut fleet = six(method);
    fleet.arena.obstacles.clear();
    fleet.drones.truncate(2);
    fleet.drones[0].start = Vec2::new(-1.4, 0.0);
    fleet.drones[0].legs = vec![Vec2::new(1.4, 0.0)];
    fleet.drones[1].start = Vec2::new(0.0, 0.05);
    fleet.drones[1].legs = vec![Vec2::new(0.0, 0.05)];
    fleet
}

/// Flies `crossing`, the hovering drone's link lost right after takeoff and, if `seen`,
/// its last pose known (else Motive never saw it: the control case). Returns the flyer's
/// closest approach to the lost drone and whether it arrived.
fn fly_past_a_lost_link(method: &str, seen: bool, occluded: bool) -> (f64, bool) {
    let fleet = crossing(method);
    let policy = rpf_policy::policy_for(fleet.planner.method, &fleet.planner.policy).unwrap();
    let planner = method_with_policy(&fleet.planner, policy).unwrap();
    let mut f = LoopHarness::new(fleet, planner);
    f.take_off();
    f.missions[1].handle_input(f.now, rpf_station::MissionInput::LinkLost);
    f.linked[1] = false;
    f.tracked[1] = !occluded;
    if !seen {
        // A fresh store without drone 1: as if Motive had never reported it.
        f.poses = rpf_station::PoseStore::new(2, &f.fleet.safety);
        f.tracked[1] = false;
    }
    let mut closest = f64::INFINITY;
    let arrived = f.run_until(30.0, |f| {
        assert_eq!(f.action(1), Action::Idle, "a drone without link gets nothing");
        assert!(
            f.planning.events().iter().all(|e| !matches!(
                e,
                SafetyEvent::Hold { drone: 1, .. } | SafetyEvent::Land { drone: 1, .. }
            )),
            "no verdict is reported for a drone the station cannot command"
        );
        closest = closest.min((f.positions[0].xy() - f.positions[1].xy()).norm());
        f.missions[0].phase() == Phase::Holding
    });
    (closest, arrived)
}

#[test]
fn a_drone_with_a_lost_link_stays_a_neighbour_the_others_avoid() {
    let two_r = 2.0 * six("apf").planner.params.safety_radius;
    for method in ["apf", "orca"] {
        // Tracked or occluded since (its last pose stands), the flyer goes around it.
        for occluded in [false, true] {
            let (closest, arrived) = fly_past_a_lost_link(method, true, occluded);
            assert!(closest >= two_r && arrived, "{method}, occluded {occluded}: {closest} m, {arrived}");
        }
        // The control: a drone the snapshot lacks is flown through.
        let (closest, _) = fly_past_a_lost_link(method, false, false);
        assert!(closest < two_r, "{method}: the path does not cross the lost drone ({closest} m)");
    }
}

#[test]
fn the_yaw_a_drone_had_when_it_began_to_stream_is_held() {
    let mut f = LoopHarness::new(six("orca"), Scripted::new());
    f.yaws[0] = Some(0.7);
    f.take_off();
    f.yaws[0] = Some(1.2);
    f.run_until(1.0, |_| false);
    assert!((f.action(0).setpoint().unwrap().yaw - 0.7).abs() < 1e-12, "{:?}", f.action(0));
    assert_eq!(f.action(1).setpoint().unwrap().yaw, 0.0, "no orientation streamed: yaw 0");
}

#[test]
fn a_critical_battery_during_the_takeoff_lands() {
    let mut f = LoopHarness::new(six("orca"), Scripted::new());
    f.go = false;
    assert!(f.run_until(2.0, |f| f.missions.iter().all(|m| m.phase() == Phase::Ready)));
    f.batteries[4] = Some(3.6);
    f.go = true;
    f.step();
    assert_eq!(f.action(4), Action::Land(LandReason::BatteryCritical));
    assert_eq!(f.missions[4].phase(), Phase::Landing);
    assert_eq!(f.missions[5].phase(), Phase::TakingOff);
    assert_eq!(f.action(5), Action::Idle, "the high-level commander flies the takeoff");
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(48))]

    /// Wherever Motive sees the drones, a flown setpoint is at most one step (v / rate)
    /// ahead of the drone, at its flight altitude; a held one repeats the last setpoint, or,
    /// stopped before it closes on another, is where the drone is.
    #[test]
    fn setpoints_are_one_step_ahead_at_flight_altitude(
        xy in proptest::collection::vec((-1.7f64..1.7, -1.7f64..1.7, 0.7f64..1.3), 6)
    ) {
        let mut f = flying_six();
        let last: Vec<_> = (0..6).map(|i| *f.action(i).setpoint().unwrap()).collect();
        for (p, (x, y, z)) in f.positions.iter_mut().zip(&xy) {
            *p = Vec3::new(*x, *y, *z);
        }
        let seen = f.positions.clone();
        f.step();
        let params = f.fleet.planner.params;
        let step = params.speed / f.fleet.planner.rate_hz;
        for i in 0..6 {
            match f.action(i) {
                Action::Fly(s) => {
                    // ORCA computes in f32 and solves its linear programs iteratively: its
                    // velocities overshoot v by up to a few parts in 10⁵ (seen: 2.8e-6 and
                    // 3.6e-5), i.e. micrometres per step.
                    let ahead = (s.position.xy() - seen[i].xy()).norm();
                    proptest::prop_assert!(ahead <= step * (1.0 + 1e-4), "{} m ahead", ahead);
                    proptest::prop_assert_eq!(s.position.z, f.fleet.drones[i].takeoff_height);
                }
                // Stopped before closing on another: where Motive sees it, at altitude.
                Action::Hold(s, HoldReason::Closing) => {
                    let here = Vec3::new(seen[i].x, seen[i].y, f.fleet.drones[i].takeoff_height);
                    proptest::prop_assert_eq!(s.position, here);
                }
                Action::Hold(s, _) => proptest::prop_assert_eq!(s, last[i]),
                Action::Land(_) => proptest::prop_assert_eq!(f.missions[i].phase(), Phase::Landing),
                Action::Idle => proptest::prop_assert!(false, "drone {} got nothing", i),
            }
        }
    }
}

#[test]
fn the_snapshot_takes_the_latest_pose_of_each_drone() {
    let mut f = flying_six();
    f.before_tick();
    // Two more Motive frames arrive before the tick runs: only the newest counts.
    let now = f.now;
    for (k, x) in [(1, 0.3), (2, 0.4)] {
        let pose = rpf_station::Pose {
            time: now + 0.01 * f64::from(k),
            position: Vec3::new(x, 1.0, 1.0),
            orientation: None,
        };
        f.poses.handle_pose(0, pose).unwrap();
    }
    f.tick();
    let s = f.action(0).setpoint().copied().unwrap();
    let step = f.fleet.planner.params.speed / f.fleet.planner.rate_hz;
    assert!((s.position.xy() - Vec2::new(0.4, 1.0)).norm() <= step * (1.0 + 1e-6), "{s:?}");
    assert!(f.planning.method_mut().calls.iter().any(|c| c.0 == Vec2::new(0.4, 1.0)));
}

/// The station plans over the fleet file's map: in the two-room lab, a drone whose goal is
/// across the wall has a way through the door (`Planning::way`, what the live view draws),
/// and that way ends at its goal.
#[test]
fn a_drone_across_a_wall_has_a_way_through_the_door_to_its_goal() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/fleets/two-rooms.toml");
    let fleet = rpf_fleet::Fleet::load(&path).unwrap();
    let policy = rpf_policy::policy_for(fleet.planner.method, &fleet.planner.policy).unwrap();
    let method = method_with_policy(&fleet.planner, policy).unwrap();
    let mut f = LoopHarness::new(fleet, method);
    assert!((0..f.fleet.drones.len()).all(|i| f.planning.way(i).is_empty()), "a way before any tick");
    f.take_off();
    f.run_until(3.0, |_| false);
    let mut through_door = 0;
    for (i, d) in f.fleet.drones.iter().enumerate() {
        let way = f.planning.way(i);
        let Some(end) = way.last() else { panic!("{}: no way", d.name) };
        assert!(
            (end - d.legs[0]).norm() < 1e-9,
            "{}: the way ends at {end:?}, not its goal {:?}",
            d.name,
            d.legs[0]
        );
        // The goals are across the wall at x = 0: a way of more than its goal has its
        // turning point at the wall (the door).
        if way.len() >= 2 {
            assert!(
                way[..way.len() - 1].iter().any(|w| w.x.abs() < 0.6),
                "{}: no waypoint at the wall: {way:?}",
                d.name
            );
            through_door += 1;
        }
    }
    // Only a drone that sees its goal through the door flies straight at it.
    assert!(through_door >= 4, "{through_door} of 6 drones have a way round the wall");
}
