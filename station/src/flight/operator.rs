//! The operator's commands while a flight runs: what the live view may ask, the rules that
//! keep each safe, and why one is refused. The rules are the flight's, not the view's, so
//! that every front end (a live view, a test, a script) is held to the same: a goal is
//! checked as `rpf check` checks the file's ([`crate::checks`]), a command that cannot be
//! carried out now is refused with the reason the operator reads, and a refused command
//! changes nothing.

use rpf_planner::{Method, Vec2};

use super::{Flight, FlightEvent, Stop};
use crate::checks::{PlaceProblem, place_problem};
use crate::fleet::{Arena, Fleet};
use crate::mission::Phase;

/// What an operator may ask of a running flight (the live view's goals and services).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OperatorCommand {
    /// Fly drone `drone` to `goal` (m, arena frame) and land there: it replaces the drone's
    /// remaining legs.
    Goal {
        /// The drone, as in `fleet.drones`.
        drone: usize,
        /// Where it goes, m.
        goal: Vec2,
    },
    /// Land one drone in place (a drone still on the ground is cancelled, as by Ctrl-C).
    Land {
        /// The drone, as in `fleet.drones`.
        drone: usize,
    },
    /// Land every drone: the same as the first Ctrl-C ([`Flight::stop`]).
    LandAll,
    /// Motors off on every connected drone: the same as the second Ctrl-C.
    EmergencyStop,
    /// Every flying drone holds where its last setpoint was, until ResumeAll.
    HoldAll,
    /// Ends a HoldAll: the drones fly on to their goals.
    ResumeAll,
}

/// Why the flight refused an operator's command; its text is the reason the operator reads.
/// A refused command changed nothing.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CommandRefused {
    /// The drone index is not the fleet's.
    #[error("no drone {drone} in the fleet ({drones} drones)")]
    NoSuchDrone {
        /// The index asked for.
        drone: usize,
        /// How many drones the fleet has.
        drones: usize,
    },
    /// The drone is `enabled = false`: the flight never drives it.
    #[error("drone \"{name}\" is disabled in fleet.toml")]
    Disabled {
        /// The drone's name.
        name: String,
    },
    /// A stop was asked: the fleet lands and takes no new course.
    #[error("the fleet is landing (a stop was asked)")]
    Stopping,
    /// An emergency stop was sent: the flight is over.
    #[error("an emergency stop was sent: the flight is over")]
    Emergency,
    /// The drone is landing or its mission is over: it takes no goal.
    #[error("drone \"{name}\" is {}: it takes no goal", state_words(*phase))]
    NoGoal {
        /// The drone's name.
        name: String,
        /// Its phase.
        phase: Phase,
    },
    /// The drone is landing already.
    #[error("drone \"{name}\" is already landing")]
    AlreadyLanding {
        /// The drone's name.
        name: String,
    },
    /// The drone is on the ground, or out of the station's hands: there is nothing to land.
    #[error("drone \"{name}\" is {} ({phase}): there is nothing to land", on_ground(*phase))]
    NothingToLand {
        /// The drone's name.
        name: String,
        /// Its phase.
        phase: Phase,
    },
    /// The goal has a NaN or infinite coordinate.
    #[error("the goal is not a finite point")]
    NotFinite,
    /// The goal lies outside the geofence (the arena shrunk by its margin).
    #[error(
        "drone \"{name}\"'s goal [{}, {}] is outside the geofence (keep x in [{}, {}] and y in [{}, {}])",
        goal.x, goal.y, min.x, max.x, min.y, max.y
    )]
    OutsideFence {
        /// The drone's name.
        name: String,
        /// The goal, m.
        goal: Vec2,
        /// The geofence's lower-left corner, m.
        min: Vec2,
        /// Its upper-right corner, m.
        max: Vec2,
    },
    /// The goal lies inside an obstacle, or closer than the safety radius r to its surface.
    #[error(
        "drone \"{name}\"'s goal is {} obstacle {obstacle} (surface distance {distance:.3} m < r = {r} m)",
        if *distance < 0.0 { "inside" } else { "too close to" }
    )]
    NearObstacle {
        /// The drone's name.
        name: String,
        /// The obstacle, 1-based as `[[arena.obstacles]]` lists them.
        obstacle: usize,
        /// The distance to its surface, m (negative inside).
        distance: f64,
        /// The safety radius, m.
        r: f64,
    },
    /// The goal is closer than `min_separation` to where another drone ends.
    #[error(
        "drone \"{name}\"'s goal is {gap:.2} m from drone \"{other}\"'s {} (min_separation {min_separation} m)",
        if *landing { "landing place" } else { "goal" }
    )]
    TooClose {
        /// The drone's name.
        name: String,
        /// The other drone's name.
        other: String,
        /// The distance, m.
        gap: f64,
        /// The fleet's `min_separation`, m.
        min_separation: f64,
        /// The other drone lands (or stands) where it is, not at a goal.
        landing: bool,
    },
    /// HoldAll while holding.
    #[error("already holding")]
    AlreadyHolding,
    /// ResumeAll without a hold.
    #[error("not holding")]
    NotHolding,
    /// An emergency stop when one was already sent.
    #[error("an emergency stop was already sent")]
    AlreadyEmergency,
}

/// How [`CommandRefused::NothingToLand`] puts a phase.
fn on_ground(phase: Phase) -> &'static str {
    match phase {
        Phase::LinkLost | Phase::LandTimeout => "out of the station's hands",
        _ => "on the ground",
    }
}

/// How [`CommandRefused::NoGoal`] puts a phase: "landing", "done", "on the ground
/// (refused: not at its start (0.32 m))".
fn state_words(phase: Phase) -> String {
    match phase {
        Phase::Refused(_) => format!("on the ground ({phase})"),
        _ => phase.to_string(),
    }
}

/// Phases that end where the drone is: it lands, stands or is lost there.
fn ends_in_place(phase: Phase) -> bool {
    matches!(
        phase,
        Phase::Landing
            | Phase::Disarming
            | Phase::Done
            | Phase::Refused(_)
            | Phase::LinkLost
            | Phase::LandTimeout
    )
}

/// What an operator's command is checked against: the fleet's names and arena, the
/// geofence margin, the safety radius and the minimum separation.
#[derive(Clone, Debug)]
pub(super) struct Rules {
    names: Vec<String>,
    arena: Arena,
    margin: f64,
    r: f64,
    min_separation: f64,
}

impl Rules {
    /// The rules of `fleet`.
    pub(super) fn new(fleet: &Fleet) -> Self {
        Rules {
            names: fleet.drones.iter().map(|d| d.name.clone()).collect(),
            arena: fleet.arena.clone(),
            margin: fleet.safety.geofence_margin,
            r: fleet.planner.params.safety_radius,
            min_separation: fleet.safety.min_separation,
        }
    }

    fn name(&self, drone: usize) -> String {
        self.names.get(drone).cloned().unwrap_or_else(|| format!("#{drone}"))
    }

    /// Why drone `drone` may not end at `goal`, as far as the arena goes.
    fn place(&self, drone: usize, goal: Vec2) -> Result<(), CommandRefused> {
        if !(goal.x.is_finite() && goal.y.is_finite()) {
            return Err(CommandRefused::NotFinite);
        }
        let margin = Vec2::new(self.margin, self.margin);
        match place_problem(&self.arena, self.margin, self.r, goal) {
            None => Ok(()),
            Some(PlaceProblem::OutsideFence) => Err(CommandRefused::OutsideFence {
                name: self.name(drone),
                goal,
                min: self.arena.min + margin,
                max: self.arena.max - margin,
            }),
            Some(PlaceProblem::NearObstacle { obstacle, distance }) => Err(CommandRefused::NearObstacle {
                name: self.name(drone),
                obstacle: obstacle.saturating_add(1),
                distance,
                r: self.r,
            }),
        }
    }
}

impl<M: Method> Flight<M> {
    /// The operator's command at `now` (the live view's goals and services), checked by the
    /// rules of [`OperatorCommand`]'s variants: an accepted one is carried out at once and
    /// reported as [`FlightEvent::Command`], before the events it causes; a refused one
    /// changes nothing and says why. Drain [`Flight::poll_command`] after it.
    pub fn command(&mut self, now: f64, command: OperatorCommand) -> Result<(), CommandRefused> {
        match command {
            OperatorCommand::Goal { drone, goal } => self.check_goal(drone, goal)?,
            OperatorCommand::Land { drone } => self.check_land(drone)?,
            OperatorCommand::LandAll | OperatorCommand::HoldAll => self.check_flying()?,
            OperatorCommand::EmergencyStop if self.emergency() => {
                return Err(CommandRefused::AlreadyEmergency);
            }
            OperatorCommand::EmergencyStop => {}
            OperatorCommand::ResumeAll if !self.held() => return Err(CommandRefused::NotHolding),
            OperatorCommand::ResumeAll => {}
        }
        if command == OperatorCommand::HoldAll && self.held() {
            return Err(CommandRefused::AlreadyHolding);
        }
        self.events.push_back((now, FlightEvent::Command(command)));
        match command {
            OperatorCommand::Goal { drone, goal } => {
                if let Some(m) = self.missions.get_mut(drone) {
                    m.redirect(now, goal);
                }
                self.note_phases(now);
            }
            OperatorCommand::Land { drone } => {
                let height = self.poses.latest(drone).map_or(0.0, |p| p.position.z);
                if let Some(m) = self.missions.get_mut(drone) {
                    m.land(now, height);
                    self.drain(drone);
                }
                self.note_phases(now);
            }
            OperatorCommand::LandAll => self.stop(now),
            OperatorCommand::EmergencyStop => self.emergency_stop(now),
            OperatorCommand::HoldAll => self.planning.set_paused(true),
            OperatorCommand::ResumeAll => self.planning.set_paused(false),
        }
        Ok(())
    }

    /// Whether the operator's hold is on (HoldAll until ResumeAll, a stop or an emergency
    /// stop): the live view shows it, and offers ResumeAll.
    pub fn held(&self) -> bool {
        self.planning.paused()
    }

    /// Refuses fleet-wide commands once the fleet is stopping.
    fn check_flying(&self) -> Result<(), CommandRefused> {
        match self.stop {
            Stop::Flying => Ok(()),
            Stop::Landing { .. } => Err(CommandRefused::Stopping),
            Stop::Emergency => Err(CommandRefused::Emergency),
        }
    }

    /// The drone exists and is enabled.
    fn check_drone(&self, drone: usize) -> Result<Phase, CommandRefused> {
        let drones = self.missions.len();
        let Some(m) = self.missions.get(drone) else {
            return Err(CommandRefused::NoSuchDrone { drone, drones });
        };
        if !self.enabled.get(drone).copied().unwrap_or(false) {
            return Err(CommandRefused::Disabled { name: self.rules.name(drone) });
        }
        Ok(m.phase())
    }

    fn check_land(&self, drone: usize) -> Result<(), CommandRefused> {
        let phase = self.check_drone(drone)?;
        if self.stop == Stop::Emergency {
            return Err(CommandRefused::Emergency);
        }
        let name = || self.rules.name(drone);
        match phase {
            Phase::Landing => Err(CommandRefused::AlreadyLanding { name: name() }),
            Phase::Disarming | Phase::Done | Phase::Refused(_) | Phase::LinkLost | Phase::LandTimeout => {
                Err(CommandRefused::NothingToLand { name: name(), phase })
            }
            _ => Ok(()),
        }
    }

    /// The goal rules: the drone takes goals, the goal is sound in the arena, and it keeps
    /// `min_separation` from where every other drone ends.
    fn check_goal(&self, drone: usize, goal: Vec2) -> Result<(), CommandRefused> {
        let phase = self.check_drone(drone)?;
        self.check_flying()?;
        if ends_in_place(phase) {
            return Err(CommandRefused::NoGoal { name: self.rules.name(drone), phase });
        }
        self.rules.place(drone, goal)?;
        for (j, m) in self.missions.iter().enumerate() {
            if j == drone || !self.enabled.get(j).copied().unwrap_or(false) {
                continue;
            }
            let landing = ends_in_place(m.phase());
            let end =
                if landing { self.poses.latest(j).map(|p| p.position.xy()) } else { Some(m.final_goal()) };
            let Some(end) = end else { continue };
            let gap = (goal - end).norm();
            if gap < self.rules.min_separation {
                return Err(CommandRefused::TooClose {
                    name: self.rules.name(drone),
                    other: self.rules.name(j),
                    gap,
                    min_separation: self.rules.min_separation,
                    landing,
                });
            }
        }
        Ok(())
    }
}
