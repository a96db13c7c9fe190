//! The station's planner tick: one snapshot of the fleet, the configured planner, the
//! setpoints, the safety filter and the mission hand-offs, once per `1/rate_hz`.
//!
//! [`Planning::tick`] is the sans-IO heart of the 10 Hz loop that `rpf fly`, `rpf sim` and
//! `rpf replay` share: the runtime pushes the time, the [`PoseStore`], the missions and the
//! battery voltages in, then pulls each drone's [`Action`], the [`SafetyEvent`]s and the
//! planner's gains out. docs/station.md describes the loop.
//!
//! - **One snapshot, latest value wins.** Every drone with a pose, however old, enters the
//!   snapshot at its latest position: drones on the ground, taking off, landing, arrived or
//!   with a lost link are neighbours the others plan around. A drone refused before take-off
//!   that Motive never saw enters at its start: its pad is occupied. Only drones in
//!   [`Phase::Flying`] are planned.
//! - **Setpoints.** A planned command (a 2-D velocity at the configured speed) becomes a
//!   position ahead of where Motive sees the drone, `p + v · lookahead_s`, at the
//!   drone's flight altitude, with the yaw it had when it started streaming.
//! - **Failsafes.** The [`SafetyFilter`] turns each setpoint into fly, hold or land. A land
//!   verdict is latched at once by the drone's [`Mission`] ([`Mission::land`]), whose
//!   [`Mission::poll_command`] then yields the landing; arrival is reported with
//!   [`Mission::arrived`].
//! - **No allocation per tick** once built (tests/alloc.rs), with the RPF, APF and PPO
//!   methods; ORCA allocates inside `dodgy_2d`.
//!
//! ```
//! use rpf_station::{Action, DroneStatus, Fleet, Mission, MissionInput, Planning, Pose, PoseStore};
//! use rpf_station::{SupervisorState, Vec3};
//!
//! let fleet = Fleet::from_toml(r#"
//! [mocap]
//! server = "192.168.1.10"
//! [[radio]]
//! dongle = 0
//! channel = 80
//! [arena]
//! min = [-2.0, -2.0]
//! max = [2.0, 2.0]
//! ceiling = 2.0
//! [planner]
//! method = "apf"
//! [[drone]]
//! name = "cf1"
//! uri = "radio://0/80/2M/E7E7E7E701"
//! start = [-1.0, 0.0]
//! goal = [1.0, 0.0]
//! "#, "fleet.toml")?;
//! let mut planning = Planning::new(&fleet, None)?; // APF: no policy
//! let mut poses = PoseStore::new(1, &fleet.safety);
//! let mut missions = vec![Mission::new(&fleet.drones[0], &fleet.safety, 0.0)];
//! let mut seen = |poses: &mut PoseStore, t: f64, z: f64| {
//!     poses.handle_pose(0, Pose { time: t, position: Vec3::new(-1.0, 0.0, z), orientation: None })
//! };
//! // The link and Motive take the mission to `Flying`.
//! missions[0].handle_input(0.1, MissionInput::Connected);
//! missions[0].handle_input(0.2, MissionInput::Configured);
//! // The pre-flight gates: a settled filter on Motive's pose for a second, a good battery.
//! let estimate = Vec3::new(-1.0, 0.0, 0.03);
//! let status = DroneStatus {
//!     battery_v: 4.1,
//!     estimate,
//!     position_variance_m2: [1e-5; 3],
//!     supervisor: SupervisorState::READY,
//! };
//! missions[0].handle_status(0.2, &status);
//! missions[0].handle_status(1.3, &status);
//! seen(&mut poses, 1.3, 0.03)?;
//! missions[0].handle_pose(1.3, poses.latest(0), poses.freshness(0, 1.3));
//! missions[0].handle_input(1.4, MissionInput::Armed);
//! missions[0].take_off(1.5);
//! planning.tick(1.5, &poses, &mut missions, &[Some(4.1)]);
//! assert_eq!(planning.action(0), Action::Idle); // the high-level takeoff flies itself
//! seen(&mut poses, 3.0, 1.0)?;
//! missions[0].handle_pose(3.0, poses.latest(0), poses.freshness(0, 3.0));
//! planning.tick(3.0, &poses, &mut missions, &[Some(4.1)]);
//! // Half a second at 0.5 m/s (lookahead_s) towards the goal, at the flight altitude.
//! let Action::Fly(setpoint) = planning.action(0) else { panic!("{:?}", planning.action(0)) };
//! assert!((setpoint.position - Vec3::new(-0.75, 0.0, 1.0)).norm() < 1e-9);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::sync::Arc;

use rpf_fleet::{Fleet, Planner};
use rpf_planner::{
    Apf, BuildError, Command, FastPolicy, Method, MethodBuilder, MethodName, Obstacles, OrcaOptions, Params,
    PolicySource, RobotState, RpfOptions, SamplingError, Vec2, method::KindMismatch,
};

use crate::mission::{LANDED_HEIGHT, LEG_CLIMB_SPEED, Mission, Phase, TAKEOFF_TOLERANCE};
use crate::pose_store::{PoseStore, Vec3};
use crate::safety::{DroneTick, HoldReason, LandReason, SafetyEvent, SafetyFilter, SafetyVerdict};

/// A position setpoint for the drone's commander.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setpoint {
    /// Where to be, m, Z-up world frame.
    pub position: Vec3,
    /// Heading to keep, rad, counter-clockwise from +x (the link converts to degrees).
    pub yaw: f64,
}

/// What the runtime sends one drone this tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Action {
    /// Stream this setpoint: the planner's next step.
    Fly(Setpoint),
    /// Stream this setpoint, the last one sent, again.
    Hold(Setpoint, HoldReason),
    /// The drone lands: its [`Mission`] was told, and its [`Mission::poll_command`] now yields
    /// the notify-setpoint-stop and the landing to send. No setpoint this tick.
    Land(LandReason),
    /// Send no setpoint: the drone is on the ground, in a high-level takeoff or landing, or
    /// out of reach (link lost).
    Idle,
}

impl Action {
    /// The setpoint to stream, if any.
    pub fn setpoint(&self) -> Option<&Setpoint> {
        match self {
            Action::Fly(s) | Action::Hold(s, _) => Some(s),
            Action::Land(_) | Action::Idle => None,
        }
    }
}

/// Why the configured planner could not be built.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MethodError {
    /// The policy is of the other kind (a `turn` policy for `rpf`, a `gains` one for `ppo`).
    #[error("{policy}: {source}")]
    Kind {
        /// The configured policy.
        policy: PolicySource,
        /// What was expected and found.
        source: KindMismatch,
    },
    /// The product planner's settings are out of range (the planner's rate).
    #[error("{0}")]
    Shield(#[from] rpf_planner::ShieldError),
    /// A method that needs a policy was given none.
    #[error("method {0} needs a trained policy and none was given")]
    NoPolicy(MethodName),
    /// `gains = "sampled"` with a policy that records no noise to sample with.
    #[error("{policy}: {source}; set gains = \"mean\" in [planner] to fly its mean")]
    Sampling {
        /// The configured policy.
        policy: PolicySource,
        /// Why.
        source: SamplingError,
    },
    /// Any other reason rpf-planner's [`MethodBuilder`] gives.
    #[error(transparent)]
    Build(BuildError),
}

/// The planner `[planner]` names, ready to tick, flying `policy`: the one `rpf` and `ppo`
/// need, loaded and cross-checked by the caller (rpf-policy's `policy_for`, where the fleet
/// file is read, so that this crate links no ONNX runtime); `None` for `apf` and `orca`,
/// which ignore it. Simulations and tests pass [`rpf_planner::PolicyWeights::random`] or a
/// policy they trained. `apf` takes the fixed gains; `orca` steps at the planner's rate.
pub fn method_with_policy(
    planner: &Planner,
    policy: Option<Arc<FastPolicy>>,
) -> Result<Box<dyn Method + Send>, MethodError> {
    let tick_s = 1.0 / planner.rate_hz;
    let mut builder = MethodBuilder::new(planner.method, tick_s);
    builder
        .gains(planner.gains)
        .apf(Apf { eta: planner.apf_gains.0, lambda: planner.apf_gains.1 })
        .orca(OrcaOptions { time_step: tick_s, ..OrcaOptions::default() })
        .rpf(station_rpf_options(tick_s));
    builder.build(policy).map_err(|e| match e {
        BuildError::NoPolicy(method) => MethodError::NoPolicy(method),
        BuildError::Kind(source) => MethodError::Kind { policy: planner.policy.clone(), source },
        BuildError::Sampling(source) => MethodError::Sampling { policy: planner.policy.clone(), source },
        BuildError::Shield(e) => MethodError::Shield(e),
        other => MethodError::Build(other),
    })
}

/// `[planner] gains` as rpf-planner's [`rpf_planner::Gains`], which builds the method: the
/// fleet file's enum has the same two kinds and fields.
/// The product planner as the station flies it: the shield's guarantee holds for the
/// setpoints, and a Crazyflie follows its setpoint with a lag (its position controller
/// turns the lead into speed over about 0.5 s, docs/station.md), so the station keeps
/// more room than the kinematic evaluation: 0.1 m between drones beyond 2r and 0.05 m
/// from surfaces beyond r, closing at most a quarter of a gap per tick so that drones
/// slow over about a second, which their controllers follow. Measured on the simulated
/// Crazyflie: 24 drones on a ring of 5 m keep 0.30 m apart (docs/rpf.md).
pub fn station_rpf_options(tick_s: f64) -> RpfOptions {
    let mut o = RpfOptions::default().with_step(tick_s);
    o.shield.robot_margin_m = 0.1;
    o.shield.obstacle_margin_m = 0.05;
    o.shield.closing_rate = 0.25;
    o
}

/// How the tick treats a drone, from its mission phase.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Role {
    /// Flying: planned; the tick streams its setpoints and applies every verdict.
    Flying,
    /// Arrived: holding its last setpoint, with every verdict applied.
    Holding,
    /// In the high-level takeoff: nothing to stream, but a land verdict lands it.
    TakingOff,
    /// In the air out of the tick's hands (landing, link lost, landing timed out): an
    /// obstacle and a separation partner only.
    Passenger,
    /// On the ground.
    Ground,
}

impl Role {
    fn streams(self) -> bool {
        matches!(self, Role::Flying | Role::Holding)
    }

    fn of(phase: Phase) -> Role {
        match phase {
            Phase::Flying => Role::Flying,
            Phase::Holding => Role::Holding,
            Phase::TakingOff => Role::TakingOff,
            Phase::Landing | Phase::LinkLost | Phase::LandTimeout => Role::Passenger,
            _ => Role::Ground,
        }
    }
}

/// What the tick remembers of a drone between ticks.
#[derive(Clone, Copy, Debug)]
struct Memory {
    /// The planner's heading, kept while it hovers (the observation's local frame).
    heading: f64,
    /// The setpoint last streamed, which a hold repeats; `None` until it streams.
    last: Option<Setpoint>,
}

/// The station's planner tick over a fleet, with method `M` (by default the one
/// `[planner]` names, boxed). Every buffer is sized for the fleet at construction.
///
/// Drone `i` is `fleet.drones[i]` everywhere: in the [`PoseStore`], the missions, the
/// batteries and the outputs. A disabled drone keeps a mission that is never driven (it
/// stays [`Phase::Connecting`], so it is never planned); if Motive reports it anyway, it is
/// a neighbour like any other body in the arena.
///
/// The runtime's order every `1/rate_hz` (docs/station.md): feed the missions their poses
/// and timeouts, call [`Planning::tick`], stream each [`Action::setpoint`], send what each
/// mission's [`Mission::poll_command`] yields (the landings the tick latched among them),
/// record [`Planning::events`] and [`Planning::gains`].
pub struct Planning<M = Box<dyn Method + Send>> {
    method: M,
    planner: rpf_planner::FleetTick,
    filter: SafetyFilter,
    params: Params,
    lead_s: f64,
    tick_s: f64,
    obstacles: Obstacles,
    heights: Vec<f64>,
    starts: Vec<Vec2>,
    /// The enabled drones: one refused before take-off still stands on its pad.
    enabled: Vec<bool>,
    memory: Vec<Memory>,
    // The snapshot, the goals the planner sees and its commands, one per drone with a pose.
    robots: Vec<RobotState>,
    /// Drone index of each robot of the snapshot: the method keeps per-drone state by it.
    robot_ids: Vec<usize>,
    robot_goals: Vec<Vec2>,
    commands: Vec<Command>,
    // Per drone: its index in the snapshot, its role, the filter's input, the yaw it holds
    // and the filter's verdict.
    slot: Vec<Option<usize>>,
    roles: Vec<Role>,
    ticks: Vec<DroneTick>,
    yaws: Vec<f64>,
    verdicts: Vec<SafetyVerdict>,
    // The outputs of the last tick.
    actions: Vec<Action>,
    gains: Vec<Option<(f64, f64)>>,
    events: Vec<SafetyEvent>,
    now: Option<f64>,
    /// The operator's hold ([`Planning::set_paused`]).
    paused: bool,
}

impl<M> std::fmt::Debug for Planning<M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Planning")
            .field("drones", &self.heights.len())
            .field("now", &self.now)
            .field("actions", &self.actions)
            .finish_non_exhaustive()
    }
}

impl Planning {
    /// The tick of `fleet` with its configured method flying `policy` ([`method_with_policy`]:
    /// the caller loaded the policy, never on the tick path).
    pub fn new(fleet: &Fleet, policy: Option<Arc<FastPolicy>>) -> Result<Self, MethodError> {
        Ok(Planning::with_method(fleet, method_with_policy(&fleet.planner, policy)?))
    }
}

impl<M: Method> Planning<M> {
    /// The tick of `fleet` with `method` (tests inject their own; simulations pass a policy
    /// through [`method_with_policy`]).
    pub fn with_method(fleet: &Fleet, mut method: M) -> Self {
        let n = fleet.drones.len();
        method.reserve(n);
        let memory = fleet
            .drones
            .iter()
            .map(|d| Memory { heading: RobotState::facing(d.start, d.goal()).heading, last: None })
            .collect();
        // The filter emits at most two events per drone (a battery warning and a hold or a
        // landing) and one per pair: with this capacity the event buffer never grows.
        let events = n * n.saturating_sub(1) / 2 + 2 * n;
        Planning {
            method,
            planner: rpf_planner::FleetTick::with_capacity(n),
            filter: SafetyFilter::new(fleet),
            params: fleet.planner.params,
            lead_s: fleet.planner.lookahead_s.max(1.0 / fleet.planner.rate_hz),
            tick_s: 1.0 / fleet.planner.rate_hz,
            obstacles: SafetyFilter::planner_obstacles(fleet),
            heights: fleet.drones.iter().map(|d| d.takeoff_height).collect(),
            starts: fleet.drones.iter().map(|d| d.start).collect(),
            enabled: fleet.drones.iter().map(|d| d.enabled).collect(),
            memory,
            robots: Vec::with_capacity(n),
            robot_ids: Vec::with_capacity(n),
            robot_goals: Vec::with_capacity(n),
            commands: Vec::with_capacity(n),
            slot: vec![None; n],
            roles: vec![Role::Ground; n],
            ticks: Vec::with_capacity(n),
            yaws: vec![0.0; n],
            verdicts: vec![SafetyVerdict::Ground; n],
            actions: vec![Action::Idle; n],
            gains: vec![None; n],
            events: Vec::with_capacity(events),
            now: None,
            paused: false,
        }
    }

    /// One planner tick at `now` (station clock, s) over the latest poses, the missions
    /// (`missions[i]` for drone `i`) and the latest battery voltages. Afterwards
    /// [`Planning::actions`], [`Planning::events`] and [`Planning::gains`] hold this tick's
    /// outputs, and missions that arrived or must land have been told.
    ///
    /// Allocation-free when `M` is (RPF, APF, PPO).
    ///
    /// # Panics
    /// If `poses`, `missions` or `batteries` is not as long as the fleet.
    pub fn tick(&mut self, now: f64, poses: &PoseStore, missions: &mut [Mission], batteries: &[Option<f64>]) {
        let n = self.heights.len();
        assert!(
            poses.len() == n && missions.len() == n && batteries.len() == n,
            "one pose slot, mission and battery per drone of the fleet"
        );
        self.now = Some(now);
        self.snapshot(poses, missions);
        self.planner.tick_with_ids(
            &mut self.method,
            &self.params,
            &self.obstacles,
            &self.robots,
            &self.robot_ids,
            &self.robot_goals,
            &mut self.commands,
        );
        self.filter_input(now, poses, batteries);
        let roles = &self.roles;
        let events = &mut self.events;
        events.clear();
        self.filter.filter(&self.ticks, &mut self.verdicts, |e| {
            let keep = match e {
                SafetyEvent::Separation { .. }
                | SafetyEvent::Closing { .. }
                | SafetyEvent::BatteryLow { .. } => true,
                SafetyEvent::Hold { drone, .. } => roles[drone].streams(),
                SafetyEvent::Land { drone, .. } => roles[drone].streams() || roles[drone] == Role::TakingOff,
            };
            if keep {
                events.push(e);
            }
        });
        self.apply(now, missions);
    }

    /// Fills the snapshot: every drone with a pose, at its latest position; goals only for
    /// the drones that fly, the others get their own position as goal, which
    /// [`rpf_planner::plan`] answers with a hold without asking the method.
    fn snapshot(&mut self, poses: &PoseStore, missions: &[Mission]) {
        self.robots.clear();
        self.robot_ids.clear();
        self.robot_goals.clear();
        for (i, mission) in missions.iter().enumerate() {
            self.roles[i] = match Role::of(mission.phase()) {
                // The operator's hold: the drone streams its last setpoint again, unplanned,
                // as an arrived one does; the filter still judges it.
                Role::Flying if self.paused => Role::Holding,
                role => role,
            };
            // A leg's height is flown at a bounded rate; a new take-off starts afresh (docs/live.md).
            let (height, step) = (&mut self.heights[i], LEG_CLIMB_SPEED * self.tick_s);
            match self.roles[i] {
                Role::Flying => *height += (mission.height() - *height).clamp(-step, step),
                Role::Ground | Role::TakingOff => {
                    (*height, self.memory[i].last) = (mission.takeoff_height(), None)
                }
                Role::Holding | Role::Passenger => {}
            }
            self.slot[i] = None;
            // A drone refused before take-off that Motive does not see (untracked, never
            // seen) still stands on its pad: the others plan around the pad.
            let pad = self.enabled[i] && matches!(mission.phase(), Phase::Refused(_));
            let (position, velocity) = match poses.latest(i) {
                Some(pose) => (pose.position.xy(), poses.velocity(i).xy()),
                None if pad => (self.starts[i], Vec2::zeros()),
                None => continue,
            };
            self.slot[i] = Some(self.robots.len());
            self.robots.push(RobotState { position, heading: self.memory[i].heading, velocity });
            self.robot_ids.push(i);
            let planned = self.roles[i] == Role::Flying;
            self.robot_goals.push(if planned { mission.goal() } else { position });
        }
        self.commands.clear();
        self.commands.extend(self.robots.iter().map(Command::hold));
    }

    /// The planned setpoint of drone `i` and what the filter must know of it.
    fn filter_input(&mut self, now: f64, poses: &PoseStore, batteries: &[Option<f64>]) {
        self.ticks.clear();
        for (i, &battery_v) in batteries.iter().enumerate() {
            let position = poses.latest(i).map(|p| p.position);
            let height = self.heights[i];
            let here = position.map_or_else(
                || Vec3::new(self.starts[i].x, self.starts[i].y, height),
                |p| Vec3::new(p.x, p.y, height),
            );
            let last = self.memory[i].last.map_or(here, |s| s.position);
            // The yaw held: the one the drone had when it began to stream.
            self.yaws[i] = self.memory[i].last.map_or_else(
                || poses.latest(i).and_then(|p| p.orientation).map_or(0.0, |q| q.euler_angles().2),
                |s| s.yaw,
            );
            let mut next = position;
            let planned = match (self.roles[i], self.slot[i]) {
                (Role::Flying, Some(k)) => {
                    // The planned velocity times the lead, ahead of where Motive sees the
                    // drone. The lead is a control device, not a plan: where the drone gets
                    // to in one tick stays inside the fence, only the lead reaches out, the
                    // setpoint is pulled back in (the drone slows at the fence) rather than
                    // landing it. A one-tick step out of the fence still lands.
                    let velocity = self.commands[k].velocity;
                    let lead = Vec3::new(
                        here.x + velocity.x * self.lead_s,
                        here.y + velocity.y * self.lead_s,
                        height,
                    );
                    let step = Vec3::new(
                        here.x + velocity.x * self.tick_s,
                        here.y + velocity.y * self.tick_s,
                        height,
                    );
                    next = Some(step);
                    let finite = lead.iter().all(|c| c.is_finite());
                    if finite && !self.filter.inside_fence(&lead) && self.filter.inside_fence(&step) {
                        self.filter.clamp_to_fence(lead)
                    } else {
                        lead
                    }
                }
                (Role::Flying | Role::Holding, _) => last,
                // Not streamed: only the drone's own position goes through the geofence.
                _ => position.unwrap_or(here),
            };
            // On the floor, and not merely flying low: below a landed drone's markers and
            // well under its own altitude.
            let floor = LANDED_HEIGHT.min(height - TAKEOFF_TOLERANCE);
            let down = self.roles[i].streams() && position.is_some_and(|p| p.z <= floor);
            self.ticks.push(DroneTick {
                airborne: self.roles[i] != Role::Ground,
                freshness: poses.freshness(i, now),
                position,
                battery_v,
                planned,
                last_setpoint: last,
                down,
                next,
                stop: here,
            });
        }
    }

    /// Turns the verdicts into actions, and tells the missions.
    fn apply(&mut self, now: f64, missions: &mut [Mission]) {
        for (i, mission) in missions.iter_mut().enumerate() {
            let flying = self.roles[i] == Role::Flying;
            let command = self.slot[i].filter(|_| flying).map(|k| self.commands[k]);
            self.gains[i] = command.and_then(|c| c.info.gains);
            let yaw = self.yaws[i];
            let height = self.ticks[i].position.map_or(self.heights[i], |p| p.z);
            self.actions[i] = match (self.roles[i], self.verdicts[i]) {
                (Role::Flying | Role::Holding, SafetyVerdict::Fly(position)) => {
                    let setpoint = Setpoint { position, yaw };
                    self.memory[i].last = Some(setpoint);
                    if let Some(c) = command {
                        if c.heading.is_finite() {
                            self.memory[i].heading = c.heading;
                        }
                        if c.info.arrived {
                            mission.arrived(now);
                        }
                    }
                    Action::Fly(setpoint)
                }
                (Role::Flying | Role::Holding, SafetyVerdict::Hold(position, reason)) => {
                    let setpoint = Setpoint { position, yaw };
                    self.memory[i].last = Some(setpoint);
                    Action::Hold(setpoint, reason)
                }
                (Role::Flying | Role::Holding | Role::TakingOff, SafetyVerdict::Land(reason)) => {
                    mission.land(now, height);
                    Action::Land(reason)
                }
                _ => Action::Idle,
            };
        }
    }

    /// What to send drone `drone` this tick.
    ///
    /// # Panics
    /// If `drone` is not in the fleet.
    pub fn action(&self, drone: usize) -> Action {
        self.actions[drone]
    }

    /// What to send every drone this tick, by drone index.
    pub fn actions(&self) -> &[Action] {
        &self.actions
    }

    /// What the safety filter saw this tick (conditions are reported on every tick they
    /// hold; the runtime logs changes). Holds and landings are reported only for the drones
    /// the tick commands; separations and battery warnings for every drone in the air.
    pub fn events(&self) -> &[SafetyEvent] {
        &self.events
    }

    /// The gains (η, λ) the planner used for each drone this tick (`None` for drones not
    /// planned, and for methods without gains).
    pub fn gains(&self) -> &[Option<(f64, f64)>] {
        &self.gains
    }

    /// The operator's hold (`HoldAll`, [`crate::Flight::command`]): while paused, every flying
    /// drone is ticked as an arrived one, unplanned, holding where it is when the hold begins
    /// (not at its last setpoint, which leads it by `lookahead_s`). Everything else goes on:
    /// takeoffs, landings and every failsafe, which judge the held setpoint as any other.
    pub fn set_paused(&mut self, paused: bool) {
        for (m, role) in self.memory.iter_mut().zip(&self.roles) {
            m.last = if paused && !self.paused && *role == Role::Flying { None } else { m.last };
        }
        self.paused = paused;
    }

    /// Whether the operator's hold is on ([`Planning::set_paused`]).
    pub fn paused(&self) -> bool {
        self.paused
    }

    /// The time of the last tick.
    pub fn now(&self) -> Option<f64> {
        self.now
    }

    /// Drone `drone`'s planned way as of the last tick: the waypoints through the fleet
    /// file's map from the one it flies to on, its goal last (empty for a method without
    /// guidance, or before the drone's first planned tick). Borrowed, so a live view can read
    /// it every tick without allocating.
    pub fn way(&self, drone: usize) -> &[Vec2] {
        self.method.way(drone)
    }

    /// The method, for a simulation or test that changes it between ticks.
    pub fn method_mut(&mut self) -> &mut M {
        &mut self.method
    }
}

#[cfg(test)]
mod tests;
