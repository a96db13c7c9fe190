//! The pre-flight gates: what a drone must show, standing on its start with a fresh Motive
//! pose, before the station arms it (the checks cflib's `reset_estimator` and a careful
//! pilot make by hand).
//!
//! - **The supervisor lets it fly**, as the firmware means its `supervisor.info`: armed and
//!   able to fly (an auto-armed Crazyflie 2.1 on stock firmware, 0x000E), or ready for an
//!   arming request (a build that requires arming, 0x0001), and not tumbled, locked or
//!   crashed. Bit 0x0001 "can be armed" alone decides nothing: the firmware clears it on
//!   every armed drone (`supervisorCanArm`: only in *pre-flight checks passed*).
//! - **The battery is above `battery_takeoff_v`**, at rest: a cell that rests lower sags
//!   under hover load below `battery_critical_v` within seconds of take-off.
//! - **The Kalman filter has converged on the external poses**: every position variance
//!   (`kalman.varPX/varPY/varPZ`) below `kalman_variance_m2`, continuously for
//!   [`KALMAN_SETTLE_S`], counted only from samples after the mission's estimator reset.
//! - **Its estimate agrees with Motive** within `estimate_tolerance`: a drone fed another
//!   body's poses, or poses in another frame, converges, but somewhere else.
//!
//! Sans-IO: [`Preflight::handle_status`] takes each telemetry sample with its arrival time;
//! [`Preflight::verdict`] decides with Motive's position of the drone. The first two gates
//! refuse at once; the estimator waits, and the mission's timeout (`connect_timeout_s`)
//! turns a filter that never settles into [`Refusal::EstimatorUnsettled`].

use rpf_fleet::Safety;

use crate::pose_store::Vec3;
use crate::refusal::Refusal;
pub use crate::refusal::SupervisorRefusal;

/// How long every position variance must stay below `kalman_variance_m2` before the
/// filter counts as converged, s: ten samples at the default 10 Hz telemetry, as cflib's
/// `reset_estimator` waits for ten.
pub const KALMAN_SETTLE_S: f64 = 1.0;

/// One telemetry sample as the gates read it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DroneStatus {
    /// `pm.vbat`, V.
    pub battery_v: f64,
    /// The drone's own position estimate, m.
    pub estimate: Vec3,
    /// The Kalman filter's position variances, m².
    pub position_variance_m2: [f64; 3],
    /// The supervisor's verdict.
    pub supervisor: SupervisorState,
}

/// What the supervisor reports (`supervisor.info`, decoded by rpf-link, which owns the bits'
/// meaning): the gates and the landing read it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SupervisorState {
    /// "Can be armed" (0x0001): set only in the firmware's state *pre-flight checks passed*,
    /// i.e. on a drone whose build requires arming and that is not armed yet. Clear on every
    /// armed drone, auto-armed ones included.
    pub can_be_armed: bool,
    /// Armed (0x0002).
    pub armed: bool,
    /// The motors may run (0x0008, "can fly").
    pub can_fly: bool,
    /// Flying (0x0010): the firmware's own answer to "is it in the air", which stays set
    /// until its thrust has been idle for 2 s.
    pub flying: bool,
    /// Upside down or on its side (0x0020).
    pub tumbled: bool,
    /// Locked until rebooted (0x0040).
    pub locked: bool,
    /// Crashed: it needs a recovery before it flies (0x0080).
    pub crashed: bool,
    /// The high-level commander is flying a trajectory, its landing included (0x0100).
    pub high_level_active: bool,
}

impl SupervisorState {
    /// An idle Crazyflie 2.1 on stock firmware (auto-arming): armed and able to fly
    /// (`supervisor.info` 0x000E).
    pub const READY: SupervisorState = SupervisorState {
        can_be_armed: false,
        armed: true,
        can_fly: true,
        flying: false,
        tumbled: false,
        locked: false,
        crashed: false,
        high_level_active: false,
    };

    /// A drone whose build requires arming, idle and not armed yet (0x0001).
    pub const AWAITING_ARMING: SupervisorState =
        SupervisorState { can_be_armed: true, armed: false, can_fly: false, ..SupervisorState::READY };

    /// Why it may never fly this mission, if so: the states only a reboot, a recovery or a
    /// hand can end, worst first.
    pub fn refusal(&self) -> Option<SupervisorRefusal> {
        if self.locked {
            Some(SupervisorRefusal::Locked)
        } else if self.crashed {
            Some(SupervisorRefusal::Crashed)
        } else if self.tumbled {
            Some(SupervisorRefusal::Tumbled)
        } else {
            None
        }
    }

    /// Whether it can take off now, must be armed first, or neither (yet).
    pub fn readiness(&self) -> Readiness {
        if self.armed && self.can_fly {
            Readiness::Flyable
        } else if self.can_be_armed {
            Readiness::NeedsArming
        } else {
            Readiness::NotReady
        }
    }

    /// The firmware says the drone is down: not flying, and no high-level trajectory (a
    /// landing) still running.
    pub fn down(&self) -> bool {
        !self.flying && !self.high_level_active
    }
}

/// What the supervisor lets the station do with a drone on its pad.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Readiness {
    /// Armed (by itself, with auto-arming, or by an earlier request) and able to fly: no
    /// arming request is sent.
    Flyable,
    /// Its build requires arming and it is ready for the request.
    NeedsArming,
    /// Neither: a transient state (pre-flight checks not passed: on a charger, just reset)
    /// that the gates wait out until `connect_timeout_s`.
    NotReady,
}

/// The gates' thresholds (from `[safety]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gates {
    /// Lowest battery voltage at rest to take off with, V.
    pub battery_takeoff_v: f64,
    /// Largest distance between the drone's estimate and Motive's pose, m.
    pub estimate_tolerance: f64,
    /// Every position variance must stay below this, m².
    pub kalman_variance_m2: f64,
}

impl Gates {
    /// The fleet's thresholds.
    pub fn new(safety: &Safety) -> Self {
        Gates {
            battery_takeoff_v: safety.battery_takeoff_v,
            estimate_tolerance: safety.estimate_tolerance,
            kalman_variance_m2: safety.kalman_variance_m2,
        }
    }
}

/// What the gates say now.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GateVerdict {
    /// Not decided: no sample yet, no fresh Motive pose, or the filter still settling.
    Wait,
    /// Every gate passed; the figures are logged with the phase change.
    Pass(Passed),
    /// A gate failed.
    Refuse(Refusal),
}

/// The figures of a drone that passed every gate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Passed {
    /// Battery at rest, V.
    pub battery_v: f64,
    /// The largest position variance of the last sample, m².
    pub variance_m2: f64,
    /// Distance between the estimate and Motive's pose, m.
    pub estimate_off: f64,
    /// The supervisor waits for an arming request (its build requires arming); an armed
    /// drone is not sent one.
    pub needs_arming: bool,
}

/// One drone's gates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Preflight {
    gates: Gates,
    /// The drone logs no battery (`MissionInput::NoBatteryLog`): no battery gate.
    no_battery: bool,
    latest: Option<DroneStatus>,
    /// Since when every variance has been below the bound, station time.
    settled_since: Option<f64>,
}

impl Preflight {
    /// Gates with `gates`' thresholds and no sample yet.
    pub fn new(gates: Gates) -> Self {
        Preflight { gates, no_battery: false, latest: None, settled_since: None }
    }

    /// The drone's firmware logs no battery (a simulator): its battery is not gated.
    pub fn without_battery(&mut self) {
        self.no_battery = true;
    }

    /// Forgets every sample: the estimator was just reset, and samples from before say
    /// nothing of the filter now.
    pub fn restart(&mut self) {
        self.latest = None;
        self.settled_since = None;
    }

    /// A telemetry sample that arrived at `now` (station time).
    pub fn handle_status(&mut self, now: f64, status: &DroneStatus) {
        let bound = self.gates.kalman_variance_m2;
        // A NaN variance (a glitched sample) is not below the bound.
        let settled = status.position_variance_m2.iter().all(|v| *v < bound);
        if !settled {
            self.settled_since = None;
        } else if self.settled_since.is_none() {
            self.settled_since = Some(now);
        }
        self.latest = Some(*status);
    }

    /// The gates' verdict at `now`, with Motive's position of the drone if fresh.
    pub fn verdict(&self, now: f64, motive: Option<Vec3>) -> GateVerdict {
        let Some(s) = self.latest else { return GateVerdict::Wait };
        if let Some(why) = s.supervisor.refusal() {
            return GateVerdict::Refuse(Refusal::Supervisor(why));
        }
        let needs_arming = match s.supervisor.readiness() {
            Readiness::Flyable => false,
            Readiness::NeedsArming => true,
            Readiness::NotReady => return GateVerdict::Wait,
        };
        // A NaN reading is refused too: it is not at or above the minimum.
        let charged = self.no_battery || s.battery_v >= self.gates.battery_takeoff_v;
        if !charged {
            return GateVerdict::Refuse(Refusal::BatteryLow(s.battery_v));
        }
        let settled = self.settled_since.is_some_and(|t| now - t >= KALMAN_SETTLE_S);
        let Some(motive) = motive.filter(|_| settled) else { return GateVerdict::Wait };
        let off = (s.estimate - motive).norm();
        let agrees = off <= self.gates.estimate_tolerance;
        if !agrees {
            return GateVerdict::Refuse(Refusal::EstimateOff(off));
        }
        GateVerdict::Pass(Passed {
            battery_v: s.battery_v,
            variance_m2: max_variance(&s),
            estimate_off: off,
            needs_arming,
        })
    }

    /// Why the drone is still waiting when its time is up.
    pub fn timed_out(&self) -> Refusal {
        match self.latest {
            None => Refusal::NoTelemetry,
            Some(s) if s.supervisor.readiness() == Readiness::NotReady => {
                Refusal::Supervisor(SupervisorRefusal::CannotFly)
            }
            Some(s) => Refusal::EstimatorUnsettled(max_variance(&s)),
        }
    }
}

fn max_variance(s: &DroneStatus) -> f64 {
    s.position_variance_m2.iter().copied().fold(0.0, |m, v| if v.is_nan() { v } else { m.max(v) })
}

#[cfg(test)]
mod tests {
    use super::*;

    const GATES: Gates = Gates { battery_takeoff_v: 3.95, estimate_tolerance: 0.1, kalman_variance_m2: 1e-3 };

    fn status(v: f64, var: f64, at: Vec3) -> DroneStatus {
        DroneStatus {
            battery_v: v,
            estimate: at,
            position_variance_m2: [var; 3],
            supervisor: SupervisorState::READY,
        }
    }

    #[test]
    fn a_healthy_drone_passes_once_the_filter_has_stayed_settled() {
        let at = Vec3::new(1.0, 2.0, 0.02);
        let mut p = Preflight::new(GATES);
        assert_eq!(p.verdict(0.0, Some(at)), GateVerdict::Wait, "no sample yet");
        p.handle_status(0.0, &status(4.1, 1e4, at));
        assert_eq!(p.verdict(0.0, Some(at)), GateVerdict::Wait, "just reset");
        for k in 1..=10 {
            let t = 0.1 * f64::from(k);
            p.handle_status(t, &status(4.1, 3e-5, at));
            assert_eq!(p.verdict(t, Some(at)), GateVerdict::Wait, "settled only since 0.1 s, at {t}");
        }
        p.handle_status(1.15, &status(4.1, 3e-5, at + Vec3::new(0.03, 0.0, 0.0)));
        let GateVerdict::Pass(passed) = p.verdict(1.15, Some(at)) else {
            panic!("{:?}", p.verdict(1.15, Some(at)))
        };
        assert!((passed.estimate_off - 0.03).abs() < 1e-9 && passed.variance_m2 == 3e-5);
        assert_eq!(p.verdict(1.15, None), GateVerdict::Wait, "no fresh Motive pose, no verdict");
        // One unsettled sample restarts the window.
        p.handle_status(1.2, &status(4.1, 2e-3, at));
        p.handle_status(1.3, &status(4.1, 3e-5, at));
        assert_eq!(p.verdict(2.2, Some(at)), GateVerdict::Wait);
        assert!(matches!(p.verdict(2.31, Some(at)), GateVerdict::Pass(_)));
        p.restart();
        assert_eq!(p.verdict(2.31, Some(at)), GateVerdict::Wait, "a reset forgets the samples");
    }

    /// A firmware that logs no battery (a simulator) reads NaN volts: refused as a glitch,
    /// unless the drone said it has no battery log, which turns that gate off alone.
    #[test]
    fn a_drone_without_a_battery_log_is_not_battery_gated() {
        let at = Vec3::new(0.0, 0.0, 0.0);
        let s = status(f64::NAN, 3e-5, at);
        let mut p = Preflight::new(GATES);
        p.handle_status(0.0, &s);
        p.handle_status(1.0, &s);
        assert!(matches!(p.verdict(1.0, Some(at)), GateVerdict::Refuse(Refusal::BatteryLow(_))));
        p.without_battery();
        assert!(matches!(p.verdict(1.0, Some(at)), GateVerdict::Pass(_)), "{:?}", p.verdict(1.0, Some(at)));
        let tumbled =
            DroneStatus { supervisor: SupervisorState { tumbled: true, ..SupervisorState::READY }, ..s };
        p.handle_status(1.1, &tumbled);
        assert_eq!(
            p.verdict(1.1, Some(at)),
            GateVerdict::Refuse(Refusal::Supervisor(SupervisorRefusal::Tumbled))
        );
    }

    #[test]
    fn each_gate_refuses_its_failure() {
        let at = Vec3::new(0.0, 0.0, 0.0);
        let settled = |s: DroneStatus| {
            let mut p = Preflight::new(GATES);
            p.handle_status(0.0, &s);
            p.handle_status(1.0, &s);
            p.verdict(1.0, Some(at))
        };
        assert_eq!(settled(status(3.8, 3e-5, at)), GateVerdict::Refuse(Refusal::BatteryLow(3.8)));
        assert!(matches!(settled(status(f64::NAN, 3e-5, at)), GateVerdict::Refuse(Refusal::BatteryLow(_))));
        let off = Vec3::new(0.3, 0.4, 0.0);
        assert!(
            matches!(settled(status(4.1, 3e-5, off)), GateVerdict::Refuse(Refusal::EstimateOff(d)) if (d - 0.5).abs() < 1e-9)
        );
        for (state, why) in [
            (SupervisorState { tumbled: true, ..SupervisorState::READY }, SupervisorRefusal::Tumbled),
            (
                SupervisorState { locked: true, armed: false, can_fly: false, ..SupervisorState::READY },
                SupervisorRefusal::Locked,
            ),
            (SupervisorState { crashed: true, ..SupervisorState::READY }, SupervisorRefusal::Crashed),
            (
                SupervisorState { tumbled: true, ..SupervisorState::AWAITING_ARMING },
                SupervisorRefusal::Tumbled,
            ),
        ] {
            let s = DroneStatus { supervisor: state, ..status(4.1, 3e-5, at) };
            assert_eq!(settled(s), GateVerdict::Refuse(Refusal::Supervisor(why)), "{state:?}");
        }
        // Armed and able to fly, or ready to be armed: both pass, and say which.
        let flyable = settled(status(4.1, 3e-5, at));
        assert!(matches!(flyable, GateVerdict::Pass(Passed { needs_arming: false, .. })), "{flyable:?}");
        let s = DroneStatus { supervisor: SupervisorState::AWAITING_ARMING, ..status(4.1, 3e-5, at) };
        assert!(
            matches!(settled(s), GateVerdict::Pass(Passed { needs_arming: true, .. })),
            "{:?}",
            settled(s)
        );
        // Neither (pre-flight checks not passed: on a charger): wait, then refuse naming it.
        let idle =
            SupervisorState { can_be_armed: false, armed: false, can_fly: false, ..SupervisorState::READY };
        let s = DroneStatus { supervisor: idle, ..status(4.1, 3e-5, at) };
        assert_eq!(settled(s), GateVerdict::Wait);
        let mut p = Preflight::new(GATES);
        p.handle_status(0.0, &s);
        assert_eq!(p.timed_out(), Refusal::Supervisor(SupervisorRefusal::CannotFly));
        // The supervisor and the battery refuse at once, before the filter settles.
        let mut p = Preflight::new(GATES);
        p.handle_status(0.0, &status(3.5, 1e4, at));
        assert_eq!(p.verdict(0.0, None), GateVerdict::Refuse(Refusal::BatteryLow(3.5)));
        // A filter that never settles, or NaN variances, time out as unsettled.
        let mut p = Preflight::new(GATES);
        assert_eq!(p.timed_out(), Refusal::NoTelemetry);
        for k in 0..30 {
            p.handle_status(0.1 * f64::from(k), &status(4.1, f64::NAN, at));
        }
        assert_eq!(p.verdict(3.0, Some(at)), GateVerdict::Wait);
        assert!(matches!(p.timed_out(), Refusal::EstimatorUnsettled(v) if v.is_nan()));
    }
}
