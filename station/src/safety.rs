//! The safety filter: between the planner and the radio, it turns each drone's planned
//! setpoint into fly, hold or land, from the pose ages, battery voltages, geofence and the
//! distances between drones. docs/failsafes.md is the table of its rules.
//!
//! Pure and stateless: one call per planner tick over the whole fleet, no clock (pose ages
//! arrive as [`Freshness`]), no allocation. Landing is final, but latching it is the mission
//! state machine's job ([`crate::mission`]); the filter reports the condition every tick it
//! holds, and the runtime logs the changes.

use rpf_fleet::{Fleet, Geofence, Safety};
use rpf_planner::Obstacles;

use crate::pose_store::{Freshness, Vec3};

/// What the filter knows of one drone this tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DroneTick {
    /// Whether it is flying at all (on the ground or landed drones are only obstacles).
    pub airborne: bool,
    /// How fresh its mocap pose is.
    pub freshness: Freshness,
    /// Its latest mocap position, however old.
    pub position: Option<Vec3>,
    /// Its latest battery voltage.
    pub battery_v: Option<f64>,
    /// The planner's setpoint for this tick.
    pub planned: Vec3,
    /// The setpoint sent last tick, which a hold repeats.
    pub last_setpoint: Vec3,
    /// It streams setpoints (flying or holding), yet Motive sees it on the floor: its
    /// motors stopped (a crash, the firmware's setpoint watchdog). Streaming on would keep
    /// its mission, and so the flight, going for ever.
    pub down: bool,
    /// Where it gets to by the next tick at its planned velocity (its position when it is
    /// not planned): the separation the next setpoints make is checked before they are sent.
    pub next: Option<Vec3>,
    /// The setpoint that stops it where it is (its position at its flight height).
    pub stop: Vec3,
}

/// Why a drone lands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LandReason {
    /// No pose for `pose_lost_s`.
    PoseLost,
    /// Battery at or below `battery_critical_v`.
    BatteryCritical,
    /// It is outside the geofence or its setpoint would take it out.
    Geofence,
    /// Motive sees it on the floor while it should fly ([`DroneTick::down`]).
    Down,
    /// It came no closer to its goal for `stall_after_s` ([`crate::progress`]); decided by
    /// the flight, not the filter.
    NoProgress,
}

/// Why a drone holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HoldReason {
    /// Its pose is older than `pose_stale_s`.
    PoseStale,
    /// The planner gave a NaN or infinite setpoint.
    NonFinite,
    /// Another drone is closer than `min_separation`.
    Separation,
    /// The next setpoints would bring it and another closer than `min_separation` plus
    /// `tracking_margin`: it stops where it is instead.
    Closing,
}

/// The filter's decision for one drone.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SafetyVerdict {
    /// Send this setpoint.
    Fly(Vec3),
    /// Send this setpoint (the last one again) and do not advance.
    Hold(Vec3, HoldReason),
    /// Land in place.
    Land(LandReason),
    /// Not airborne: send nothing.
    Ground,
}

/// What the filter saw, for the log and the recording.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SafetyEvent {
    /// Battery at or below `battery_warn_v`.
    BatteryLow {
        /// The drone.
        drone: usize,
        /// Its voltage, V.
        volts: f64,
    },
    /// A drone lands.
    Land {
        /// The drone.
        drone: usize,
        /// Why.
        reason: LandReason,
    },
    /// A drone holds.
    Hold {
        /// The drone.
        drone: usize,
        /// Why.
        reason: HoldReason,
    },
    /// Two drones closer than `min_separation` (horizontal distance, as the planner sees it).
    Separation {
        /// One drone.
        a: usize,
        /// The other.
        b: usize,
        /// Their horizontal distance, m.
        distance: f64,
    },
    /// Two drones whose next setpoints would bring them closer than `min_separation` plus
    /// `tracking_margin`, and closer than they are.
    Closing {
        /// One drone.
        a: usize,
        /// The other.
        b: usize,
        /// Their horizontal distance now, m.
        distance: f64,
        /// Their horizontal distance by the next tick if both flew their plans, m.
        predicted: f64,
    },
}

/// The fleet's failsafe rules with its thresholds and geofence.
#[derive(Clone, Debug)]
pub struct SafetyFilter {
    safety: Safety,
    fence: Geofence,
}

impl SafetyFilter {
    /// The filter of `fleet`, with its [`Geofence`].
    pub fn new(fleet: &Fleet) -> Self {
        SafetyFilter { safety: fleet.safety.clone(), fence: Geofence::of(fleet) }
    }

    /// The obstacles the station's planner avoids: the arena's, and for a netted arena
    /// (`border_is_obstacle`) a border at the geofence widened by `r`, not at the net.
    ///
    /// The planner's safety layer keeps a drone's centre `r` + its obstacle margin from every
    /// surface. With the border at the net it let a drone fly up to that close to the net,
    /// past the fence (0.2 m in by default), and the geofence landed a drone that was only
    /// passing another along the net (docs/failsafes.md). Widened by `r`, the border keeps
    /// every drone inside the fence by the obstacle margin, and a goal on the fence itself
    /// (which `rpf check` accepts) is still within arrival distance `r`. The fence is never
    /// widened past the net.
    pub fn planner_obstacles(fleet: &Fleet) -> Obstacles {
        let inset_m = Geofence::of(fleet).border_inset_m(fleet.planner.params.safety_radius);
        fleet.arena.obstacles_with_border_in(inset_m)
    }

    /// Whether `p` lies inside the geofence.
    pub fn inside_fence(&self, p: &Vec3) -> bool {
        self.fence.contains(p)
    }

    /// `p` moved into the geofence, each coordinate clamped to its bounds.
    pub fn clamp_to_fence(&self, p: Vec3) -> Vec3 {
        self.fence.clamp(p)
    }

    /// Decides every drone's verdict (`out[i]` for `ticks[i]`) and reports what it saw to
    /// `events`. Separation is checked over all pairs, O(N²): 1225 distance checks at 50
    /// drones, well under the planner's own cost. Two checks per pair: the measured
    /// distance (below `min_separation` both hold), and, before contact, the distance their
    /// next steps would leave (below `min_separation + tracking_margin`, and closing, both
    /// stop where they are).
    ///
    /// # Panics
    /// If `out` is not as long as `ticks`.
    pub fn filter(
        &self,
        ticks: &[DroneTick],
        out: &mut [SafetyVerdict],
        mut events: impl FnMut(SafetyEvent),
    ) {
        assert_eq!(ticks.len(), out.len(), "one verdict per drone");
        for (drone, (t, v)) in ticks.iter().zip(out.iter_mut()).enumerate() {
            *v = self.one(drone, t, &mut events);
        }
        for (a, ta) in ticks.iter().enumerate() {
            for (b, tb) in ticks.iter().enumerate().skip(a + 1) {
                let (Some(pa), Some(pb)) = (ta.position, tb.position) else { continue };
                if !(ta.airborne && tb.airborne) {
                    continue;
                }
                let distance = (pa.xy() - pb.xy()).norm();
                if distance < self.safety.min_separation {
                    events(SafetyEvent::Separation { a, b, distance });
                    hold(
                        out,
                        &mut events,
                        [(a, ta.last_setpoint), (b, tb.last_setpoint)],
                        HoldReason::Separation,
                    );
                    continue;
                }
                let (Some(na), Some(nb)) = (ta.next, tb.next) else { continue };
                let predicted = (na.xy() - nb.xy()).norm();
                // Only a closing step is stopped: a pair already inside the bound may
                // always move apart.
                if predicted < self.safety.min_separation + self.safety.tracking_margin
                    && predicted < distance
                {
                    events(SafetyEvent::Closing { a, b, distance, predicted });
                    hold(out, &mut events, [(a, ta.stop), (b, tb.stop)], HoldReason::Closing);
                }
            }
        }
    }

    /// One drone's verdict before separation: land beats hold beats fly.
    fn one(&self, drone: usize, t: &DroneTick, events: &mut impl FnMut(SafetyEvent)) -> SafetyVerdict {
        if !t.airborne {
            return SafetyVerdict::Ground;
        }
        let land = if t.down {
            Some(LandReason::Down)
        } else if t.battery_v.is_some_and(|v| v <= self.safety.battery_critical_v) {
            Some(LandReason::BatteryCritical)
        } else if matches!(t.freshness, Freshness::Lost | Freshness::Never) {
            Some(LandReason::PoseLost)
        } else {
            None
        };
        if let Some(volts) = t.battery_v
            && volts > self.safety.battery_critical_v
            && volts <= self.safety.battery_warn_v
        {
            events(SafetyEvent::BatteryLow { drone, volts });
        }
        let planned_ok = t.planned.iter().all(|v| v.is_finite());
        let outside = t.position.is_some_and(|p| !self.inside_fence(&p))
            || (planned_ok && !self.inside_fence(&t.planned));
        let land = land.or(outside.then_some(LandReason::Geofence));
        if let Some(reason) = land {
            events(SafetyEvent::Land { drone, reason });
            return SafetyVerdict::Land(reason);
        }
        let hold = if t.freshness == Freshness::Stale {
            Some(HoldReason::PoseStale)
        } else if !planned_ok {
            Some(HoldReason::NonFinite)
        } else {
            None
        };
        if let Some(reason) = hold {
            events(SafetyEvent::Hold { drone, reason });
            return SafetyVerdict::Hold(t.last_setpoint, reason);
        }
        SafetyVerdict::Fly(t.planned)
    }
}

/// Holds those of `drones` the filter would let fly, each at its given setpoint; a drone
/// that lands or already holds keeps its verdict.
fn hold(
    out: &mut [SafetyVerdict],
    events: &mut impl FnMut(SafetyEvent),
    drones: [(usize, Vec3); 2],
    reason: HoldReason,
) {
    for (drone, setpoint) in drones {
        if let SafetyVerdict::Fly(_) = out[drone] {
            out[drone] = SafetyVerdict::Hold(setpoint, reason);
            events(SafetyEvent::Hold { drone, reason });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn filter() -> SafetyFilter {
        // Arena ±2 m, ceiling 2 m, margin 0.2 m, r = 0.1 m: the fence is ±1.8 m up to 1.8 m.
        SafetyFilter::new(&crate::check_str(crate::testkit::BASE, "t.toml").fleet.unwrap())
    }

    fn flying(x: f64, y: f64) -> DroneTick {
        let p = Vec3::new(x, y, 1.0);
        DroneTick {
            airborne: true,
            freshness: Freshness::Fresh,
            position: Some(p),
            battery_v: Some(4.0),
            planned: p + Vec3::new(0.05, 0.0, 0.0),
            last_setpoint: p,
            down: false,
            next: Some(p + Vec3::new(0.005, 0.0, 0.0)),
            stop: p,
        }
    }

    fn run(ticks: &[DroneTick]) -> (Vec<SafetyVerdict>, Vec<SafetyEvent>) {
        let mut out = vec![SafetyVerdict::Ground; ticks.len()];
        let mut events = Vec::new();
        filter().filter(ticks, &mut out, |e| events.push(e));
        (out, events)
    }

    #[test]
    fn a_healthy_fleet_flies_its_plan() {
        let ticks = [flying(-1.0, 0.0), flying(1.0, 0.0)];
        let (out, events) = run(&ticks);
        assert_eq!(out, [SafetyVerdict::Fly(ticks[0].planned), SafetyVerdict::Fly(ticks[1].planned)]);
        assert!(events.is_empty());
    }

    #[test]
    fn a_setpoint_leaving_the_fence_lands() {
        let mut t = flying(1.78, 0.0);
        assert_eq!(run(&[t]).0, [SafetyVerdict::Land(LandReason::Geofence)]);
        t = flying(0.0, 0.0);
        t.planned.z = 1.85;
        assert_eq!(run(&[t]).0, [SafetyVerdict::Land(LandReason::Geofence)]);
        t = flying(0.0, 0.0);
        t.position = Some(Vec3::new(0.0, -1.9, 1.0));
        let (out, events) = run(&[t]);
        assert_eq!(out, [SafetyVerdict::Land(LandReason::Geofence)]);
        assert_eq!(events, [SafetyEvent::Land { drone: 0, reason: LandReason::Geofence }]);
    }

    #[test]
    fn non_finite_plans_hold() {
        let mut t = flying(0.0, 0.0);
        t.planned.x = f64::NAN;
        assert_eq!(run(&[t]).0, [SafetyVerdict::Hold(t.last_setpoint, HoldReason::NonFinite)]);
    }

    #[test]
    fn stale_poses_hold_and_lost_ones_land() {
        let mut t = flying(0.0, 0.0);
        t.freshness = Freshness::Stale;
        assert_eq!(run(&[t]).0, [SafetyVerdict::Hold(t.last_setpoint, HoldReason::PoseStale)]);
        t.freshness = Freshness::Lost;
        assert_eq!(run(&[t]).0, [SafetyVerdict::Land(LandReason::PoseLost)]);
        t.freshness = Freshness::Never;
        assert_eq!(run(&[t]).0, [SafetyVerdict::Land(LandReason::PoseLost)]);
    }

    #[test]
    fn a_drone_down_on_the_floor_lands_whatever_else_holds() {
        let mut t = flying(0.0, 0.0);
        t.down = true;
        t.freshness = Freshness::Stale;
        t.battery_v = Some(3.5);
        let (out, events) = run(&[t]);
        assert_eq!(out, [SafetyVerdict::Land(LandReason::Down)]);
        assert_eq!(events, [SafetyEvent::Land { drone: 0, reason: LandReason::Down }]);
    }

    #[test]
    fn batteries_warn_then_land() {
        let mut t = flying(0.0, 0.0);
        t.battery_v = Some(3.75);
        let (out, events) = run(&[t]);
        assert_eq!(out, [SafetyVerdict::Fly(t.planned)]);
        assert_eq!(events, [SafetyEvent::BatteryLow { drone: 0, volts: 3.75 }]);
        t.battery_v = Some(3.7);
        assert_eq!(run(&[t]).0, [SafetyVerdict::Land(LandReason::BatteryCritical)]);
    }

    #[test]
    fn a_close_pair_holds_and_the_third_flies() {
        let ticks = [flying(0.0, 0.0), flying(0.5, 0.0), flying(0.0, 0.15)];
        let (out, events) = run(&ticks);
        assert_eq!(out[0], SafetyVerdict::Hold(ticks[0].last_setpoint, HoldReason::Separation));
        assert_eq!(out[1], SafetyVerdict::Fly(ticks[1].planned));
        assert_eq!(out[2], SafetyVerdict::Hold(ticks[2].last_setpoint, HoldReason::Separation));
        assert!(events.iter().any(|e| matches!(e, SafetyEvent::Separation { a: 0, b: 2, distance } if (distance - 0.15).abs() < 1e-12)));
        // A landing drone keeps landing when it is also too close.
        let mut low = ticks;
        low[2].battery_v = Some(3.5);
        assert_eq!(run(&low).0[2], SafetyVerdict::Land(LandReason::BatteryCritical));
        // Drones on the ground neither hold others nor get a setpoint.
        low[2].airborne = false;
        let (out, _) = run(&low);
        assert_eq!((out[0], out[2]), (SafetyVerdict::Fly(low[0].planned), SafetyVerdict::Ground));
    }

    #[test]
    fn a_pair_whose_next_steps_close_below_the_margin_stops_before_contact() {
        // 0.26 m apart, each stepping 0.01 m towards the other: 0.24 m by the next tick,
        // inside 2r + tracking margin (0.2 + 0.05) though still beyond 2r.
        let mut ticks = [flying(0.0, 0.0), flying(0.26, 0.0), flying(0.0, 1.0)];
        ticks[0].next = Some(Vec3::new(0.01, 0.0, 1.0));
        ticks[1].next = Some(Vec3::new(0.25, 0.0, 1.0));
        let (out, events) = run(&ticks);
        assert_eq!(out[0], SafetyVerdict::Hold(ticks[0].stop, HoldReason::Closing));
        assert_eq!(out[1], SafetyVerdict::Hold(ticks[1].stop, HoldReason::Closing));
        assert_eq!(out[2], SafetyVerdict::Fly(ticks[2].planned));
        assert!(
            events.iter().any(|e| matches!(e, SafetyEvent::Closing { a: 0, b: 1, distance, predicted }
            if (distance - 0.26).abs() < 1e-12 && (predicted - 0.24).abs() < 1e-12)),
            "{events:?}"
        );
        assert!(!events.iter().any(|e| matches!(e, SafetyEvent::Separation { .. })));
        // The same pair moving apart, or closing but staying beyond the margin, flies on.
        ticks[0].next = Some(Vec3::new(-0.01, 0.0, 1.0));
        ticks[1].next = Some(Vec3::new(0.27, 0.0, 1.0));
        assert_eq!(
            run(&ticks).0[..2],
            [SafetyVerdict::Fly(ticks[0].planned), SafetyVerdict::Fly(ticks[1].planned)]
        );
        ticks[1].position = Some(Vec3::new(0.4, 0.0, 1.0));
        ticks[0].next = Some(Vec3::new(0.05, 0.0, 1.0));
        ticks[1].next = Some(Vec3::new(0.32, 0.0, 1.0));
        assert!(run(&ticks).1.is_empty());
        // A drone without a prediction (no pose) is never stopped by one.
        ticks[1].next = None;
        assert!(run(&ticks).1.is_empty());
    }
}
