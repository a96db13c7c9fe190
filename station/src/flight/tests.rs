//! The flight's fleet-wide decisions in virtual time, with ideal drones.

use super::*;
use crate::mission::{MissionCommand, MissionInput};
use crate::pose_store::Vec3;
use crate::preflight::{DroneStatus, SupervisorState};
use crate::safety::{HoldReason, LandReason};
use crate::testkit::BASE as FILE;

/// The unit tests' fleet with three parallel lanes 1 m apart, neighbours seen
/// within 0.8 m and no obstacle, so the fixed-gain
/// APF the tests plan with never meets its symmetric deadlocks: these tests are about
/// the fleet's decisions, not the planner.
pub(super) fn lanes() -> String {
    FILE.replace("obstacles = [{ shape = \"circle\", center = [0.0, 0.0], radius = 0.3 }]\n", "")
        .replace("goal = [1.0, 1.0]", "goal = [-1.0, 1.0]")
        .replace("start = [0.0, -1.5]", "start = [0.0, -1.0]")
        .replace("goal = [0.0, 1.5]", "goal = [0.0, 1.0]")
        .replace("method = \"apf\"", "method = \"apf\"\ndetection_range = 0.8")
        .replacen(
            "goal = [-1.0, 1.0]\n\n[[drone]]\nname = \"cf3\"",
            "goal = [1.0, 1.0]\n\n[[drone]]\nname = \"cf3\"",
            1,
        )
}

pub(super) fn edit(from: &str, to: &str) -> String {
    let base = lanes();
    assert!(base.contains(from));
    base.replacen(from, to, 1)
}

/// Drones that do at once what they are told: setpoints are reached by the next tick,
/// takeoffs and landings move at their commanded rate. Motive sees them exactly.
pub(super) struct Ideal {
    pub(super) flight: Flight,
    pub(super) at: Vec<Vec3>,
    climb: Vec<Option<(f64, f64)>>, // target height, rate m/s
    pub(super) sent: Vec<(usize, LinkCommand)>,
    pub(super) now: f64,
    answer: bool,
    /// Drones held at a place whatever they are told (a gust, a drone fighting wind).
    pub(super) pin: Vec<Option<Vec3>>,
    /// Drones Motive does not see this tick.
    hidden: Vec<bool>,
    /// Each drone's battery, V, in the telemetry it sends every tick.
    battery: Vec<f64>,
    /// The drones position themselves (`source = "onboard"`): their estimates come as
    /// [`LinkReport::Pose`], and Motive's frames must change nothing.
    onboard: bool,
    /// Ticks left, per drone, of a filter still settling after its reset: its estimate is
    /// the origin and its variances high.
    settling: Vec<u32>,
}

impl Ideal {
    pub(super) fn new(text: &str) -> Self {
        Self::planned(text, |fleet| Planning::new(fleet, None).expect("apf"))
    }

    /// Flown by the planning `plan` makes of the fleet.
    fn planned(text: &str, plan: impl FnOnce(&Fleet) -> Planning) -> Self {
        let mut fleet = crate::check_str(text, "t.toml").fleet.expect("valid");
        // Ideal drones reach each setpoint by the next tick: lead by one tick only.
        fleet.planner.lookahead_s = 0.0;
        let planning = plan(&fleet);
        let at = fleet.drones.iter().map(|d| Vec3::new(d.start.x, d.start.y, 0.03)).collect();
        let n = fleet.drones.len();
        Ideal {
            flight: Flight::new(&fleet, planning, 0.0),
            at,
            climb: vec![None; n],
            sent: vec![],
            now: 0.0,
            answer: true,
            pin: vec![None; n],
            hidden: vec![false; n],
            battery: vec![4.1; n],
            onboard: fleet.mocap.onboard(),
            settling: vec![0; n],
        }
    }

    /// One 10 Hz tick: the drones answer the commands, Motive streams, the flight ticks.
    pub(super) fn step(&mut self) {
        self.now += 0.1;
        let now = self.now;
        // A drone told to land this tick ignores the setpoint of the same tick, as the
        // runtime's drone task does once it has sent the notify-stop.
        let mut landing = vec![false; self.at.len()];
        while let Some((i, c)) = self.flight.poll_command() {
            self.sent.push((i, c));
            let input = match c {
                LinkCommand::Mission(MissionCommand::Connect) => Some(MissionInput::Connected),
                LinkCommand::Mission(MissionCommand::Configure) => {
                    self.settling[i] = 5;
                    Some(MissionInput::Configured)
                }
                LinkCommand::Mission(MissionCommand::Arm) => Some(MissionInput::Armed),
                LinkCommand::Mission(MissionCommand::Disarm) => Some(MissionInput::Disarmed),
                LinkCommand::Mission(MissionCommand::Takeoff { height, duration }) => {
                    self.climb[i] = Some((height, height / duration.as_secs_f64()));
                    None
                }
                LinkCommand::Mission(MissionCommand::Land { duration }) => {
                    self.climb[i] = Some((0.03, self.at[i].z / duration.as_secs_f64()));
                    landing[i] = true;
                    None
                }
                _ => None,
            };
            if let (Some(input), true) = (input, self.answer) {
                self.flight.handle_link(now, i, LinkReport::Input(input));
            }
        }
        for (i, landing) in landing.into_iter().enumerate() {
            if let Some((target, rate)) = self.climb[i] {
                let dz = (target - self.at[i].z).clamp(-rate * 0.1, rate * 0.1);
                self.at[i].z += dz;
            }
            if let Some(s) = self.flight.actions().get(i).and_then(|a| a.setpoint()).filter(|_| !landing) {
                self.climb[i] = None;
                self.at[i] = s.position;
            }
            if let Some(p) = self.pin[i] {
                self.at[i] = p;
            }
        }
        let names: Vec<String> = (1..=self.at.len()).map(|k| format!("cf{k}")).collect();
        let bodies: Vec<BodySample> = self
            .at
            .iter()
            .zip(&names)
            .enumerate()
            .filter(|(i, _)| !self.hidden[*i])
            .map(|(i, (p, name))| BodySample {
                id: i as i32 + 1,
                name: Some(name),
                position: [p.x as f32, p.y as f32, p.z as f32],
                orientation: [0.0, 0.0, 0.0, 1.0],
                valid: true,
            })
            .collect();
        self.flight.handle_frame(now, bodies);
        let forwarded = std::iter::from_fn(|| self.flight.poll_forward()).count();
        assert!(!self.onboard || forwarded == 0, "a fleet positioned on board forwards no pose");
        if self.answer {
            // Telemetry: a settled filter on the truth (or one settling on the origin after
            // its reset), a ready supervisor.
            for (i, at) in self.at.iter().enumerate() {
                let settling = self.settling[i] > 0;
                self.settling[i] = self.settling[i].saturating_sub(1);
                let estimate = if settling { Vec3::zeros() } else { *at };
                let status = DroneStatus {
                    battery_v: self.battery[i],
                    estimate,
                    position_variance_m2: [if settling { 1.0 } else { 1e-5 }; 3],
                    // Auto-armed (0x000E on the pad); flying while off the floor, as the
                    // firmware's flying bit says (its 2 s hysteresis left out here).
                    supervisor: SupervisorState {
                        flying: at.z > crate::mission::LANDED_HEIGHT,
                        ..SupervisorState::READY
                    },
                };
                self.flight.handle_link(now, i, LinkReport::Status(status));
                if self.onboard && !self.hidden[i] {
                    let position = [estimate.x as f32, estimate.y as f32, estimate.z as f32];
                    self.flight.handle_link(now, i, LinkReport::Pose(OnboardPose { position, yaw: 0.0 }));
                }
            }
        }
        self.flight.tick(now);
    }

    pub(super) fn events(&mut self) -> Vec<FlightEvent> {
        std::iter::from_fn(|| self.flight.poll_event()).map(|(_, e)| e).collect()
    }

    pub(super) fn phases(&self) -> Vec<Phase> {
        self.flight.missions().iter().map(Mission::phase).collect()
    }
}

#[test]
fn the_fleet_takes_off_together_flies_to_its_goals_and_lands() {
    let mut f = Ideal::new(&lanes());
    let mut events = vec![];
    for _ in 0..600 {
        f.step();
        events.extend(f.events());
        if f.flight.finished() {
            break;
        }
    }
    assert!(
        f.flight.finished(),
        "{:?} {:?} {:?} {:?}",
        f.phases(),
        f.at,
        f.flight.actions(),
        (0..3).map(|i| f.flight.goal_distance(i)).collect::<Vec<_>>()
    );
    assert_eq!(f.phases(), vec![Phase::Done; 3]);
    let takeoffs: Vec<_> = events.iter().filter(|e| matches!(e, FlightEvent::TakeOff { .. })).collect();
    assert_eq!(takeoffs, [&FlightEvent::TakeOff { drones: 3 }]);
    assert!(events.contains(&FlightEvent::LandArrived { drones: 3 }), "{events:?}");
    // Each drone went through every phase, in order, once.
    for i in 0..3 {
        let phases: Vec<Phase> = events
            .iter()
            .filter_map(|e| match e {
                FlightEvent::Phase { drone, phase } if *drone == i => Some(*phase),
                _ => None,
            })
            .collect();
        use Phase::*;
        assert_eq!(
            phases,
            [Configuring, AwaitingPose, Checking, TakingOff, Flying, Holding, Landing, Done],
            "auto-armed (0x000E): never sent an arming request, nor a disarm after landing"
        );
        // The gates' figures are reported as the drone is armed.
        let passed = events.iter().find_map(|e| match e {
            FlightEvent::Preflight { drone, passed } if *drone == i => Some(*passed),
            _ => None,
        });
        assert!(passed.is_some_and(|p| p.battery_v == 4.1 && p.estimate_off < 1e-9), "{passed:?}");
    }
    // The last command to each drone is its landing (the link's session sends the
    // notify-setpoint-stop before it); none is armed or disarmed.
    for i in 0..3 {
        let mine: Vec<_> = f.sent.iter().filter(|(d, _)| *d == i).map(|(_, c)| *c).collect();
        assert!(matches!(mine.last(), Some(LinkCommand::Mission(MissionCommand::Land { .. }))), "{mine:?}");
        let armed =
            |c: &LinkCommand| matches!(c, LinkCommand::Mission(MissionCommand::Arm | MissionCommand::Disarm));
        assert!(!mine.iter().any(armed), "{mine:?}");
    }
}

#[test]
fn a_refused_drone_stays_down_and_the_others_fly() {
    // cf2's pad is 0.5 m from where the file says it starts.
    let mut f = Ideal::new(&lanes());
    f.at[1].x += 0.5;
    for _ in 0..600 {
        f.step();
        if f.flight.finished() {
            break;
        }
    }
    let p = f.phases();
    assert_eq!((p[0], p[2]), (Phase::Done, Phase::Done));
    assert!(matches!(p[1], Phase::Refused(crate::Refusal::NotAtStart(d)) if (d - 0.5).abs() < 1e-3), "{p:?}");
    assert!(!f.sent.iter().any(|(d, c)| *d == 1 && *c == LinkCommand::Mission(MissionCommand::Arm)));
}

#[test]
fn a_stop_lands_everyone_and_a_second_one_stops_the_motors() {
    let mut f = Ideal::new(&lanes());
    while f.phases() != vec![Phase::Flying; 3] {
        f.step();
        assert!(f.now < 30.0, "never flying: {:?}", f.phases());
    }
    f.flight.stop(f.now);
    f.step();
    assert_eq!(f.phases(), vec![Phase::Landing; 3]);
    assert!(f.events().contains(&FlightEvent::Stop));
    assert!(f.flight.actions().iter().all(|a| a.setpoint().is_none()));
    f.flight.emergency_stop(f.now);
    let stops: Vec<_> = std::iter::from_fn(|| f.flight.poll_command()).collect();
    assert_eq!(stops, (0..3).map(|i| (i, LinkCommand::EmergencyStop)).collect::<Vec<_>>());
    assert!(f.flight.emergency() && !f.flight.finished(), "it waits for the drones' word");
    assert!(f.flight.actions().is_empty(), "nothing streams after an emergency stop");
    // cf1 confirms, cf2 reports it unconfirmed, cf3 says nothing: each is told as it is.
    let confirmed = StopReport::Confirmed { means: "the supervisor port", after_s: 0.1, locked: true };
    let unconfirmed = StopReport::Unconfirmed { supervisor_bits: 0x001E };
    f.flight.handle_link(f.now + 0.1, 0, LinkReport::Stop(confirmed));
    f.flight.handle_link(f.now + 0.9, 1, LinkReport::Stop(unconfirmed));
    f.flight.tick(f.now + 1.0);
    assert!(!f.flight.finished());
    f.flight.tick(f.now + crate::flight::STOP_WORD_WAIT_S);
    assert!(f.flight.finished());
    let words: Vec<_> = f
        .events()
        .into_iter()
        .filter(|e| matches!(e, FlightEvent::StopWord { .. } | FlightEvent::StopUnanswered { .. }))
        .collect();
    assert_eq!(
        words,
        [
            FlightEvent::StopWord { drone: 0, report: confirmed },
            FlightEvent::StopWord { drone: 1, report: unconfirmed },
            FlightEvent::StopUnanswered { drone: 2 },
        ]
    );
}

#[test]
fn a_stop_before_takeoff_cancels_and_a_disabled_drone_is_never_driven() {
    let text = edit("goal = [1.0, 1.0]\n", "goal = [1.0, 1.0]\nenabled = false\n");
    let mut f = Ideal::new(&text);
    f.answer = false; // the links never open
    f.step();
    assert!(f.sent.iter().all(|(d, _)| *d != 1), "{:?}", f.sent);
    assert_eq!(f.phases()[1], Phase::Refused(crate::Refusal::Cancelled));
    f.flight.stop(f.now);
    assert!(f.flight.finished());
}

#[test]
fn a_landing_that_outlasts_the_stop_wait_ends_in_an_emergency_stop() {
    let mut f = Ideal::new(&lanes());
    while f.phases() != vec![Phase::Flying; 3] {
        f.step();
    }
    f.flight.stop(f.now);
    // The drones ignore the landing: they stay where they are.
    f.climb = vec![None; 3];
    let start = f.now;
    let mut events = vec![];
    while !f.flight.finished() {
        f.flight.tick(f.now);
        f.now += 0.1;
        let bodies = (0..3).map(|i| BodySample {
            id: i as i32 + 1,
            name: None,
            position: [f.at[i].x as f32, f.at[i].y as f32, 1.0],
            orientation: [0.0, 0.0, 0.0, 1.0],
            valid: true,
        });
        f.flight.handle_frame(f.now, bodies);
        while f.flight.poll_forward().is_some() {}
        events.extend(f.events());
        assert!(f.now - start < 20.0);
    }
    assert!(
        events.contains(&FlightEvent::StopTimeout)
            || events.iter().any(|e| matches!(e, FlightEvent::Phase { phase: Phase::LandTimeout, .. })),
        "{events:?}"
    );
}

#[test]
fn frames_update_poses_and_forward_at_each_radios_rate() {
    let text = edit("channel = 80\n", "channel = 80\npose_rate_hz = 50\n");
    let fleet = crate::check_str(&text, "t.toml").fleet.unwrap();
    let mut flight = Flight::new(&fleet, Planning::new(&fleet, None).unwrap(), 0.0);
    let mut forwarded = vec![0usize; 3];
    for k in 0..100 {
        let t = k as f64 / 100.0; // 100 Hz for one second
        let bodies = [
            BodySample {
                id: 9,
                name: Some("cf1"),
                position: [0.0; 3],
                orientation: [0.0, 0.0, 0.0, 1.0],
                valid: true,
            },
            BodySample {
                id: 2,
                name: Some("cf2"),
                position: [f32::NAN; 3],
                orientation: [0.0; 4],
                valid: false,
            },
            BodySample {
                id: 3,
                name: Some("cf3"),
                position: [0.1, 0.0, 0.0],
                orientation: [0.0, 0.0, 0.0, 1.0],
                valid: true,
            },
            BodySample {
                id: 4,
                name: Some("wand"),
                position: [0.0; 3],
                orientation: [0.0, 0.0, 0.0, 1.0],
                valid: true,
            },
        ];
        flight.handle_frame(t, bodies);
        while let Some(f) = flight.poll_output() {
            if let FlightOutput::Forward(f) = f {
                forwarded[f.drone] += 1;
            }
        }
    }
    // Radio 0 (cf1, cf2) at 50 Hz, radio 1 (cf3) at its default 100 Hz or the stream rate.
    assert!((49..=51).contains(&forwarded[0]), "{forwarded:?}");
    assert_eq!(forwarded[1], 0, "an untracked body is neither stored nor forwarded");
    assert!(forwarded[2] >= 99 || forwarded[2] >= 49, "{forwarded:?}");
    assert!(flight.poses().latest(1).is_none());
    assert_eq!(flight.poses().latest(2).map(|p| p.position.x), Some(0.10000000149011612));
    assert_eq!(flight.unknown_bodies(), 100);
    assert_eq!(flight.drone_of(77, Some("cf3")), Some(2));
}

#[test]
fn a_pair_held_for_separation_lands_after_a_while() {
    let mut f = Ideal::new(&lanes());
    while f.phases() != vec![Phase::Flying; 3] {
        f.step();
    }
    // A gust puts cf2 15 cm from cf1: both hold, then both land; cf3 flies on.
    f.pin[0] = Some(f.at[0]);
    f.pin[1] = Some(f.at[0] + Vec3::new(0.15, 0.0, 0.0));
    f.step();
    let held = |f: &Ideal, i: usize| matches!(f.flight.actions()[i], Action::Hold(_, HoldReason::Separation));
    assert!(held(&f, 0) && held(&f, 1) && !held(&f, 2), "{:?}", f.flight.actions());
    let t0 = f.now;
    let mut events = f.events();
    while f.phases()[0] != Phase::Landing {
        f.step();
        events.extend(f.events());
        assert!(f.now - t0 < SEPARATION_LAND_S + 0.25, "{:?}", f.phases());
    }
    assert!(f.now - t0 >= SEPARATION_LAND_S - 0.15);
    assert_eq!(f.phases()[1], Phase::Landing);
    assert!(events.contains(&FlightEvent::SeparationLand { drone: 0 }), "{events:?}");
    assert!(events.contains(&FlightEvent::SeparationLand { drone: 1 }));
    let separations =
        events.iter().filter(|e| matches!(e, FlightEvent::Safety(SafetyEvent::Separation { .. }))).count();
    assert_eq!(separations, 1, "a condition is reported when it begins, not every tick: {events:?}");
    assert!(matches!(f.phases()[2], Phase::Flying | Phase::Holding));
}

/// The phase events of drone `i`, with their times.
fn phase_events(events: &[(f64, FlightEvent)], i: usize) -> Vec<(f64, Phase)> {
    events
        .iter()
        .filter_map(|(t, e)| match e {
            FlightEvent::Phase { drone, phase } if *drone == i => Some((*t, *phase)),
            _ => None,
        })
        .collect()
}

#[test]
fn a_pair_held_for_separation_lands_after_a_while_though_stale_poses_interleave() {
    let text = lanes() + "\n[safety]\npose_stale_s = 0.05\n";
    let mut f = Ideal::new(&text);
    while f.phases() != vec![Phase::Flying; 3] {
        f.step();
    }
    // cf2 15 cm from cf1, and Motive loses cf1 every other frame: cf1 holds for separation,
    // then for a stale pose, then for separation again, all the while 15 cm from cf2.
    f.pin[0] = Some(f.at[0]);
    f.pin[1] = Some(f.at[0] + Vec3::new(0.15, 0.0, 0.0));
    let t0 = f.now + 0.1;
    let mut reasons = vec![];
    while f.phases()[0] != Phase::Landing {
        f.hidden[0] = !f.hidden[0];
        f.step();
        if let Action::Hold(_, reason) = f.flight.actions()[0] {
            reasons.push(reason);
        }
        assert!(f.now - t0 < SEPARATION_LAND_S + 0.25, "still {:?} after {reasons:?}", f.phases());
    }
    assert!(f.now - t0 >= SEPARATION_LAND_S - 0.15, "{}", f.now - t0);
    assert!(
        reasons.contains(&HoldReason::PoseStale) && reasons.contains(&HoldReason::Separation),
        "{reasons:?}"
    );
    assert_eq!(f.phases()[1], Phase::Landing);
}

#[test]
fn a_fleet_brought_down_by_failsafes_ends_within_land_timeout_of_the_last_landing() {
    let mut f = Ideal::new(&lanes());
    while f.phases() != vec![Phase::Flying; 3] {
        f.step();
    }
    let mut events: Vec<(f64, FlightEvent)> = vec![];
    // cf1's battery is spent; cf2's motors stop and it drops to the floor where it flies
    // (the firmware's watchdog, a crash: Motive still sees it, its mission would fly on);
    // Motive loses cf3 for good.
    f.battery[0] = 3.5;
    f.pin[1] = Some(Vec3::new(f.at[1].x, f.at[1].y, 0.02));
    f.hidden[2] = true;
    let start = f.now;
    while !f.flight.finished() {
        f.step();
        events.extend(std::iter::from_fn(|| f.flight.poll_event()));
        assert!(f.now - start < 60.0, "never ends: {:?}", f.phases());
    }
    let reasons: Vec<LandReason> = events
        .iter()
        .filter_map(|(_, e)| match e {
            FlightEvent::Safety(SafetyEvent::Land { reason, .. }) => Some(*reason),
            _ => None,
        })
        .collect();
    assert_eq!(reasons, [LandReason::BatteryCritical, LandReason::Down, LandReason::PoseLost], "{events:?}");
    let last_landing = (0..3)
        .filter_map(|i| phase_events(&events, i).iter().find(|(_, p)| *p == Phase::Landing).map(|(t, _)| *t))
        .fold(f64::NEG_INFINITY, f64::max);
    let safety = crate::check_str(&lanes(), "t.toml").fleet.unwrap().safety;
    assert!(
        f.now - last_landing <= safety.land_timeout_s,
        "ended {} s after the last landing",
        f.now - last_landing
    );
    assert_eq!(f.phases(), vec![Phase::Done; 3], "every one landed and disarmed");
    for i in 0..3 {
        assert!(!phase_events(&events, i).iter().any(|(_, p)| *p == Phase::Holding), "none arrived");
    }
    assert!(!f.flight.emergency(), "ended by landing, not by a stop");
}

/// A planner gone wrong: every drone flies at full speed straight at its nearest
/// neighbour, whatever the distance.
struct Ram;

impl rpf_planner::Method for Ram {
    fn plan(&mut self, params: &rpf_planner::Params, s: &rpf_planner::Situation<'_>) -> rpf_planner::Command {
        let me = s.me.position;
        let nearest =
            s.others.iter().map(|o| o.position).min_by(|a, b| (a - me).norm().total_cmp(&(b - me).norm()));
        let towards = nearest.map_or(s.goal - me, |p| p - me);
        let velocity = towards.normalize() * params.speed;
        rpf_planner::Command::flying(&s.me, velocity, rpf_planner::method::Info::default())
    }
}

#[test]
fn drones_aimed_at_each_other_stop_before_contact_and_land() {
    // Neighbours seen across the arena, so that each drone has one to aim at.
    let text = edit("detection_range = 0.8", "detection_range = 3.0");
    let mut f = Ideal::planned(&text, |fleet| Planning::with_method(fleet, Box::new(Ram)));
    let fleet = crate::check_str(&text, "t.toml").fleet.unwrap();
    let bound = fleet.safety.min_separation + fleet.safety.tracking_margin;
    assert!((bound - 0.25).abs() < 1e-12, "2r + the default tracking margin");
    let mut events = vec![];
    let mut least = f64::INFINITY;
    while !f.flight.finished() {
        f.step();
        events.extend(f.events());
        let airborne: Vec<Vec3> = f.at.iter().copied().filter(|p| p.z > 0.5).collect();
        for (k, a) in airborne.iter().enumerate() {
            for b in &airborne[k + 1..] {
                least = least.min((a.xy() - b.xy()).norm());
            }
        }
        assert!(f.now < 60.0, "{:?}", f.phases());
    }
    // The drones stopped where their next step would have crossed 2r + margin: never in
    // contact, never even below min_separation.
    // (Motive streams f32: the positions are exact to a micrometre.)
    assert!(least >= bound - 1e-6 && least < bound + 0.06, "least separation {least}");
    let closing = |e: &FlightEvent| matches!(e, FlightEvent::Safety(SafetyEvent::Closing { .. }));
    assert!(events.iter().any(closing), "{events:?}");
    assert!(!events.iter().any(|e| matches!(e, FlightEvent::Safety(SafetyEvent::Separation { .. }))));
    assert!(
        events
            .iter()
            .any(|e| matches!(e, FlightEvent::Safety(SafetyEvent::Hold { reason: HoldReason::Closing, .. })))
    );
    // Aimed at each other for ever, they would hover for ever: the separation rule lands them.
    let landed = (0..3).filter(|&i| events.contains(&FlightEvent::SeparationLand { drone: i })).count();
    assert!(landed >= 2, "{events:?}");
    assert!(f.phases().iter().all(|p| *p == Phase::Done), "{:?}", f.phases());
}

/// The lanes with three legs each (up, back down, up again); `mode` for `[planner] legs`.
fn three_legs(mode: &str, hold_s: f64) -> String {
    let mut text = lanes().replace("method = \"apf\"", &format!("method = \"apf\"\nlegs = \"{mode}\""));
    for (x, start) in [("-1.0", "-1.0"), ("1.0", "-1.0"), ("0.0", "-1.0")] {
        let one = format!("goal = [{x}, 1.0]\n");
        assert!(text.contains(&one), "{one}");
        let legs = format!("goals = [[{x}, 1.0], [{x}, {start}], [{x}, 1.0]]\nhold_s = {hold_s}\n");
        text = text.replacen(&one, &legs, 1);
    }
    text
}

/// Every drone flies every leg; together, none sets off on a leg before all have arrived
/// at the one before and held there; then they land.
#[test]
fn drones_with_legs_fly_each_leg_together_and_land_after_the_last() {
    let mut f = Ideal::new(&three_legs("together", 0.5));
    let mut log: Vec<(f64, FlightEvent)> = vec![];
    let mut arrived: Vec<Vec<(usize, f64)>> = vec![vec![]; 3];
    let mut was = f.phases();
    while !f.flight.finished() {
        f.step();
        log.extend(std::iter::from_fn(|| f.flight.poll_event()));
        for (i, m) in f.flight.missions().iter().enumerate() {
            if m.phase() == Phase::Holding && was[i] != Phase::Holding {
                arrived[i].push((m.leg(), f.now));
            }
        }
        was = f.phases();
        assert!(f.now < 120.0, "never ends: {:?}", f.phases());
    }
    assert_eq!(f.phases(), vec![Phase::Done; 3]);
    for (i, a) in arrived.iter().enumerate() {
        assert_eq!(a.iter().map(|(leg, _)| *leg).collect::<Vec<_>>(), [0, 1, 2], "cf{}: {a:?}", i + 1);
    }
    let starts: Vec<(usize, usize, f64)> = log
        .iter()
        .filter_map(|(t, e)| match e {
            FlightEvent::Leg { drone, leg, legs: 3, .. } => Some((*drone, *leg, *t)),
            _ => None,
        })
        .collect();
    assert_eq!(starts.len(), 6, "legs 2 and 3 of three drones: {starts:?}");
    for (drone, leg, t) in starts {
        // Every drone had arrived at the leg before at least hold_s earlier.
        let last = arrived.iter().map(|a| a[leg - 1].1).fold(0.0, f64::max);
        assert!(
            t >= last + 0.5 - 1e-9,
            "cf{} set off on leg {} at {t}, before {last} + 0.5",
            drone + 1,
            leg + 1
        );
    }
    // The fleet lands only once every drone holds at its last goal.
    let land = log.iter().find(|(_, e)| matches!(e, FlightEvent::LandArrived { drones: 3 })).map(|(t, _)| *t);
    let last = arrived.iter().map(|a| a[2].1).fold(0.0, f64::max);
    assert!(land.is_some_and(|t| t >= last), "{land:?} vs {last}");
}

/// Independent drones go on as soon as they have arrived and held: one that holds longer
/// falls behind, and nobody waits for it.
#[test]
fn independent_drones_go_on_alone() {
    let text = three_legs("independent", 0.0).replacen("hold_s = 0", "hold_s = 3", 1);
    let mut f = Ideal::new(&text);
    let mut starts = vec![];
    while !f.flight.finished() {
        f.step();
        for (t, e) in std::iter::from_fn(|| f.flight.poll_event()) {
            if let FlightEvent::Leg { drone, leg, .. } = e {
                starts.push((drone, leg, t));
            }
        }
        assert!(f.now < 120.0, "never ends: {:?}", f.phases());
    }
    let when = |d: usize, l: usize| starts.iter().find(|s| s.0 == d && s.1 == l).map(|s| s.2).unwrap();
    // cf2 holds 0 s, cf1 3 s: cf2 sets off on each leg without waiting for cf1.
    assert!(when(1, 1) + 2.5 < when(0, 1) && when(1, 2) + 2.5 < when(0, 2), "{starts:?}");
    assert_eq!(f.phases(), vec![Phase::Done; 3]);
}

#[test]
fn a_fleet_positioned_on_board_flies_on_its_estimates_and_judges_its_start_once_settled() {
    let onboard = lanes().replace("[mocap]\n", "[mocap]\nsource = \"onboard\"\n");
    let onboard = onboard.lines().filter(|l| !l.starts_with("server")).collect::<Vec<_>>().join("\n");
    let mut f = Ideal::new(&onboard);
    assert!(f.onboard);
    for _ in 0..600 {
        f.step();
        if f.flight.finished() {
            break;
        }
    }
    // Right after each reset the estimate sat on the origin, 1 m or more from every start:
    // no drone was refused for it, and each flew to its goal and landed.
    assert_eq!(f.phases(), vec![Phase::Done; 3], "{:?}", f.at);
    for i in 0..3 {
        assert!(f.flight.goal_distance(i).is_some_and(|g| g < 0.1), "cf{} {:?}", i + 1, f.at[i]);
    }
    // An estimate that settles off its start is refused there, as a Motive pose is.
    let mut f = Ideal::new(&onboard);
    f.at[1].x += 0.5;
    for _ in 0..600 {
        f.step();
        if f.flight.finished() {
            break;
        }
    }
    assert!(
        matches!(f.phases()[1], Phase::Refused(crate::mission::Refusal::NotAtStart(d)) if (d - 0.5).abs() < 1e-6),
        "{:?}",
        f.phases()
    );
    // With Motive, a drone's link pose is ignored: its mocap pose stands.
    let mut f = Ideal::new(&lanes());
    f.flight.handle_link(0.05, 0, LinkReport::Pose(OnboardPose { position: [3.0, 3.0, 0.0], yaw: 0.0 }));
    assert!(f.flight.poses().latest(0).is_none());
}
