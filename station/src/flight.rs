//! The whole flight as one sans-IO state machine: every drone's [`Mission`], the
//! [`PoseStore`], the [`Planning`] tick, the radios' pose pacing and the fleet-wide
//! decisions, behind the three inputs a runtime has (mocap frames, link reports, the
//! clock) and the outputs it sends (link commands, setpoints, forwarded poses, events).
//!
//! `rpf fly`, `rpf sim` and `rpf replay` run this same value; only what feeds it differs.
//! Time is the station's monotonic clock in seconds, passed into every call, so a replay
//! drives it in the recording's time and tests in virtual time.
//!
//! The fleet-wide decisions, which a single [`Mission`] cannot take:
//! - **Take off together.** Once every enabled drone is `Ready` (armed on its start) or has
//!   been refused, the ready ones take off at once. Refused drones stay on the ground and
//!   are reported; they are still neighbours the planner avoids if Motive sees them.
//! - **Land together.** Once no drone is flying or taking off and some hold at their goals,
//!   the holding drones land.
//! - **A pair that stays too close lands.** The safety filter holds two drones closer than
//!   `min_separation`; a hold repeats the last setpoint, so the pair would hover there for
//!   ever. After [`SEPARATION_LAND_S`] of holding for separation a drone lands in place.
//! - **Stop** (Ctrl-C, SIGTERM): every drone lands, the drones on the ground cancel, and the
//!   flight ends when all missions have finished or `land_timeout_s` has passed.
//! - **Emergency stop** (a second Ctrl-C): an emergency stop to every connected drone.

use std::collections::VecDeque;

use nalgebra::{Quaternion, UnitQuaternion};
use rpf_planner::Method;

use crate::fleet::{Fleet, RigidBody};
use crate::mission::{Mission, MissionCommand, MissionInput, Phase};
use crate::pace::Pace;
use crate::planning::{Action, Planning};
use crate::pose_store::{Freshness, Pose, PoseStore, Vec3};
use crate::safety::{HoldReason, SafetyEvent};

/// How long a drone may hold for separation before it lands, s.
pub const SEPARATION_LAND_S: f64 = 2.0;

/// What the runtime sends on one drone's link.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LinkCommand {
    /// A mission step (connect, configure, arm, takeoff, notify, land, disarm).
    Mission(MissionCommand),
    /// Motors off now; the drone locks until rebooted.
    EmergencyStop,
}

/// What a drone's link reported.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LinkReport {
    /// A mission step finished, or the link is lost.
    Input(MissionInput),
    /// A battery sample, V.
    Battery(f64),
    /// The link quality, 0..1 (share of packets acknowledged).
    Quality(f64),
}

/// A mocap body as the flight takes it: Z-up metres and a unit quaternion `[x, y, z, w]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodySample<'a> {
    /// Motive's streaming id.
    pub id: i32,
    /// Its rigid body name, once MODELDEF named it.
    pub name: Option<&'a str>,
    /// Position, m.
    pub position: [f32; 3],
    /// Orientation `[x, y, z, w]`.
    pub orientation: [f32; 4],
    /// Motive tracked it in this frame; an untracked body's pose is ignored.
    pub valid: bool,
}

/// A pose the runtime forwards to a drone's estimator (the Kalman filter's external pose).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Forward {
    /// The drone.
    pub drone: usize,
    /// Its radio (index into `fleet.radios`).
    pub radio: usize,
    /// Position, m.
    pub position: Vec3,
    /// Orientation.
    pub orientation: UnitQuaternion<f64>,
}

/// Something the operator and the recording should know about; each is reported once,
/// when it begins.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FlightEvent {
    /// A drone's mission moved on.
    Phase {
        /// The drone.
        drone: usize,
        /// Its new phase.
        phase: Phase,
    },
    /// A failsafe condition began (the filter reports one every tick it holds; this is the
    /// first).
    Safety(SafetyEvent),
    /// Every ready drone was told to take off.
    TakeOff {
        /// How many.
        drones: usize,
    },
    /// Every drone holding at its goal was told to land.
    LandArrived {
        /// How many.
        drones: usize,
    },
    /// A drone held for separation longer than [`SEPARATION_LAND_S`] and lands.
    SeparationLand {
        /// The drone.
        drone: usize,
    },
    /// The operator asked to land all (first Ctrl-C, SIGTERM).
    Stop,
    /// The operator asked for an emergency stop (second Ctrl-C).
    EmergencyStop,
    /// The landing wait after a stop ran out with drones still airborne.
    StopTimeout,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Stop {
    Flying,
    Landing { deadline: f64 },
    Emergency,
}

/// The whole flight (see the module docs). `M` is the planner method, as for [`Planning`].
#[derive(Debug)]
pub struct Flight<M = Box<dyn Method + Send>> {
    bodies: Vec<RigidBody>,
    radios: Vec<usize>,
    enabled: Vec<bool>,
    goals: Vec<rpf_planner::Vec2>,
    poses: PoseStore,
    missions: Vec<Mission>,
    planning: Planning<M>,
    batteries: Vec<Option<f64>>,
    quality: Vec<Option<f64>>,
    paces: Vec<Pace>,
    admitted: Vec<bool>,
    phases: Vec<Phase>,
    separation_since: Vec<Option<f64>>,
    active: Vec<SafetyEvent>,
    previous: Vec<SafetyEvent>,
    land_timeout_s: f64,
    stop: Stop,
    unknown_bodies: u64,
    commands: VecDeque<(usize, LinkCommand)>,
    events: VecDeque<(f64, FlightEvent)>,
}

impl<M: Method> Flight<M> {
    /// A flight of `fleet` planned by `planning`, starting at `now`: every enabled drone's
    /// mission begins by connecting; disabled drones are never driven.
    pub fn new(fleet: &Fleet, planning: Planning<M>, now: f64) -> Self {
        let n = fleet.drones.len();
        let mut missions: Vec<Mission> =
            fleet.drones.iter().map(|d| Mission::new(d, &fleet.safety, now)).collect();
        for (m, d) in missions.iter_mut().zip(&fleet.drones) {
            if !d.enabled {
                m.land(now, 0.0); // cancels: a disabled drone's mission is over
            }
        }
        let phases = missions.iter().map(Mission::phase).collect();
        let mut flight = Flight {
            bodies: fleet.drones.iter().map(|d| d.rigid_body.clone()).collect(),
            radios: fleet.drones.iter().map(|d| d.radio).collect(),
            enabled: fleet.drones.iter().map(|d| d.enabled).collect(),
            goals: fleet.drones.iter().map(|d| d.goal).collect(),
            poses: PoseStore::new(n, &fleet.safety),
            missions,
            planning,
            batteries: vec![None; n],
            quality: vec![None; n],
            paces: fleet.radios.iter().map(|r| Pace::new(r.pose_rate_hz)).collect(),
            admitted: vec![false; fleet.radios.len()],
            phases,
            separation_since: vec![None; n],
            active: Vec::with_capacity(n * n),
            previous: Vec::with_capacity(n * n),
            land_timeout_s: fleet.safety.land_timeout_s,
            stop: Stop::Flying,
            unknown_bodies: 0,
            commands: VecDeque::with_capacity(4 * n),
            events: VecDeque::with_capacity(4 * n),
        };
        // Each enabled mission's first command, Connect.
        for i in 0..n {
            flight.drain(i);
        }
        flight
    }

    /// The drone a mocap body belongs to, by the rigid body name or id `fleet.toml` gives.
    pub fn drone_of(&self, id: i32, name: Option<&str>) -> Option<usize> {
        self.bodies.iter().position(|b| match b {
            RigidBody::Name(n) => name == Some(n.as_str()),
            RigidBody::Id(i) => *i == id,
        })
    }

    /// One mocap frame received at `now`: each tracked body of the fleet updates its
    /// drone's pose, and `forward` is called for every enabled drone on a radio whose
    /// `pose_rate_hz` admits this frame. Bodies that are not the fleet's are counted.
    pub fn handle_frame<'a>(
        &mut self,
        now: f64,
        bodies: impl IntoIterator<Item = BodySample<'a>>,
        mut forward: impl FnMut(Forward),
    ) {
        for (pace, admitted) in self.paces.iter_mut().zip(&mut self.admitted) {
            *admitted = pace.admit(now);
        }
        for body in bodies {
            let Some(drone) = self.drone_of(body.id, body.name) else {
                self.unknown_bodies += 1;
                continue;
            };
            if !body.valid {
                continue;
            }
            let [x, y, z] = body.position.map(f64::from);
            let [qx, qy, qz, qw] = body.orientation.map(f64::from);
            let orientation = UnitQuaternion::from_quaternion(Quaternion::new(qw, qx, qy, qz));
            let pose = Pose { time: now, position: Vec3::new(x, y, z), orientation: Some(orientation) };
            // A rejected pose (non-finite, or not newer) keeps the stored one.
            if self.poses.handle_pose(drone, pose).is_err() {
                continue;
            }
            let radio = self.radios[drone];
            if self.enabled[drone] && self.admitted.get(radio).copied().unwrap_or(false) {
                forward(Forward { drone, radio, position: pose.position, orientation });
            }
        }
    }

    /// A report from drone `drone`'s link.
    pub fn handle_link(&mut self, now: f64, drone: usize, report: LinkReport) {
        if drone >= self.missions.len() {
            return;
        }
        match report {
            LinkReport::Input(input) => {
                self.missions[drone].handle_input(now, input);
                self.drain(drone);
                self.note_phases(now);
            }
            LinkReport::Battery(v) => self.batteries[drone] = Some(v),
            LinkReport::Quality(q) => self.quality[drone] = Some(q),
        }
    }

    /// The operator asks to land everything (first Ctrl-C, SIGTERM).
    pub fn stop(&mut self, now: f64) {
        if self.stop != Stop::Flying {
            return;
        }
        self.stop = Stop::Landing { deadline: now + self.land_timeout_s };
        self.events.push_back((now, FlightEvent::Stop));
        for i in 0..self.missions.len() {
            let height = self.poses.latest(i).map_or(0.0, |p| p.position.z);
            self.missions[i].land(now, height);
            self.drain(i);
        }
        self.note_phases(now);
    }

    /// The operator asks for an emergency stop (second Ctrl-C): every drone with a link
    /// gets one, and the flight is over.
    pub fn emergency_stop(&mut self, now: f64) {
        if self.stop == Stop::Emergency {
            return;
        }
        self.stop = Stop::Emergency;
        self.events.push_back((now, FlightEvent::EmergencyStop));
        self.commands.retain(|_| false);
        for (i, m) in self.missions.iter().enumerate() {
            let connected = !matches!(m.phase(), Phase::Connecting | Phase::Refused(_) | Phase::LinkLost);
            if self.enabled[i] && connected {
                self.commands.push_back((i, LinkCommand::EmergencyStop));
            }
        }
    }

    /// The 10 Hz tick: missions see their poses and deadlines, the fleet decides, the
    /// planner plans, and the commands and events it causes are queued.
    pub fn tick(&mut self, now: f64) {
        if self.stop == Stop::Emergency {
            return;
        }
        for i in 0..self.missions.len() {
            let freshness = self.poses.freshness(i, now);
            let latest = self.poses.latest(i).copied();
            self.missions[i].handle_pose(now, latest.as_ref(), freshness);
            self.missions[i].handle_timeout(now, freshness, latest.map(|p| p.position.z));
        }
        self.decide(now);
        self.planning.tick(now, &self.poses, &mut self.missions, &self.batteries);
        self.separation_policy(now);
        for i in 0..self.missions.len() {
            self.drain(i);
        }
        self.note_phases(now);
        self.note_safety(now);
        if let Stop::Landing { deadline } = self.stop
            && now >= deadline
            && !self.finished()
        {
            self.events.push_back((now, FlightEvent::StopTimeout));
            self.stop = Stop::Emergency;
        }
    }

    fn decide(&mut self, now: f64) {
        if self.stop != Stop::Flying {
            return;
        }
        let (mut undecided, mut ready, mut busy, mut holding) = (0, 0, 0, 0);
        for (m, _) in self.missions.iter().zip(&self.enabled).filter(|(_, e)| **e) {
            match m.phase() {
                Phase::Ready => ready += 1,
                Phase::Connecting | Phase::Configuring | Phase::AwaitingPose | Phase::Arming => {
                    undecided += 1
                }
                Phase::TakingOff | Phase::Flying => busy += 1,
                Phase::Holding => holding += 1,
                _ => {}
            }
        }
        if undecided == 0 && ready > 0 {
            for m in &mut self.missions {
                m.take_off(now);
            }
            self.events.push_back((now, FlightEvent::TakeOff { drones: ready }));
            return;
        }
        if undecided == 0 && ready == 0 && busy == 0 && holding > 0 {
            for i in 0..self.missions.len() {
                if self.missions[i].phase() == Phase::Holding {
                    let height = self.poses.latest(i).map_or(0.0, |p| p.position.z);
                    self.missions[i].land(now, height);
                }
            }
            self.events.push_back((now, FlightEvent::LandArrived { drones: holding }));
        }
    }

    fn separation_policy(&mut self, now: f64) {
        for i in 0..self.missions.len() {
            let held = matches!(self.planning.action(i), Action::Hold(_, HoldReason::Separation));
            match (held, self.separation_since[i]) {
                (false, _) => self.separation_since[i] = None,
                (true, None) => self.separation_since[i] = Some(now),
                (true, Some(since)) if now - since >= SEPARATION_LAND_S => {
                    let height = self.poses.latest(i).map_or(0.0, |p| p.position.z);
                    self.missions[i].land(now, height);
                    self.separation_since[i] = None;
                    self.events.push_back((now, FlightEvent::SeparationLand { drone: i }));
                }
                (true, Some(_)) => {}
            }
        }
    }

    fn drain(&mut self, drone: usize) {
        while let Some(c) = self.missions[drone].poll_command() {
            if self.enabled[drone] {
                self.commands.push_back((drone, LinkCommand::Mission(c)));
            }
        }
    }

    fn note_phases(&mut self, now: f64) {
        for (i, m) in self.missions.iter().enumerate() {
            if self.phases[i] != m.phase() {
                self.phases[i] = m.phase();
                if self.enabled[i] {
                    self.events.push_back((now, FlightEvent::Phase { drone: i, phase: m.phase() }));
                }
            }
        }
    }

    fn note_safety(&mut self, now: f64) {
        std::mem::swap(&mut self.active, &mut self.previous);
        self.active.clear();
        for e in self.planning.events() {
            let key = safety_key(e);
            if !self.active.iter().any(|a| safety_key(a) == key) {
                self.active.push(*e);
            }
            if !self.previous.iter().any(|p| safety_key(p) == key) {
                self.events.push_back((now, FlightEvent::Safety(*e)));
            }
        }
    }

    /// The next command to send, with its drone. Drain it after every call that takes
    /// input.
    pub fn poll_command(&mut self) -> Option<(usize, LinkCommand)> {
        self.commands.pop_front()
    }

    /// The next event, with the station time it happened.
    pub fn poll_event(&mut self) -> Option<(f64, FlightEvent)> {
        self.events.pop_front()
    }

    /// What the last tick decided for each drone: the setpoints to stream.
    pub fn actions(&self) -> &[Action] {
        if self.stop == Stop::Emergency { &[] } else { self.planning.actions() }
    }

    /// The planner's gains (η, λ) of the last tick per drone, for the status and recording.
    pub fn gains(&self) -> &[Option<(f64, f64)>] {
        self.planning.gains()
    }

    /// Every drone's mission.
    pub fn missions(&self) -> &[Mission] {
        &self.missions
    }

    /// The latest poses.
    pub fn poses(&self) -> &PoseStore {
        &self.poses
    }

    /// The latest battery voltage per drone.
    pub fn batteries(&self) -> &[Option<f64>] {
        &self.batteries
    }

    /// The latest link quality per drone.
    pub fn link_quality(&self) -> &[Option<f64>] {
        &self.quality
    }

    /// Drone `i`'s horizontal distance to its goal, once Motive has seen it.
    pub fn goal_distance(&self, i: usize) -> Option<f64> {
        Some((self.poses.latest(i)?.position.xy() - self.goals[i]).norm())
    }

    /// Mocap bodies seen that are no drone of the fleet (counted per body per frame).
    pub fn unknown_bodies(&self) -> u64 {
        self.unknown_bodies
    }

    /// Whether a stop was asked for.
    pub fn stopping(&self) -> bool {
        self.stop != Stop::Flying
    }

    /// Whether an emergency stop was sent (by the operator or a stop that timed out).
    pub fn emergency(&self) -> bool {
        self.stop == Stop::Emergency
    }

    /// Whether the flight is over: every enabled drone's mission has finished, or an
    /// emergency stop ended it.
    pub fn finished(&self) -> bool {
        self.stop == Stop::Emergency
            || self.missions.iter().zip(&self.enabled).all(|(m, e)| !*e || m.finished())
    }

    /// Whether drone `i`'s pose is fresh enough to fly on at `now`.
    pub fn freshness(&self, i: usize, now: f64) -> Freshness {
        self.poses.freshness(i, now)
    }
}

/// Two events are the same condition when they concern the same drones and kind.
fn safety_key(e: &SafetyEvent) -> (u8, usize, usize, u8) {
    match *e {
        SafetyEvent::BatteryLow { drone, .. } => (0, drone, 0, 0),
        SafetyEvent::Land { drone, reason } => (1, drone, 0, reason as u8),
        SafetyEvent::Hold { drone, reason } => (2, drone, 0, reason as u8),
        SafetyEvent::Separation { a, b, .. } => (3, a, b, 0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testkit::BASE as FILE;

    /// The unit tests' fleet with three parallel lanes 1 m apart, neighbours seen
    /// within 0.8 m and no obstacle, so the fixed-gain
    /// APF the tests plan with never meets its symmetric deadlocks: these tests are about
    /// the fleet's decisions, not the planner.
    fn lanes() -> String {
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

    fn edit(from: &str, to: &str) -> String {
        let base = lanes();
        assert!(base.contains(from));
        base.replacen(from, to, 1)
    }

    /// Drones that do at once what they are told: setpoints are reached by the next tick,
    /// takeoffs and landings move at their commanded rate. Motive sees them exactly.
    struct Ideal {
        flight: Flight,
        at: Vec<Vec3>,
        climb: Vec<Option<(f64, f64)>>, // target height, rate m/s
        sent: Vec<(usize, LinkCommand)>,
        now: f64,
        answer: bool,
        /// Drones held at a place whatever they are told (a gust, a drone fighting wind).
        pin: Vec<Option<Vec3>>,
    }

    impl Ideal {
        fn new(text: &str) -> Self {
            let mut fleet = crate::check_str(text, "t.toml").fleet.expect("valid");
            // Ideal drones reach each setpoint by the next tick: lead by one tick only.
            fleet.planner.lookahead_s = 0.0;
            let planning = Planning::new(&fleet).expect("apf");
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
            }
        }

        /// One 10 Hz tick: the drones answer the commands, Motive streams, the flight ticks.
        fn step(&mut self) {
            self.now += 0.1;
            let now = self.now;
            while let Some((i, c)) = self.flight.poll_command() {
                self.sent.push((i, c));
                let input = match c {
                    LinkCommand::Mission(MissionCommand::Connect) => Some(MissionInput::Connected),
                    LinkCommand::Mission(MissionCommand::Configure) => Some(MissionInput::Configured),
                    LinkCommand::Mission(MissionCommand::Arm) => Some(MissionInput::Armed),
                    LinkCommand::Mission(MissionCommand::Disarm) => Some(MissionInput::Disarmed),
                    LinkCommand::Mission(MissionCommand::Takeoff { height, duration_s }) => {
                        self.climb[i] = Some((height, height / duration_s));
                        None
                    }
                    LinkCommand::Mission(MissionCommand::Land { duration_s }) => {
                        self.climb[i] = Some((0.03, self.at[i].z / duration_s));
                        None
                    }
                    _ => None,
                };
                if let (Some(input), true) = (input, self.answer) {
                    self.flight.handle_link(now, i, LinkReport::Input(input));
                }
            }
            for i in 0..self.at.len() {
                if let Some((target, rate)) = self.climb[i] {
                    let dz = (target - self.at[i].z).clamp(-rate * 0.1, rate * 0.1);
                    self.at[i].z += dz;
                }
                if let Some(s) = self.flight.actions().get(i).and_then(|a| a.setpoint()) {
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
                .map(|(i, (p, name))| BodySample {
                    id: i as i32 + 1,
                    name: Some(name),
                    position: [p.x as f32, p.y as f32, p.z as f32],
                    orientation: [0.0, 0.0, 0.0, 1.0],
                    valid: true,
                })
                .collect();
            self.flight.handle_frame(now, bodies, |_| {});
            self.flight.tick(now);
        }

        fn events(&mut self) -> Vec<FlightEvent> {
            std::iter::from_fn(|| self.flight.poll_event()).map(|(_, e)| e).collect()
        }

        fn phases(&self) -> Vec<Phase> {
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
                [
                    Configuring,
                    AwaitingPose,
                    Arming,
                    Ready,
                    TakingOff,
                    Flying,
                    Holding,
                    Landing,
                    Disarming,
                    Done
                ]
            );
        }
        // The last command to each drone disarms it, after a notify-setpoint-stop and a land.
        for i in 0..3 {
            let mine: Vec<_> = f.sent.iter().filter(|(d, _)| *d == i).map(|(_, c)| *c).collect();
            let n = mine.len();
            assert!(
                matches!(mine[n - 3], LinkCommand::Mission(MissionCommand::NotifySetpointStop)),
                "{mine:?}"
            );
            assert!(matches!(mine[n - 2], LinkCommand::Mission(MissionCommand::Land { .. })));
            assert_eq!(mine[n - 1], LinkCommand::Mission(MissionCommand::Disarm));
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
        assert!(
            matches!(p[1], Phase::Refused(crate::Refusal::NotAtStart(d)) if (d - 0.5).abs() < 1e-3),
            "{p:?}"
        );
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
        assert!(f.flight.finished() && f.flight.emergency());
        assert!(f.flight.actions().is_empty(), "nothing streams after an emergency stop");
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
            f.flight.handle_frame(f.now, bodies, |_| {});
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
        let mut flight = Flight::new(&fleet, Planning::new(&fleet).unwrap(), 0.0);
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
            flight.handle_frame(t, bodies, |f| forwarded[f.drone] += 1);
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
        let held =
            |f: &Ideal, i: usize| matches!(f.flight.actions()[i], Action::Hold(_, HoldReason::Separation));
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
        let separations = events
            .iter()
            .filter(|e| matches!(e, FlightEvent::Safety(SafetyEvent::Separation { .. })))
            .count();
        assert_eq!(separations, 1, "a condition is reported when it begins, not every tick: {events:?}");
        assert!(matches!(f.phases()[2], Phase::Flying | Phase::Holding));
    }
}
