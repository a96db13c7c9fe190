//! The whole flight as one sans-IO state machine: every drone's [`Mission`], the
//! [`PoseStore`], the [`Planning`] tick, the radios' pose pacing, the flight's log and the
//! fleet-wide decisions, behind the inputs a runtime has (mocap frames, link reports, the
//! operator's signals and commands, the clock: `handle_*`, [`Flight::tick`]) and one call
//! for everything it is to do ([`Flight::poll_output`]: forwarded poses, setpoints, link
//! commands, events), in quinn-proto's shape.
//!
//! `rpf fly`, `rpf sim` and `rpf replay` run this same value; only what feeds it differs.
//! Time is the station's monotonic clock in seconds, passed into every call, so a replay
//! drives it in the recording's time and tests in virtual time.
//!
//! The fleet-wide decisions, which a single [`Mission`] cannot take:
//! - **Take off together.** Once every enabled drone is `Ready` (armed on its start) or has
//!   been refused, the ready ones take off at once. Refused drones stay on the ground and
//!   are reported; they are still neighbours the planner avoids if Motive sees them.
//! - **Legs.** A drone of several legs (`goals`) that has arrived at one and held `hold_s`
//!   goes on to the next: at once ([`LegMode::Independent`]), or when every drone flying a
//!   leg has arrived and held or holds at its last goal ([`LegMode::Together`]).
//! - **Land together.** Once no drone is flying, taking off or between legs, and some hold
//!   at their last goals, the holding drones land.
//! - **A pair that stays too close lands.** The safety filter holds two drones closer than
//!   `min_separation`, or stops two whose next steps would close below it plus
//!   `tracking_margin`; a planner that keeps aiming them at each other would keep them
//!   hovering for ever. After [`SEPARATION_LAND_S`] of holding for either a drone lands in
//!   place.
//! - **A drone that stops getting closer lands** ([`crate::progress`], `stall_after_s`).
//! - **Stop** (Ctrl-C, SIGTERM, the time limit): every drone lands, the drones on the ground cancel, and the
//!   flight ends when all missions have finished or `land_timeout_s` has passed.
//! - **Emergency stop** (a second Ctrl-C): an emergency stop to every connected drone.
//! - **Operator commands** while it runs ([`Flight::command`], the live view's goals and
//!   services): a new goal for one drone, land one, land all, emergency stop, hold all and
//!   resume. The rules that keep them safe live here, not in the view: a goal is checked as
//!   `rpf check` checks the file's, and a refused command changes nothing. While held, no
//!   drone goes on to its next leg; take-offs, landings and the failsafes go on.

use std::collections::VecDeque;

use rpf_fleet::{Fleet, LegMode, RigidBody};
use rpf_planner::{Method, Vec2};

use crate::mission::{Mission, Phase};
use crate::planning::{Action, Planning};
use crate::pose_store::{Freshness, Pose, PoseBounds, PoseStore, Vec3};
use crate::progress::Progress;
use crate::rate_pacer::RatePacer;
use crate::safety::SafetyEvent;
use crate::summary::FlightLog;

mod account;
mod bodies;
mod emergency;
mod event;
mod event_text;
mod messages;
mod no_progress;
mod operator;
mod output;
pub mod pose_conversions;
mod signal;
mod stops;
pub use bodies::body_of;
pub use emergency::STOP_WORD_WAIT_S;
pub use event::FlightEvent;
pub use messages::{BodySample, Forward, LinkCommand, LinkReport, OnboardPose, StopReport, Via};
pub use operator::{CommandRefused, OperatorCommand};
pub use output::FlightOutput;
pub use signal::StopSignal;

/// How long a drone may hold for separation before it lands, s.
pub const SEPARATION_LAND_S: f64 = 2.0;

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
    radios: Vec<Option<usize>>,
    /// Per radio: the runtime broadcasts its drones' poses ([`Flight::with_broadcasts`]).
    broadcasts: Vec<bool>,
    enabled: Vec<bool>,
    /// Poses come from the drones' own estimates ([`LinkReport::Pose`]), not from frames.
    onboard: bool,
    legs: LegMode,
    poses: PoseStore,
    missions: Vec<Mission>,
    planning: Planning<M>,
    batteries: Vec<Option<f64>>,
    quality: Vec<Option<f64>>,
    paces: Vec<RatePacer>,
    admitted: Vec<bool>,
    phases: Vec<Phase>,
    separation_since: Vec<Option<f64>>,
    progress: Progress,
    active: Vec<SafetyEvent>,
    previous: Vec<SafetyEvent>,
    land_timeout_s: f64,
    stop: Stop,
    /// Drones sent an emergency stop that have not said what became of it; until when.
    stop_awaited: Vec<bool>,
    stop_deadline: f64,
    unknown_bodies: u64,
    forwards: VecDeque<Forward>,
    /// The last tick's setpoints and gains not yet polled.
    tick_out: Option<output::TickOut>,
    commands: VecDeque<(usize, LinkCommand)>,
    events: VecDeque<(f64, FlightEvent)>,
    /// What an operator's command is checked against.
    rules: operator::Rules,
    time_limit: Option<f64>,
    /// Stop signals taken, and the first one's.
    signals: u32,
    stopped_by: Option<StopSignal>,
    /// The operator landed all or stopped all by a command.
    operator_stopped: bool,
    log: FlightLog,
    observed: Observed,
}

/// One tick as the log observes it, in buffers sized once.
#[derive(Debug)]
struct Observed {
    positions: Vec<Option<Vec3>>,
    phases: Vec<Phase>,
    legs: Vec<usize>,
}

impl<M: Method> Flight<M> {
    /// A flight of `fleet` planned by `planning`, starting at `now`: every enabled drone's
    /// mission begins by connecting; disabled drones are never driven.
    pub fn new(fleet: &Fleet, planning: Planning<M>, now: f64) -> Self {
        let n = fleet.drones.len();
        let on_board = |m: Mission| if fleet.mocap.onboard() { m.positioned_on_board() } else { m };
        let mut missions: Vec<Mission> =
            fleet.drones.iter().map(|d| on_board(Mission::new(d, &fleet.safety, now))).collect();
        for (m, d) in missions.iter_mut().zip(&fleet.drones) {
            if !d.enabled {
                m.land(now, 0.0); // cancels: a disabled drone's mission is over
            }
        }
        let phases = missions.iter().map(Mission::phase).collect();
        let mut flight = Flight {
            bodies: fleet.drones.iter().map(|d| d.rigid_body.clone()).collect(),
            radios: fleet.drones.iter().map(|d| d.radio).collect(),
            broadcasts: vec![false; fleet.radios.len()],
            enabled: fleet.drones.iter().map(|d| d.enabled).collect(),
            onboard: fleet.mocap.onboard(),
            legs: fleet.planner.legs,
            poses: PoseStore::new(n, &fleet.safety).with_bounds(PoseBounds::around(&fleet.arena)),
            missions,
            planning,
            batteries: vec![None; n],
            quality: vec![None; n],
            // One pace per radio, and a last one at Motive's rate for the drones over UDP,
            // whose links have no airtime to share.
            paces: fleet
                .radios
                .iter()
                .map(|r| RatePacer::new(r.pose_rate_hz))
                .chain([RatePacer::new(fleet.mocap.rate_hz)])
                .collect(),
            admitted: vec![false; fleet.radios.len() + 1],
            phases,
            separation_since: vec![None; n],
            progress: Progress::new(n, fleet.safety.stall_after_s),
            active: Vec::with_capacity(n * n),
            previous: Vec::with_capacity(n * n),
            land_timeout_s: fleet.safety.land_timeout_s,
            stop: Stop::Flying,
            stop_awaited: vec![false; fleet.drones.len()],
            stop_deadline: f64::INFINITY,
            unknown_bodies: 0,
            forwards: VecDeque::with_capacity(n),
            tick_out: None,
            commands: VecDeque::with_capacity(4 * n),
            events: VecDeque::with_capacity(4 * n),
            rules: operator::Rules::new(fleet),
            time_limit: None,
            signals: 0,
            stopped_by: None,
            operator_stopped: false,
            log: FlightLog::new(fleet),
            observed: Observed {
                positions: vec![None; n],
                phases: vec![Phase::Connecting; n],
                legs: vec![0; n],
            },
        };
        // Each enabled mission's first command, Connect.
        for i in 0..n {
            flight.drain(i);
        }
        flight
    }

    /// The flight without pre-flight gates ([`Mission::skip_preflight`]): `rpf replay`.
    #[must_use]
    pub fn without_preflight(mut self) -> Self {
        for m in &mut self.missions {
            m.skip_preflight();
        }
        self
    }

    /// The runtime broadcasts the poses of radio `r`'s drones when `broadcasting(r)`
    /// (it has a packed-pose broadcaster for it); the others' go one by one on their own
    /// links ([`Via`]).
    #[must_use]
    pub fn with_broadcasts(mut self, broadcasting: impl Fn(usize) -> bool) -> Self {
        for (r, b) in self.broadcasts.iter_mut().enumerate() {
            *b = broadcasting(r);
        }
        self
    }

    /// How drone `i`'s forwarded poses reach it; `None` when none are forwarded (a fleet
    /// positioned on board).
    pub fn forwards_via(&self, i: usize) -> Option<Via> {
        if self.onboard {
            return None;
        }
        Some(match self.radios.get(i).copied().flatten() {
            Some(radio) if self.broadcasts.get(radio).copied().unwrap_or(false) => Via::Broadcast { radio },
            _ => Via::Unicast,
        })
    }

    /// The drone a mocap body belongs to, by the rigid body name or id `fleet.toml` gives
    /// (the other way round: [`body_of`]).
    pub fn drone_of(&self, id: i32, name: Option<&str>) -> Option<usize> {
        self.bodies.iter().position(|b| bodies::is_body(b, id, name))
    }

    /// One mocap frame received at `now`: each tracked body of the fleet updates its
    /// drone's pose, and a [`FlightOutput::Forward`] is queued for every enabled drone on a
    /// radio whose `pose_rate_hz` admits this frame. Bodies that are not the fleet's are
    /// counted.
    pub fn handle_frame<'a>(&mut self, now: f64, bodies: impl IntoIterator<Item = BodySample<'a>>) {
        if self.onboard {
            // The drones position themselves: a mocap frame is no pose of theirs.
            return;
        }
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
            let (position, orientation) = pose_conversions::station_pose(&body);
            let pose = Pose { time: now, position, orientation: Some(orientation) };
            // A rejected pose (non-finite, implausible, or not newer) keeps the stored one,
            // which ages into the stale and lost failsafes; it is neither planned on nor
            // forwarded to the drone.
            if self.poses.handle_pose(drone, pose).is_err() {
                continue;
            }
            let radio = self.radios[drone];
            let pace = radio.unwrap_or(self.paces.len().saturating_sub(1));
            if self.enabled[drone]
                && self.admitted.get(pace).copied().unwrap_or(false)
                && let Some(via) = self.forwards_via(drone)
            {
                self.forwards.push_back(Forward { drone, via, position: pose.position, orientation });
            }
        }
        self.note_rejections(now);
    }

    /// Reports refused poses, rate-limited by the store.
    fn note_rejections(&mut self, now: f64) {
        while let Some(r) = self.poses.poll_rejections(now) {
            self.events.push_back((now, FlightEvent::PosesRejected(r)));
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
            LinkReport::Status(status) => {
                self.batteries[drone] = Some(status.battery_v);
                // After an emergency stop the missions stay as it found them (its report: below).
                if self.stop != Stop::Emergency {
                    self.missions[drone].handle_status(now, &status);
                    self.drain(drone);
                    self.note_phases(now);
                }
            }
            LinkReport::Stop(report) => {
                self.stop_awaited[drone] = false;
                self.events.push_back((now, FlightEvent::StopWord { drone, report }));
            }
            LinkReport::Quality(q) => self.quality[drone] = Some(q),
            LinkReport::Pose(p) if self.onboard => {
                let (position, orientation) = pose_conversions::onboard_station_pose(&p);
                let pose = Pose { time: now, position, orientation: Some(orientation) };
                // A refused estimate (non-finite, implausible) keeps the stored pose, which
                // ages into the stale and lost failsafes, as a refused Motive pose does.
                let _ = self.poses.handle_pose(drone, pose);
                self.note_rejections(now);
            }
            LinkReport::Pose(_) => {}
        }
    }

    /// The operator asks to land everything (first Ctrl-C, SIGTERM). It ends a hold: the
    /// drones land rather than hover.
    pub fn stop(&mut self, now: f64) {
        if self.stop != Stop::Flying {
            return;
        }
        self.planning.set_paused(false);
        self.stop = Stop::Landing { deadline: now + self.land_timeout_s };
        self.events.push_back((now, FlightEvent::Stop));
        for i in 0..self.missions.len() {
            let height = self.poses.latest(i).map_or(0.0, |p| p.position.z);
            self.missions[i].land(now, height);
            self.drain(i);
        }
        self.note_phases(now);
    }

    /// The 10 Hz tick: missions see their poses and deadlines, the fleet decides, the
    /// planner plans, and the commands and events it causes are queued.
    pub fn tick(&mut self, now: f64) {
        self.time_limit_due(now);
        self.tick_out = Some(output::TickOut::new(now));
        if self.stop == Stop::Emergency {
            self.stop_words_due(now);
            self.observe(now);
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
        self.progress_policy(now);
        for i in 0..self.missions.len() {
            self.drain(i);
        }
        self.note_phases(now);
        self.note_safety(now);
        self.note_rejections(now);
        if let Stop::Landing { deadline } = self.stop
            && now >= deadline
            && !self.finished()
        {
            self.events.push_back((now, FlightEvent::StopTimeout));
            self.stop = Stop::Emergency;
        }
        self.observe(now);
    }

    fn decide(&mut self, now: f64) {
        if self.stop != Stop::Flying {
            return;
        }
        let (mut undecided, mut ready, mut busy, mut holding) = (0, 0, 0, 0);
        for (m, _) in self.missions.iter().zip(&self.enabled).filter(|(_, e)| **e) {
            match m.phase() {
                Phase::Ready => ready += 1,
                Phase::Connecting
                | Phase::Configuring
                | Phase::AwaitingPose
                | Phase::Checking
                | Phase::Arming => undecided += 1,
                Phase::TakingOff | Phase::Flying => busy += 1,
                Phase::Holding if m.last_leg() => holding += 1,
                Phase::Holding => busy += 1,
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
        self.next_legs(now);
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

    /// Sends drones on to their next legs: each as soon as it has arrived and held
    /// ([`LegMode::Independent`]), or all at once when every drone flying a leg has arrived
    /// at it and held, or is at its last goal ([`LegMode::Together`]).
    fn next_legs(&mut self, now: f64) {
        if self.planning.paused() {
            // The operator's hold: nobody sets off until it ends.
            return;
        }
        let flying = |m: &Mission| matches!(m.phase(), Phase::Flying | Phase::Holding);
        if self.legs == LegMode::Together {
            let mut group = self.missions.iter().zip(&self.enabled).filter(|(m, e)| **e && flying(m));
            let all_there =
                group.all(|(m, _)| m.leg_done(now) || (m.phase() == Phase::Holding && m.last_leg()));
            if !all_there {
                return;
            }
        }
        for i in 0..self.missions.len() {
            if self.enabled[i] && self.missions[i].next_leg(now) {
                let m = &self.missions[i];
                let event = FlightEvent::Leg { drone: i, leg: m.leg(), legs: m.leg_count(), goal: m.goal() };
                self.events.push_back((now, event));
            }
        }
    }

    /// Lands a drone held close to another for [`SEPARATION_LAND_S`]. Held for any reason
    /// counts while it is that close: a hold for a stale pose between two separation holds
    /// repeats the same setpoint, and must not restart the clock (a sped-up or lossy
    /// Motive would otherwise keep a close pair hovering for ever).
    fn separation_policy(&mut self, now: f64) {
        for i in 0..self.missions.len() {
            let close = self
                .planning
                .events()
                .iter()
                .any(|e| matches!(*e, SafetyEvent::Separation { a, b, .. } | SafetyEvent::Closing { a, b, .. } if a == i || b == i));
            let held = close && matches!(self.planning.action(i), Action::Hold(..));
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
                let was = std::mem::replace(&mut self.phases[i], m.phase());
                if self.enabled[i] {
                    // The gates' figures, as the drone leaves them (to be armed, or ready).
                    let leaves_gates = matches!(was, Phase::Checking | Phase::AwaitingPose);
                    if let (true, Some(passed)) = (leaves_gates, m.preflight_passed()) {
                        self.events.push_back((now, FlightEvent::Preflight { drone: i, passed }));
                    }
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

    /// What the last tick decided for each drone (the setpoints it streams come out of
    /// [`Flight::poll_output`]).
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
        Some((self.poses.latest(i)?.position.xy() - self.missions.get(i)?.goal()).norm())
    }

    /// Drone `i`'s planned way through the map ([`Planning::way`]), for the live view.
    pub fn planned_way(&self, i: usize) -> &[Vec2] {
        self.planning.way(i)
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
        // After an emergency stop, once every drone sent one has said what became of it (or
        // the wait for its word ran out).
        (self.stop == Stop::Emergency && !self.stop_awaited.contains(&true))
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
        SafetyEvent::Closing { a, b, .. } => (4, a, b, 0),
    }
}

#[cfg(test)]
mod operator_tests;
#[cfg(test)]
mod output_tests;
#[cfg(test)]
mod progress_tests;
#[cfg(test)]
mod tests;
