//! What the flight reports: each [`FlightEvent`] once, when it begins. How each is told
//! is `event_text.rs`'s.

use super::{OperatorCommand, StopReport, StopSignal};
use crate::mission::Phase;
use crate::pose_store::Rejections;
use crate::preflight::Passed;
use crate::safety::SafetyEvent;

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
    /// A drone set off on a leg after its first (`goals`).
    Leg {
        /// The drone.
        drone: usize,
        /// The leg, 0-based.
        leg: usize,
        /// How many legs it flies in all.
        legs: usize,
        /// The leg's goal, m.
        goal: rpf_planner::Vec2,
    },
    /// A drone passed its pre-flight gates and is being armed, with the figures they read.
    Preflight {
        /// The drone.
        drone: usize,
        /// What the gates read.
        passed: Passed,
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
    /// A drone held for separation longer than [`super::SEPARATION_LAND_S`] and lands.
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
    /// A drone's word on the emergency stop.
    StopWord {
        /// The drone.
        drone: usize,
        /// What it said.
        report: StopReport,
    },
    /// A drone said nothing of the emergency stop within [`super::STOP_WORD_WAIT_S`] (its link
    /// silent): whether its motors stopped is not known.
    StopUnanswered {
        /// The drone.
        drone: usize,
    },
    /// Mocap poses of a drone were refused (non-finite, or beyond the arena by more than
    /// [`crate::PLAUSIBLE_MARGIN_M`]): to the failsafes they are lost samples. Reported at
    /// most once per [`crate::pose_store::REJECTION_REPORT_S`] per drone, with the count.
    PosesRejected(Rejections),
    /// A signal asked the flight to end: the first lands every drone (a
    /// [`FlightEvent::Stop`] follows it), the next, of any kind, is the emergency stop.
    Signal {
        /// Which.
        signal: StopSignal,
        /// Whether it asked for the emergency stop (a second signal).
        emergency: bool,
    },
    /// The run's time limit passed ([`super::Flight::with_time_limit`]): every drone lands (a
    /// [`FlightEvent::Stop`] follows it).
    TimeLimit {
        /// The limit, station seconds.
        limit_s: f64,
    },
    /// The operator's command was accepted ([`super::Flight::command`]); the events it causes
    /// follow it. Recorded so that a flight's log says who changed its course, and when.
    Command(OperatorCommand),
}
