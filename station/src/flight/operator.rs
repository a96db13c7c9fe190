//! The operator's commands while a flight runs: what the live view may ask, the rules that
//! keep each safe, and why one is refused. The rules are the flight's, not the view's, so
//! that every front end (a live view, a test, a script) is held to the same: a goal is
//! checked as `rpf check` checks the file's (`rpf_fleet`'s checks), a command that cannot be
//! carried out now is refused with the reason the operator reads, and a refused command
//! changes nothing.
//!
//! The mission rules for drones the operator lands or takes off one by one (docs/live.md,
//! "Mission rules"): a drone on the ground (landed, refused, stopped) is a neighbour the
//! planner flies around and every new goal keeps `min_separation` from; the others do not
//! wait for it: the fleet lands together once every drone *in the air* holds at its last
//! goal, and the flight ends once every mission has ended. A landed drone may take off
//! again ([`OperatorCommand::TakeOff`]) while the flight runs: it hovers where it stands
//! until it is sent a goal.

use rpf_fleet::{Fleet, Geofence, PlaceProblem, place_problem};
use rpf_planner::{Method, Obstacle, Vec2};

use super::{Flight, FlightEvent, LinkCommand, Stop};
use crate::mission::Phase;

mod refused;
pub use refused::CommandRefused;
use refused::ends_in_place;

/// The lowest height a goal's `z` may ask, m: well above the 0.1 m at which the station
/// reads a drone as down ([`crate::mission::LANDED_HEIGHT`] and the take-off tolerance), and
/// out of most of the ground effect.
pub const MIN_LEG_HEIGHT: f64 = 0.3;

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
        /// The height it flies the leg at, m (`None`: the height it flies at now). The
        /// climb or descent is flown along the leg at [`crate::mission::LEG_CLIMB_SPEED`]:
        /// separation is kept horizontally whatever the heights, so it meets no drone.
        z: Option<f64>,
    },
    /// Part `part` of `parts` of a batch of goals checked together (a swap: each goal
    /// alone would end at the other drone's goal). Parts 0 to `parts - 1` come in order,
    /// one per drone; the last checks the whole batch against the others and itself, as
    /// `rpf check` checks the fleet file's goals, and carries it out or refuses all of it.
    BatchGoal {
        /// The drone, as in `fleet.drones`.
        drone: usize,
        /// Where it goes, m.
        goal: Vec2,
        /// Its leg's height, m, as for [`OperatorCommand::Goal`].
        z: Option<f64>,
        /// This part, from 0.
        part: usize,
        /// How many parts the batch has.
        parts: usize,
    },
    /// Land one drone in place (a drone still on the ground is cancelled, as by Ctrl-C).
    Land {
        /// The drone, as in `fleet.drones`.
        drone: usize,
    },
    /// A drone that landed takes off again and hovers where it stands (the module docs).
    TakeOff {
        /// The drone, as in `fleet.drones`.
        drone: usize,
    },
    /// Motors off on one drone: it falls, and only a reboot flies it again.
    StopDrone {
        /// The drone, as in `fleet.drones`.
        drone: usize,
    },
    /// Land every drone: the same as the first Ctrl-C ([`Flight::stop`]).
    LandAll,
    /// Motors off on every connected drone: the same as the second Ctrl-C.
    EmergencyStop,
    /// Every flying drone holds where it is when the hold begins, until ResumeAll.
    HoldAll,
    /// Ends a HoldAll: the drones fly on to their goals.
    ResumeAll,
}

/// One goal of a batch, checked alone and waiting for the rest.
#[derive(Clone, Copy, Debug)]
struct Staged {
    drone: usize,
    goal: Vec2,
    z: Option<f64>,
}

/// What an operator's command is checked against: the fleet's names, geofence and
/// obstacles, the safety radius and the minimum separation; and the batch of goals
/// being received.
#[derive(Clone, Debug)]
pub(super) struct Rules {
    names: Vec<String>,
    fence: Geofence,
    obstacles: Vec<Obstacle>,
    r: f64,
    min_separation: f64,
    staged: Vec<Staged>,
    parts: usize,
}

impl Rules {
    /// The rules of `fleet`.
    pub(super) fn new(fleet: &Fleet) -> Self {
        Rules {
            names: fleet.drones.iter().map(|d| d.name.clone()).collect(),
            fence: Geofence::of(fleet),
            obstacles: fleet.arena.obstacles.clone(),
            r: fleet.planner.params.safety_radius,
            min_separation: fleet.safety.min_separation,
            staged: Vec::with_capacity(fleet.drones.len()),
            parts: 0,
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
        match place_problem(&self.fence, &self.obstacles, self.r, goal) {
            None => Ok(()),
            Some(PlaceProblem::OutsideFence) => Err(CommandRefused::OutsideFence {
                name: self.name(drone),
                goal,
                min: self.fence.min(),
                max: self.fence.max(),
            }),
            Some(PlaceProblem::NearObstacle { obstacle, distance }) => Err(CommandRefused::NearObstacle {
                name: self.name(drone),
                obstacle: obstacle.saturating_add(1),
                distance,
                r: self.r,
            }),
        }
    }

    /// Why drone `drone` may not fly at height `z`: below [`MIN_LEG_HEIGHT`], or at or
    /// above the geofence's top (as `rpf check` judges a take-off height).
    fn height(&self, drone: usize, z: Option<f64>) -> Result<(), CommandRefused> {
        let Some(z) = z else { return Ok(()) };
        let top = self.fence.top_m();
        if z.is_finite() && (MIN_LEG_HEIGHT..top).contains(&z) {
            return Ok(());
        }
        Err(CommandRefused::BadHeight { name: self.name(drone), z, min: MIN_LEG_HEIGHT, max: top })
    }

    fn batch_error(&mut self, why: String) -> CommandRefused {
        self.staged.clear();
        CommandRefused::Batch { why }
    }
}

impl<M: Method> Flight<M> {
    /// The operator's command at `now` (the live view's goals and services), checked by the
    /// rules of [`OperatorCommand`]'s variants: an accepted one is carried out at once and
    /// reported as [`FlightEvent::Command`], before the events it causes; a refused one
    /// changes nothing and says why. Drain [`Flight::poll_command`] after it.
    ///
    /// A batch's parts before its last are only staged: accepted without an event, they
    /// change nothing until the last part carries out the whole batch, one
    /// [`FlightEvent::Command`] ([`OperatorCommand::Goal`]) per drone.
    pub fn command(&mut self, now: f64, command: OperatorCommand) -> Result<(), CommandRefused> {
        if let OperatorCommand::BatchGoal { drone, goal, z, part, parts } = command {
            return self.batch_part(now, Staged { drone, goal, z }, part, parts);
        }
        match command {
            OperatorCommand::Goal { drone, goal, z } => {
                self.check_goal_alone(drone, goal, z)?;
                self.check_separation(drone, goal, &[])?;
            }
            OperatorCommand::Land { drone } => self.check_land(drone)?,
            OperatorCommand::TakeOff { drone } => self.check_take_off(drone)?,
            OperatorCommand::StopDrone { drone } => self.check_stop_drone(drone)?,
            OperatorCommand::LandAll | OperatorCommand::HoldAll => self.check_flying()?,
            OperatorCommand::EmergencyStop if self.emergency() => {
                return Err(CommandRefused::AlreadyEmergency);
            }
            OperatorCommand::EmergencyStop | OperatorCommand::BatchGoal { .. } => {}
            OperatorCommand::ResumeAll if !self.held() => return Err(CommandRefused::NotHolding),
            OperatorCommand::ResumeAll => {}
        }
        if command == OperatorCommand::HoldAll && self.held() {
            return Err(CommandRefused::AlreadyHolding);
        }
        self.events.push_back((now, FlightEvent::Command(command)));
        match command {
            OperatorCommand::Goal { drone, goal, z } => {
                if let Some(m) = self.missions.get_mut(drone) {
                    m.redirect_at(now, goal, z);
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
            OperatorCommand::TakeOff { drone } => {
                let here = self.poses.latest(drone).map(|p| p.position.xy());
                if let (Some(m), Some(here)) = (self.missions.get_mut(drone), here) {
                    m.take_off_again(now, here);
                    self.drain(drone);
                }
                self.note_phases(now);
            }
            OperatorCommand::StopDrone { drone } => self.stop_drone(now, drone),
            OperatorCommand::LandAll => self.stop(now),
            OperatorCommand::EmergencyStop => self.emergency_stop(now),
            OperatorCommand::HoldAll => self.planning.set_paused(true),
            OperatorCommand::ResumeAll => self.planning.set_paused(false),
            OperatorCommand::BatchGoal { .. } => {}
        }
        Ok(())
    }

    /// Whether the operator's hold is on (HoldAll until ResumeAll, a stop or an emergency
    /// stop): the live view shows it, and offers ResumeAll.
    pub fn held(&self) -> bool {
        self.planning.paused()
    }

    /// Whether drone `drone` is held by the operator's hold now: it would fly or go on to
    /// its next leg, and holds instead. The table, the live view and a script read it as
    /// the phase "held".
    pub fn held_drone(&self, drone: usize) -> bool {
        self.held()
            && self.enabled(drone)
            && self.missions.get(drone).is_some_and(|m| matches!(m.phase(), Phase::Flying | Phase::Holding))
    }

    /// Whether drone `drone` is enabled in the fleet file (a disabled one is never driven).
    pub fn enabled(&self, drone: usize) -> bool {
        self.enabled.get(drone).copied().unwrap_or(false)
    }

    /// Drone `drone`'s state as the operator reads it: "disabled", "held", or its phase.
    pub fn state_words(&self, drone: usize) -> String {
        let phase = self.missions.get(drone).map(|m| m.phase());
        crate::status::state_words(phase.unwrap_or(Phase::Done), self.held_drone(drone), self.enabled(drone))
    }

    /// One part of a batch: staged, or (the last) the whole batch checked and carried out.
    fn batch_part(
        &mut self,
        now: f64,
        goal: Staged,
        part: usize,
        parts: usize,
    ) -> Result<(), CommandRefused> {
        let drones = self.missions.len();
        if part == 0 {
            self.rules.staged.clear();
            self.rules.parts = parts;
        }
        if parts == 0 || parts > drones {
            return Err(self.rules.batch_error(format!("has {parts} goals, for a fleet of {drones}")));
        }
        if part != self.rules.staged.len() || parts != self.rules.parts {
            let why = format!(
                "came out of order (part {} of {parts} after {} parts)",
                part + 1,
                self.rules.staged.len()
            );
            return Err(self.rules.batch_error(why));
        }
        if self.rules.staged.iter().any(|s| s.drone == goal.drone) {
            let why = format!("names drone \"{}\" twice", self.rules.name(goal.drone));
            return Err(self.rules.batch_error(why));
        }
        // Alone first: the drone, its phase, the arena and the height.
        if let Err(why) = self.check_goal_alone(goal.drone, goal.goal, goal.z) {
            self.rules.staged.clear();
            return Err(why);
        }
        self.rules.staged.push(goal);
        if part + 1 < parts {
            return Ok(());
        }
        let batch = std::mem::take(&mut self.rules.staged);
        let ends: Vec<(usize, Vec2)> = batch.iter().map(|s| (s.drone, s.goal)).collect();
        for s in &batch {
            self.check_separation(s.drone, s.goal, &ends)?;
        }
        for s in batch {
            let command = OperatorCommand::Goal { drone: s.drone, goal: s.goal, z: s.z };
            self.events.push_back((now, FlightEvent::Command(command)));
            if let Some(m) = self.missions.get_mut(s.drone) {
                m.redirect_at(now, s.goal, s.z);
            }
        }
        self.note_phases(now);
        Ok(())
    }

    /// This drone's emergency stop: the stop goes out before anything else queued for it,
    /// and its mission is over; the others fly on.
    fn stop_drone(&mut self, now: f64, drone: usize) {
        self.commands.retain(|(i, _)| *i != drone);
        self.commands.push_back((drone, LinkCommand::EmergencyStop));
        if let Some(awaited) = self.stop_awaited.get_mut(drone) {
            *awaited = true;
        }
        if let Some(m) = self.missions.get_mut(drone) {
            m.emergency_stopped(now);
        }
        self.note_phases(now);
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
        if !self.enabled(drone) {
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
            Phase::Disarming
            | Phase::Done
            | Phase::Refused(_)
            | Phase::LinkLost
            | Phase::LandTimeout
            | Phase::Stopped => Err(CommandRefused::NothingToLand { name: name(), phase }),
            _ => Ok(()),
        }
    }

    /// A drone that landed (`Done`) takes off again, while the fleet flies, to hover where
    /// it stands: that place keeps `min_separation` from where every other drone ends.
    fn check_take_off(&self, drone: usize) -> Result<(), CommandRefused> {
        let phase = self.check_drone(drone)?;
        self.check_flying()?;
        let here = self.poses.latest(drone).map(|p| p.position.xy());
        let (Phase::Done, Some(here)) = (phase, here) else {
            return Err(CommandRefused::NoTakeOff { name: self.rules.name(drone), phase });
        };
        self.check_separation(drone, here, &[])
    }

    fn check_stop_drone(&self, drone: usize) -> Result<(), CommandRefused> {
        let phase = self.check_drone(drone)?;
        if self.stop == Stop::Emergency {
            return Err(CommandRefused::AlreadyEmergency);
        }
        let no_link = matches!(phase, Phase::Connecting | Phase::Refused(_) | Phase::LinkLost);
        let over = matches!(phase, Phase::Done | Phase::Stopped);
        if no_link || over {
            return Err(CommandRefused::NothingToStop { name: self.rules.name(drone), phase });
        }
        Ok(())
    }

    /// The rules of one goal by itself: the drone, its phase, the arena and the height.
    fn check_goal_alone(&self, drone: usize, goal: Vec2, z: Option<f64>) -> Result<(), CommandRefused> {
        let phase = self.check_drone(drone)?;
        self.check_flying()?;
        if ends_in_place(phase) {
            return Err(CommandRefused::NoGoal { name: self.rules.name(drone), phase });
        }
        self.rules.place(drone, goal)?;
        self.rules.height(drone, z)
    }

    /// `goal` keeps `min_separation` from where every other enabled drone ends: its goal in
    /// `batch`, else its final goal, or where it stands if it is landing or down.
    fn check_separation(
        &self,
        drone: usize,
        goal: Vec2,
        batch: &[(usize, Vec2)],
    ) -> Result<(), CommandRefused> {
        for (j, m) in self.missions.iter().enumerate() {
            if j == drone || !self.enabled(j) {
                continue;
            }
            let sent = batch.iter().find(|(d, _)| *d == j).map(|(_, g)| *g);
            let landing = sent.is_none() && ends_in_place(m.phase());
            let end = match sent {
                Some(g) => Some(g),
                None if landing => self.poses.latest(j).map(|p| p.position.xy()),
                None => Some(m.final_goal()),
            };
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

#[cfg(test)]
mod tests;
