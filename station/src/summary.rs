//! What a flight measured: a [`FlightLog`] the runtime feeds once per planner tick, and the
//! [`Summary`] it prints and writes as `--summary FILE.json` at the end of `rpf fly`,
//! `rpf sim` and `rpf replay`, with the [`Trajectories`] its plot draws (rpf-plot draws
//! them; this crate only says what they are).
//!
//! The figures follow the paper's metrics as `rpf eval` computes them in simulation
//! (`rpf_kinematic::Metrics`), measured here on the mocap positions rather than on a model:
//!
//! - **Distance**: the horizontal path length between successive ticks, summed over the
//!   steps that began with the drone in the air ([`Phase::TakingOff`] through
//!   [`Phase::Landing`], and [`Phase::LinkLost`] / [`Phase::LandTimeout`]); the *flying*
//!   distance sums only the steps that began in [`Phase::Flying`], the part the planner
//!   flew, which is what the paper's travelling distance l measures. A step counts for the
//!   phase it began in because that phase decided the setpoint the drone flew it under.
//! - **Smoothness** ξ: Σ_t ‖v_t − v_{t−1}‖ / ‖v_t‖ over a drone's T steps of motion while
//!   flying, divided by T, with velocities from successive positions (0 for straight lines).
//! - **Collisions**: two airborne drones closer than 2r horizontally (r the planner's safety
//!   radius) count once per contact: again only after they have separated.
//! - **Minimum separation**: the least horizontal distance between two drones that are both
//!   airborne, over the fleet and per drone.
//!
//! The log keeps every drone's trajectory for the plot, so it grows with the flight: it is
//! fed after [`crate::Planning::tick`], outside the tick's allocation-free path, and reserves
//! [`TRAJECTORY_RESERVE_S`] of samples up front so a typical flight never reallocates.

use std::fmt;

use rpf_fleet::Fleet;
use rpf_planner::Vec2;
use serde::{Deserialize, Serialize};

use crate::mission::Phase;
use crate::pose_store::Vec3;

mod plot;

pub use plot::{DroneTrajectory, Trajectories};

/// Flight time the trajectories have room for before they first grow, s: a lab flight
/// across a 4 m arena at 0.5 m/s takes well under a minute; two leaves room for takeoff,
/// holds and landing.
pub const TRAJECTORY_RESERVE_S: f64 = 120.0;

/// Below this speed a flying step is a hover, m/s: Motive's sub-millimetre noise over a
/// 0.1 s tick is about 1 cm/s in a random direction, which would count as a turn of up to
/// 2 per step in ξ. A tenth of the default planner speed keeps hovers (separation holds,
/// stale poses) out of ξ while every step at cruise speed counts.
pub const MOVING_SPEED: f64 = 0.05;

/// Whether a drone in `phase` may be in the air (as [`crate::Mission::airborne`]).
fn airborne(phase: Phase) -> bool {
    matches!(
        phase,
        Phase::TakingOff
            | Phase::Flying
            | Phase::Holding
            | Phase::Landing
            | Phase::LinkLost
            | Phase::LandTimeout
    )
}

/// One drone's measurements so far.
#[derive(Clone, Debug)]
struct Track {
    /// Horizontal positions while airborne, one per tick.
    path: Vec<Vec2>,
    /// Position and phase at the previous tick.
    last: Option<(Vec3, Phase)>,
    distance: f64,
    flying_distance: f64,
    /// The last velocity above [`MOVING_SPEED`] while flying: the one the next is compared to.
    velocity: Option<Vec2>,
    turning: f64,
    moving_steps: usize,
    flew: bool,
    arrived: bool,
    min_separation: Option<f64>,
    position: Option<Vec3>,
    /// The goal of each leg and how many legs in all.
    goals: Vec<Vec2>,
    leg_count: usize,
    /// The legs begun so far.
    legs: Vec<LegTrack>,
    /// The flying distance already given to a leg, m.
    attributed: f64,
    /// The operator's goals ([`FlightLog::redirected`]), each with the leg that flies it
    /// (a script's waypoints: one per leg; a later goal for the same leg replaces it).
    redirect: Vec<(usize, Vec2)>,
    /// Why it was landed before its goal, the first reason ([`FlightLog::note`]).
    landed_because: Option<String>,
}

/// One leg of a drone's mission so far.
#[derive(Clone, Copy, Debug, Default)]
struct LegTrack {
    arrived_at: Option<f64>,
    flying_distance: f64,
}

/// The measurements of a flight, accumulated tick by tick ([`FlightLog::observe`]).
#[derive(Clone, Debug)]
pub struct FlightLog {
    names: Vec<String>,
    enabled: Vec<bool>,
    /// Collision distance: 2r.
    contact_distance: f64,
    tracks: Vec<Track>,
    /// `contacts[a * n + b]` for a < b: whether the pair was in contact at the last tick.
    contacts: Vec<bool>,
    collisions: usize,
    min_separation: Option<f64>,
    first: Option<f64>,
    now: Option<f64>,
}

impl FlightLog {
    /// An empty log of `fleet`; drone `i` is `fleet.drones[i]` in every call.
    pub fn new(fleet: &Fleet) -> Self {
        let n = fleet.drones.len();
        let samples = (TRAJECTORY_RESERVE_S * fleet.planner.rate_hz).ceil() as usize;
        let tracks = fleet
            .drones
            .iter()
            .map(|d| Track {
                path: Vec::with_capacity(if d.enabled { samples } else { 0 }),
                last: None,
                distance: 0.0,
                flying_distance: 0.0,
                velocity: None,
                turning: 0.0,
                moving_steps: 0,
                flew: false,
                arrived: false,
                min_separation: None,
                position: None,
                goals: d.legs.clone(),
                leg_count: d.leg_count().max(1),
                legs: Vec::with_capacity(d.legs.len().min(64)),
                attributed: 0.0,
                redirect: Vec::new(),
                landed_because: None,
            })
            .collect();
        FlightLog {
            names: fleet.drones.iter().map(|d| d.name.clone()).collect(),
            enabled: fleet.drones.iter().map(|d| d.enabled).collect(),
            contact_distance: 2.0 * fleet.planner.params.safety_radius,
            tracks,
            contacts: vec![false; n * n],
            collisions: 0,
            min_separation: None,
            first: None,
            now: None,
        }
    }

    /// One tick at `now` (station clock, s): every drone's latest mocap position (`None`
    /// until Motive has seen it), its mission's phase after the tick and the leg it is on
    /// (0-based, [`crate::Mission::leg`]).
    ///
    /// # Panics
    /// If `positions`, `phases` or `legs` is not as long as the fleet.
    pub fn observe(&mut self, now: f64, positions: &[Option<Vec3>], phases: &[Phase], legs: &[usize]) {
        let n = self.tracks.len();
        assert!(
            positions.len() == n && phases.len() == n && legs.len() == n,
            "one position, phase and leg per drone of the fleet"
        );
        let dt = self.now.map(|t| now - t);
        let first = *self.first.get_or_insert(now);
        self.now = Some(now);
        for (track, ((&position, &phase), &leg)) in
            self.tracks.iter_mut().zip(positions.iter().zip(phases).zip(legs))
        {
            track.step(dt, position, phase);
            track.leg(now - first, phase, leg);
        }
        self.separations(positions, phases);
    }

    /// The operator sent drone `drone` to `goal` ([`crate::OperatorCommand::Goal`]); leg
    /// `leg` ([`crate::Mission::leg`] after the command) flies it and is the drone's last.
    /// Call it on the [`crate::FlightEvent::Command`], so that the drone counts as arrived
    /// at the operator's goal, not the file's, and its leg lists the goal it flew. A drone
    /// not in the fleet is ignored.
    pub fn redirected(&mut self, drone: usize, leg: usize, goal: Vec2) {
        let Some(track) = self.tracks.get_mut(drone) else { return };
        track.leg_count = leg.saturating_add(1);
        track.redirect.retain(|(l, _)| *l != leg);
        track.redirect.push((leg, goal));
        // Its last goal is a new one: arriving at the file's no longer counts.
        track.arrived = false;
    }

    /// A flight event: the failsafes and the operator's commands that land a drone say
    /// why it landed, for its outcome ("landed short of its goal: pose lost"). The first
    /// reason counts; a take-off again forgets it.
    pub fn note(&mut self, event: &crate::FlightEvent) {
        use crate::{FlightEvent, OperatorCommand, SafetyEvent};
        let (drone, why) = match *event {
            FlightEvent::Safety(SafetyEvent::Land { drone, reason }) => (drone, Some(reason.to_string())),
            FlightEvent::SeparationLand { drone } => (drone, Some("held for separation too long".to_owned())),
            FlightEvent::Command(OperatorCommand::Land { drone }) => {
                (drone, Some("the operator landed it".to_owned()))
            }
            FlightEvent::Command(OperatorCommand::TakeOff { drone }) => (drone, None),
            _ => return,
        };
        let Some(track) = self.tracks.get_mut(drone) else { return };
        match why {
            Some(why) => {
                track.landed_because.get_or_insert(why);
            }
            None => track.landed_because = None,
        }
    }

    /// Distances between the drones in the air, and contact onsets.
    fn separations(&mut self, positions: &[Option<Vec3>], phases: &[Phase]) {
        let n = self.tracks.len();
        for a in 0..n {
            for b in a + 1..n {
                let pair = match (positions[a], positions[b]) {
                    (Some(pa), Some(pb)) if airborne(phases[a]) && airborne(phases[b]) => {
                        Some((pa.xy() - pb.xy()).norm())
                    }
                    _ => None,
                };
                let touching = pair.is_some_and(|d| d < self.contact_distance);
                let was = std::mem::replace(&mut self.contacts[a * n + b], touching);
                if touching && !was {
                    self.collisions += 1;
                }
                if let Some(d) = pair {
                    let least = |m: Option<f64>| Some(m.map_or(d, |m| m.min(d)));
                    self.min_separation = least(self.min_separation);
                    self.tracks[a].min_separation = least(self.tracks[a].min_separation);
                    self.tracks[b].min_separation = least(self.tracks[b].min_separation);
                }
            }
        }
    }

    /// The figures so far, with `phases` (every mission's phase at the end) deciding which
    /// drones landed and how each mission ended. [`Summary::recording`] is left for the
    /// caller, which knows where the recording went.
    ///
    /// # Panics
    /// If `phases` is not as long as the fleet.
    pub fn summary(&self, phases: &[Phase]) -> Summary {
        assert_eq!(phases.len(), self.tracks.len(), "one phase per drone of the fleet");
        let drones: Vec<DroneSummary> = self
            .tracks
            .iter()
            .zip(&self.names)
            .zip(&self.enabled)
            .zip(phases)
            .map(|(((t, name), &enabled), &phase)| DroneSummary {
                name: name.clone(),
                enabled,
                outcome: outcome(enabled, phase, t.arrived, t.landed_because.as_deref()),
                arrived: t.arrived,
                landed: enabled && matches!(phase, Phase::Done | Phase::Disarming),
                distance_m: t.distance,
                flying_distance_m: t.flying_distance,
                smoothness: (t.moving_steps > 0).then(|| t.turning / t.moving_steps as f64),
                min_separation_m: t.min_separation,
                final_position: t.position.map(|p| [p.x, p.y, p.z]),
                legs: t.leg_summaries(),
            })
            .collect();
        let flown: Vec<f64> = self.tracks.iter().filter(|t| t.flew).map(|t| t.flying_distance).collect();
        let smooth: Vec<f64> = drones.iter().filter_map(|d| d.smoothness).collect();
        Summary {
            duration_s: self.now.zip(self.first).map_or(0.0, |(last, first)| last - first),
            arrived: drones.iter().filter(|d| d.arrived).count(),
            landed: drones.iter().filter(|d| d.landed).count(),
            collisions: self.collisions,
            min_separation_m: self.min_separation,
            mean_flying_distance_m: mean(&flown),
            mean_smoothness: mean(&smooth),
            recording: None,
            recorded: None,
            drones,
        }
    }

    /// The horizontal positions of drone `drone` while airborne, one per tick.
    ///
    /// # Panics
    /// If `drone` is not in the fleet.
    pub fn trajectory(&self, drone: usize) -> &[Vec2] {
        &self.tracks[drone].path
    }
}

impl Track {
    /// Leg bookkeeping at `t` s into the flight: a new leg begins when the mission's leg
    /// index moves on; a leg is arrived at when the drone first holds on it; the flying
    /// distance of this tick's step (already added by [`Track::step`]) goes to the leg.
    fn leg(&mut self, t: f64, phase: Phase, leg: usize) {
        if !matches!(phase, Phase::Flying | Phase::Holding) && self.legs.is_empty() {
            return;
        }
        while self.legs.len() <= leg {
            self.legs.push(LegTrack::default());
        }
        let flown = (self.flying_distance - self.attributed).max(0.0);
        self.attributed = self.flying_distance;
        if let Some(current) = self.legs.get_mut(leg) {
            current.flying_distance += flown;
            if phase == Phase::Holding && current.arrived_at.is_none() {
                current.arrived_at = Some(t);
            }
        }
        self.arrived |= phase == Phase::Holding && leg + 1 >= self.leg_count;
    }

    fn leg_summaries(&self) -> Vec<LegSummary> {
        if self.leg_count <= 1 {
            return Vec::new();
        }
        self.legs
            .iter()
            .enumerate()
            .map(|(k, l)| {
                let sent = self.redirect.iter().find(|(leg, _)| *leg == k).map(|(_, g)| *g);
                let g = sent.unwrap_or_else(|| {
                    self.goals.get(k % self.goals.len().max(1)).copied().unwrap_or_else(Vec2::zeros)
                });
                LegSummary { goal: [g.x, g.y], arrived_s: l.arrived_at, flying_distance_m: l.flying_distance }
            })
            .collect()
    }

    /// The step from the previous tick (`dt` s ago, `None` at the first tick) to this one.
    fn step(&mut self, dt: Option<f64>, position: Option<Vec3>, phase: Phase) {
        let last = self.last.take();
        if position.is_some() {
            self.position = position;
        }
        self.flew |= phase == Phase::Flying;
        let Some(p) = position else { return };
        self.last = Some((p, phase));
        let was = last.map(|(_, phase)| phase);
        if airborne(phase) || was.is_some_and(airborne) {
            self.path.push(p.xy());
        }
        let (Some((q, was)), Some(dt)) = (last, dt) else { return };
        let moved = p.xy() - q.xy();
        if airborne(was) {
            self.distance += moved.norm();
        }
        if was != Phase::Flying || dt <= 0.0 {
            return;
        }
        self.flying_distance += moved.norm();
        let v = moved / dt;
        let speed = v.norm();
        if speed < MOVING_SPEED {
            return;
        }
        // The first step of flight follows a vertical takeoff: it counts in T but has no
        // previous velocity to turn from (rpf_kinematic charges it against the initial heading).
        self.moving_steps += 1;
        if let Some(u) = self.velocity {
            self.turning += (v - u).norm() / speed;
        }
        self.velocity = Some(v);
    }
}

fn mean(values: &[f64]) -> Option<f64> {
    (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64)
}

/// How a drone's mission ended, in a few words.
fn outcome(enabled: bool, phase: Phase, arrived: bool, because: Option<&str>) -> String {
    if !enabled {
        return "disabled".to_owned();
    }
    match phase {
        Phase::Done | Phase::Disarming if arrived => "landed".to_owned(),
        Phase::Done | Phase::Disarming => match because {
            Some(why) => format!("landed short of its goal: {why}"),
            None => "landed short of its goal".to_owned(),
        },
        Phase::LinkLost => "link lost in flight".to_owned(),
        Phase::LandTimeout => "landing timed out".to_owned(),
        Phase::Stopped => "emergency stopped by the operator".to_owned(),
        Phase::Refused(_) => phase.to_string(),
        Phase::TakingOff | Phase::Flying | Phase::Holding | Phase::Landing => format!("still {phase}"),
        Phase::Connecting
        | Phase::Configuring
        | Phase::AwaitingPose
        | Phase::Checking
        | Phase::Arming
        | Phase::Ready => {
            format!("ended while {phase}")
        }
    }
}

/// What a flight measured, for the terminal ([`fmt::Display`]) and `--summary FILE.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// From the first tick observed to the last, s.
    pub duration_s: f64,
    /// Every drone, enabled or not, in file order.
    pub drones: Vec<DroneSummary>,
    /// Drones that reached their goal (within r: the mission held there).
    pub arrived: usize,
    /// Drones that took off and ended landed and disarmed.
    pub landed: usize,
    /// Robot–robot contacts (closer than 2r while both airborne), each counted once.
    pub collisions: usize,
    /// Least horizontal distance between two airborne drones, m.
    pub min_separation_m: Option<f64>,
    /// The planner's travelling distance averaged over the drones that flew, m.
    pub mean_flying_distance_m: Option<f64>,
    /// Smoothness ξ averaged over the drones that moved while flying.
    pub mean_smoothness: Option<f64>,
    /// Where the flight was recorded (set by the caller).
    pub recording: Option<String>,
    /// What the station handed to the recording, by kind (set by the caller): a reader of
    /// the file checks it holds them all (docs/recording.md, "Nothing lost").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recorded: Option<RecordedCounts>,
}

/// Counts of the records a flight handed to its recording.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct RecordedCounts {
    /// Planner ticks.
    pub ticks: u64,
    /// Setpoints (fly and hold actions).
    pub setpoints: u64,
    /// CRTP packets sent to drones and broadcasts on radios.
    pub crtp_packets: u64,
    /// Raw NatNet datagrams.
    pub datagrams: u64,
}

/// One drone's part of a [`Summary`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DroneSummary {
    /// Its name in the fleet file.
    pub name: String,
    /// Whether it was meant to fly.
    pub enabled: bool,
    /// How its mission ended ("landed", "refused: not at its start (0.32 m)", "link lost in
    /// flight", "landing timed out", "disabled", …).
    pub outcome: String,
    /// Whether it reached its goal.
    pub arrived: bool,
    /// Whether it took off and ended landed.
    pub landed: bool,
    /// Horizontal distance flown while airborne, m.
    pub distance_m: f64,
    /// Horizontal distance flown while the planner flew it, m (the paper's l).
    pub flying_distance_m: f64,
    /// Its smoothness ξ, if it moved while flying.
    pub smoothness: Option<f64>,
    /// Least horizontal distance to another airborne drone while it was airborne, m.
    pub min_separation_m: Option<f64>,
    /// Its last mocap position, m.
    pub final_position: Option<[f64; 3]>,
    /// Each leg begun, for a drone of several (`goals`, `repeat`); empty for one goal.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub legs: Vec<LegSummary>,
}

/// One leg of a drone's mission.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LegSummary {
    /// Its goal, m.
    pub goal: [f64; 2],
    /// When the drone arrived, s from the flight's first tick; `None` if it never did.
    pub arrived_s: Option<f64>,
    /// Horizontal distance flown by the planner on it, m.
    pub flying_distance_m: f64,
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let enabled = self.drones.iter().filter(|d| d.enabled).count();
        write!(
            f,
            "flight of {:.1} s: {}/{enabled} arrived, {}/{enabled} landed, {} collision{}",
            self.duration_s,
            self.arrived,
            self.landed,
            self.collisions,
            if self.collisions == 1 { "" } else { "s" }
        )?;
        if let Some(m) = self.min_separation_m {
            write!(f, ", min separation {m:.2} m")?;
        }
        writeln!(f)?;
        let name_w = self.drones.iter().map(|d| d.name.chars().count()).max().unwrap_or(0);
        let outcome_w = self.drones.iter().map(|d| d.outcome.chars().count()).max().unwrap_or(0);
        for d in &self.drones {
            let line = format!("  {:<name_w$}  {:<outcome_w$}", d.name, d.outcome);
            if d.distance_m > 0.0 || d.arrived || d.landed {
                write!(
                    f,
                    "{line}  {:<11}  {:.2} m ({:.2} m flying)",
                    if d.arrived { "arrived" } else { "not arrived" },
                    d.distance_m,
                    d.flying_distance_m
                )?;
                if let Some(s) = d.smoothness {
                    write!(f, "  ξ {s:.3}")?;
                }
                if let Some(m) = d.min_separation_m {
                    write!(f, "  sep {m:.2} m")?;
                }
                writeln!(f)?;
                for (k, leg) in d.legs.iter().enumerate() {
                    let [x, y] = leg.goal;
                    let at =
                        leg.arrived_s.map_or("not arrived".to_owned(), |t| format!("arrived at {t:.1} s"));
                    writeln!(
                        f,
                        "    leg {} to ({x:.2}, {y:.2}): {at}, {:.2} m flying",
                        k + 1,
                        leg.flying_distance_m
                    )?;
                }
            } else {
                writeln!(f, "{}", line.trim_end())?;
            }
        }
        if let (Some(l), Some(xi)) = (self.mean_flying_distance_m, self.mean_smoothness) {
            writeln!(f, "  mean flying distance {l:.2} m, mean smoothness ξ {xi:.3}")?;
        } else if let Some(l) = self.mean_flying_distance_m {
            writeln!(f, "  mean flying distance {l:.2} m")?;
        }
        if let Some(r) = &self.recording {
            writeln!(f, "  recording: {r}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
