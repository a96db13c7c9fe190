//! Why the flight refuses an operator's command: the text is what the operator (and a
//! script's exception) reads.

use rpf_planner::Vec2;

use crate::mission::Phase;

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
    /// The goal's height `z` is not one a drone may fly at.
    #[error(
        "drone \"{name}\"'s height z = {z} m is outside [{min}, {max}) m (the floor's margin up to the geofence's top)"
    )]
    BadHeight {
        /// The drone's name.
        name: String,
        /// The height asked for, m.
        z: f64,
        /// The lowest allowed, m.
        min: f64,
        /// The geofence's top, m (not allowed).
        max: f64,
    },
    /// A batch's parts did not come in order, one per drone.
    #[error("a batch of goals {why}: nothing was sent")]
    Batch {
        /// What was wrong.
        why: String,
    },
    /// TakeOff for a drone that is not on the ground after a landing.
    #[error(
        "drone \"{name}\" is {phase}: only a drone that landed takes off again (the fleet takes off together by itself)"
    )]
    NoTakeOff {
        /// The drone's name.
        name: String,
        /// Its phase.
        phase: Phase,
    },
    /// A per-drone emergency stop for a drone whose mission is over or that has no link.
    #[error("drone \"{name}\" is {phase}: there is no motor to stop")]
    NothingToStop {
        /// The drone's name.
        name: String,
        /// Its phase.
        phase: Phase,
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
        Phase::LinkLost | Phase::LandTimeout | Phase::Stopped => "out of the station's hands",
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
pub(super) fn ends_in_place(phase: Phase) -> bool {
    matches!(
        phase,
        Phase::Landing
            | Phase::Disarming
            | Phase::Done
            | Phase::Refused(_)
            | Phase::LinkLost
            | Phase::LandTimeout
            | Phase::Stopped
    )
}
