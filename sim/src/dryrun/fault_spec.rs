//! The fault flags of `rpf sim` as [`Faults`]: each flag's value, a spec like `cf2:5-7`,
//! parsed into the schedule the dry run's world injects.
//!
//! The parsers live beside [`Faults`] so that a spec's form and its bounds change with the
//! field they fill. Every refusal is a [`FaultSpecError`] whose message names the flag and
//! the spec as typed, then the problem, so the binary only reports it as a usage error.
//! Times are seconds from 0 to a day ([`crate::range::MAX_SECONDS`]) and displacements at
//! most [`MAX_DISPLACEMENT_M`] per axis, so no spec reaches a conversion that panics.

use super::Faults;
use crate::range::{self, RangeError};

/// The largest gust or estimate bias along each axis, m: far beyond any lab, short of
/// anything that would overflow the simulation.
pub const MAX_DISPLACEMENT_M: f64 = 100.0;

/// A fault flag's value that could not be used.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{flag} {spec}: {problem}")]
pub struct FaultSpecError {
    /// The flag, with its dashes (`--occlude`).
    pub flag: &'static str,
    /// The value as typed.
    pub spec: String,
    /// What is wrong with it.
    pub problem: SpecProblem,
}

/// What is wrong with a fault spec.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SpecProblem {
    /// It does not have the flag's form (which is shown, with an example where it helps).
    #[error("expected {0}")]
    Form(&'static str),
    /// A time is not seconds from 0 to a day.
    #[error("{text:?} is not a number of seconds: {why}")]
    Seconds {
        /// The time as typed.
        text: String,
        /// Why it was refused.
        why: RangeError,
    },
    /// An occlusion ends before it starts.
    #[error("T1 must come after T0")]
    Order,
    /// A displacement is not two numbers.
    #[error("{text:?} is not DX,DY in metres ({form})")]
    NotMetres {
        /// The displacement as typed.
        text: String,
        /// The flag's form.
        form: &'static str,
    },
    /// A displacement is not finite or longer than [`MAX_DISPLACEMENT_M`] along an axis.
    #[error("DX,DY must be finite metres, at most 100 each")]
    TooFar,
    /// A battery's charge is not from 0 to 1.
    #[error("{text:?} is not a charge from 0 to 1: {why}")]
    Charge {
        /// The charge as typed.
        text: String,
        /// Why it was refused.
        why: RangeError,
    },
    /// A battery that lasts no time at all.
    #[error("a battery lasts more than 0 s")]
    EmptyBattery,
    /// A loss probability outside `[0, 1]`.
    #[error("a probability is between 0 and 1")]
    Probability,
    /// A link pause that lasts no time at all.
    #[error("a pause lasts more than 0 s")]
    EmptyPause,
    /// A firmware build nobody knows.
    #[error("{0}")]
    Firmware(crate::crazyflie::UnknownFirmware),
}

/// The fault flags of one `rpf sim` run, as given: each list holds one spec per use of its
/// flag, in order. With the `clap` feature, these are the flags themselves (the field's doc
/// is its `--help`), so a fault's flag, its form and its parser change in one place.
#[derive(Clone, Debug, Default)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct FaultSpecs {
    /// Probability that a mocap frame is lost.
    #[cfg_attr(feature = "clap", arg(long, value_name = "P", default_value_t = 0.0, value_parser = rpf_flags::probability()))]
    pub mocap_loss: f64,
    /// Probability that a radio packet is lost (each try; the radio retries).
    #[cfg_attr(feature = "clap", arg(long, value_name = "P", default_value_t = 0.0, value_parser = rpf_flags::probability()))]
    pub radio_loss: f64,
    /// Hide a drone from the cameras from T0 to T1 seconds (repeatable).
    #[cfg_attr(feature = "clap", arg(long, value_name = "DRONE:T0-T1"))]
    pub occlude: Vec<String>,
    /// Cut a drone's radio link at T seconds (repeatable).
    #[cfg_attr(feature = "clap", arg(long, value_name = "DRONE:T"))]
    pub kill_link: Vec<String>,
    /// Pause a drone's link (without DRONE, every drone's) at T seconds for S seconds:
    /// nothing gets through either way while the firmware flies on (repeatable). With
    /// --serve, T counts from the start of serving.
    #[cfg_attr(feature = "clap", arg(long, value_name = "[DRONE:]T:S"))]
    pub link_pause: Vec<String>,
    /// A gust moves a drone by DX, DY metres at T seconds (repeatable).
    #[cfg_attr(feature = "clap", arg(long, value_name = "DRONE:T:DX,DY", allow_hyphen_values = true))]
    pub gust: Vec<String>,
    /// A full battery of this drone lasts S seconds of flight (repeatable; a real one lasts
    /// about 420 s), so it runs low during the run.
    #[cfg_attr(feature = "clap", arg(long, value_name = "DRONE:S"))]
    pub battery_life: Vec<String>,
    /// Make the station's task for a drone panic at T seconds (repeatable): tests that a
    /// panic is caught, reported and handled as a lost link (docs/failsafes.md).
    #[cfg_attr(feature = "clap", arg(long, value_name = "DRONE:T"))]
    pub panic_task: Vec<String>,
    /// Stall the station loop at T seconds for S seconds (repeatable), as a write that blocks
    /// would: tests the loop's tick watch (docs/failsafes.md, "The station loop stalls").
    #[cfg_attr(feature = "clap", arg(long, value_name = "T:S", value_parser = stall_loop))]
    pub stall_loop: Vec<(f64, f64)>,
    /// The drone's simulated firmware has no log memory free, so its telemetry (battery,
    /// supervisor) cannot start: the station must refuse it before arming (repeatable).
    #[cfg_attr(feature = "clap", arg(long, value_name = "DRONE"))]
    pub no_telemetry: Vec<String>,
    /// The drone's Kalman filter never hears the external poses, so its variances never
    /// settle: the estimator gate must refuse it (repeatable).
    #[cfg_attr(feature = "clap", arg(long, value_name = "DRONE"))]
    pub no_poses: Vec<String>,
    /// The drone's filter converges DX, DY metres from Motive's pose (a swapped rigid body):
    /// the estimate gate must refuse it (repeatable).
    #[cfg_attr(feature = "clap", arg(long, value_name = "DRONE:DX,DY", allow_hyphen_values = true))]
    pub estimate_bias: Vec<String>,
    /// The drone's battery boots at this state of charge, 0 to 1 (repeatable); below about
    /// 0.75 the battery gate refuses it.
    #[cfg_attr(feature = "clap", arg(long, value_name = "DRONE:CHARGE"))]
    pub battery_charge: Vec<String>,
    /// The drone boots tumbled: the supervisor gate must refuse it (repeatable).
    #[cfg_attr(feature = "clap", arg(long, value_name = "DRONE"))]
    pub tumbled: Vec<String>,
    /// The drone boots locked, as after an emergency stop: the supervisor gate must refuse
    /// it (repeatable).
    #[cfg_attr(feature = "clap", arg(long, value_name = "DRONE"))]
    pub locked: Vec<String>,
    /// The firmware the simulated drones run (with --serve too): 2023.11, 2024.10, 2025.02,
    /// 2025.09, 2025.12.1, 2026.04, 2026.08 or crazysim (the SITL build), with -brushless
    /// for an arming-required build (2.1 Brushless, Bolt); DRONE:BUILD for one drone
    /// (repeatable, later ones win). Default: 2026.08 on a Crazyflie 2.1, auto-arming.
    #[cfg_attr(feature = "clap", arg(long, value_name = "[DRONE:]BUILD"))]
    pub firmware: Vec<String>,
    /// The drone boots crashed: it flies only after a crash-recovery request (repeatable).
    #[cfg_attr(feature = "clap", arg(long, value_name = "DRONE"))]
    pub crashed: Vec<String>,
    /// The drone's emergency stop does nothing, by packet, param or watchdog: the station
    /// must report the stop unconfirmed (repeatable).
    #[cfg_attr(feature = "clap", arg(long, value_name = "DRONE"))]
    pub ignores_estop: Vec<String>,
    /// The drone's emergency-stop packets are lost; the param stabilizer.stop still stops it
    /// (repeatable).
    #[cfg_attr(feature = "clap", arg(long, value_name = "DRONE"))]
    pub ignores_estop_packets: Vec<String>,
}

impl FaultSpecs {
    /// The schedule these flags ask for, or the first spec that is wrong (flags in the order
    /// of the fields, each flag's specs in order). Drone names are not checked here: the
    /// dry run's world does not know the fleet file; see [`Faults::drones_named`]; nor are
    /// `--panic-task` and `--stall-loop`, which the station injects, not the world.
    pub fn faults(&self) -> Result<Faults, FaultSpecError> {
        let mut faults = Faults {
            mocap_loss: probability("--mocap-loss", self.mocap_loss)?,
            radio_loss: probability("--radio-loss", self.radio_loss)?,
            ..Faults::default()
        };
        faults.occlusions = self.occlude.iter().map(|s| occlusion(s)).collect::<Result<_, _>>()?;
        faults.kill_links = self.kill_link.iter().map(|s| kill_link(s)).collect::<Result<_, _>>()?;
        faults.gusts = self.gust.iter().map(|s| gust(s)).collect::<Result<_, _>>()?;
        faults.estimate_bias =
            self.estimate_bias.iter().map(|s| estimate_bias(s)).collect::<Result<_, _>>()?;
        faults.battery_charge =
            self.battery_charge.iter().map(|s| battery_charge(s)).collect::<Result<_, _>>()?;
        faults.battery_life = self.battery_life.iter().map(|s| battery_life(s)).collect::<Result<_, _>>()?;
        faults.no_telemetry = self.no_telemetry.clone();
        faults.no_poses = self.no_poses.clone();
        faults.tumbled = self.tumbled.clone();
        faults.locked = self.locked.clone();
        faults.link_pauses = self.link_pause.iter().map(|s| link_pause(s)).collect::<Result<_, _>>()?;
        faults.firmware = self.firmware.iter().map(|s| firmware(s)).collect::<Result<_, _>>()?;
        faults.crashed = self.crashed.clone();
        faults.ignores_estop = self.ignores_estop.clone();
        faults.ignores_estop_packets = self.ignores_estop_packets.clone();
        Ok(faults)
    }
}

impl Faults {
    /// Every drone a fault names, with the flag that named it, so the caller can check the
    /// names against its fleet and say which flag named a drone it does not have.
    pub fn drones_named(&self) -> impl Iterator<Item = (&'static str, &str)> {
        self.occlusions
            .iter()
            .map(|(d, ..)| ("--occlude", d.as_str()))
            .chain(self.kill_links.iter().map(|(d, _)| ("--kill-link", d.as_str())))
            .chain(self.gusts.iter().map(|(d, ..)| ("--gust", d.as_str())))
            .chain(self.battery_life.iter().map(|(d, _)| ("--battery-life", d.as_str())))
            .chain(self.no_telemetry.iter().map(|d| ("--no-telemetry", d.as_str())))
            .chain(self.no_poses.iter().map(|d| ("--no-poses", d.as_str())))
            .chain(self.estimate_bias.iter().map(|(d, _)| ("--estimate-bias", d.as_str())))
            .chain(self.battery_charge.iter().map(|(d, _)| ("--battery-charge", d.as_str())))
            .chain(self.tumbled.iter().map(|d| ("--tumbled", d.as_str())))
            .chain(self.locked.iter().map(|d| ("--locked", d.as_str())))
            .chain(self.link_pauses.iter().filter_map(|(d, ..)| Some(("--link-pause", d.as_deref()?))))
            .chain(self.firmware.iter().filter_map(|(d, _)| Some(("--firmware", d.as_deref()?))))
            .chain(self.crashed.iter().map(|d| ("--crashed", d.as_str())))
            .chain(self.ignores_estop.iter().map(|d| ("--ignores-estop", d.as_str())))
            .chain(self.ignores_estop_packets.iter().map(|d| ("--ignores-estop-packets", d.as_str())))
    }
}

/// `--occlude DRONE:T0-T1`: the drone is hidden from the cameras from T0 until T1.
pub fn occlusion(spec: &str) -> Result<(String, f64, f64), FaultSpecError> {
    const FLAG: &str = "--occlude";
    let (drone, span) = split(FLAG, spec, "DRONE:T0-T1")?;
    let (a, b) = span
        .split_once('-')
        .ok_or_else(|| error(FLAG, spec, SpecProblem::Form("DRONE:T0-T1, e.g. cf2:5-7")))?;
    let (a, b) = (seconds(FLAG, spec, a)?, seconds(FLAG, spec, b)?);
    if b <= a {
        return Err(error(FLAG, spec, SpecProblem::Order));
    }
    Ok((drone.to_owned(), a, b))
}

/// `--kill-link DRONE:T`: the drone's radio link is cut at T.
pub fn kill_link(spec: &str) -> Result<(String, f64), FaultSpecError> {
    drone_at("--kill-link", spec)
}

/// `--panic-task DRONE:T`: the station's task for the drone panics at T (a station fault,
/// not the world's; the same form as `--kill-link`).
pub fn panic_task(spec: &str) -> Result<(String, f64), FaultSpecError> {
    drone_at("--panic-task", spec)
}

/// `--gust DRONE:T:DX,DY`: at T the drone is moved by (DX, DY) metres.
pub fn gust(spec: &str) -> Result<(String, f64, [f64; 2]), FaultSpecError> {
    const FLAG: &str = "--gust";
    const FORM: &str = "DRONE:T:DX,DY, e.g. cf1:4:0.5,0";
    let mut parts = spec.splitn(3, ':');
    let (Some(drone), Some(t), Some(d)) = (parts.next(), parts.next(), parts.next()) else {
        return Err(error(FLAG, spec, SpecProblem::Form(FORM)));
    };
    let t = seconds(FLAG, spec, t)?;
    Ok((drone.to_owned(), t, metres_xy(FLAG, spec, d, FORM)?))
}

/// `--link-pause [DRONE:]T:S`: from T, for S seconds, the drone's link (every drone's,
/// without DRONE) carries nothing either way, as a radio channel jammed or a network that
/// stalls; the firmware flies on.
pub fn link_pause(spec: &str) -> Result<(Option<String>, f64, f64), FaultSpecError> {
    const FLAG: &str = "--link-pause";
    const FORM: &str = "[DRONE:]T:S, e.g. 7:1.0 (every drone) or cf2:7:1.0";
    let parts: Vec<&str> = spec.split(':').collect();
    let (drone, t, s) = match parts[..] {
        [t, s] => (None, t, s),
        [drone, t, s] if !drone.is_empty() => (Some(drone.to_owned()), t, s),
        _ => return Err(error(FLAG, spec, SpecProblem::Form(FORM))),
    };
    let (t, s) = (seconds(FLAG, spec, t)?, seconds(FLAG, spec, s)?);
    if s <= 0.0 {
        return Err(error(FLAG, spec, SpecProblem::EmptyPause));
    }
    Ok((drone, t, s))
}

/// `--firmware [DRONE:]BUILD`: the drone (every drone, without DRONE) runs `BUILD`, a
/// release name such as `2025.02`, `-brushless` for an arming-required build, or
/// `crazysim` ([`crate::crazyflie::FirmwareBuild`]).
pub fn firmware(spec: &str) -> Result<(Option<String>, crate::crazyflie::FirmwareBuild), FaultSpecError> {
    const FLAG: &str = "--firmware";
    let (drone, build) = match spec.split_once(':') {
        Some((drone, build)) if !drone.is_empty() => (Some(drone.to_owned()), build),
        Some(_) => {
            return Err(error(
                FLAG,
                spec,
                SpecProblem::Form("[DRONE:]BUILD, e.g. 2025.02 or cf2:2026.08-brushless"),
            ));
        }
        None => (None, spec),
    };
    let build = build.parse().map_err(|e| error(FLAG, spec, SpecProblem::Firmware(e)))?;
    Ok((drone, build))
}

/// `--estimate-bias DRONE:DX,DY`: the drone's filter converges (DX, DY) metres off.
pub fn estimate_bias(spec: &str) -> Result<(String, [f64; 2]), FaultSpecError> {
    const FLAG: &str = "--estimate-bias";
    const FORM: &str = "DRONE:DX,DY, e.g. cf1:0.5,0";
    let (drone, d) = split(FLAG, spec, FORM)?;
    Ok((drone.to_owned(), metres_xy(FLAG, spec, d, FORM)?))
}

/// `--battery-charge DRONE:CHARGE`: the drone's battery boots at this charge, 0 to 1.
pub fn battery_charge(spec: &str) -> Result<(String, f64), FaultSpecError> {
    const FLAG: &str = "--battery-charge";
    let (drone, v) = split(FLAG, spec, "DRONE:CHARGE, e.g. cf1:0.3")?;
    let charge =
        range::unit(v).map_err(|why| error(FLAG, spec, SpecProblem::Charge { text: v.to_owned(), why }))?;
    Ok((drone.to_owned(), charge))
}

/// `--battery-life DRONE:S`: a full battery of the drone lasts S seconds of flight (S > 0).
pub fn battery_life(spec: &str) -> Result<(String, f64), FaultSpecError> {
    const FLAG: &str = "--battery-life";
    let (drone, s) = split(FLAG, spec, "DRONE:S")?;
    let life = seconds(FLAG, spec, s)?;
    if life <= 0.0 {
        return Err(error(FLAG, spec, SpecProblem::EmptyBattery));
    }
    Ok((drone.to_owned(), life))
}

/// A loss probability given as a number (the binary's flag parser bounds it already; this
/// keeps a caller that builds the flags itself from scheduling an impossible loss).
pub fn probability(flag: &'static str, p: f64) -> Result<f64, FaultSpecError> {
    if (0.0..=1.0).contains(&p) { Ok(p) } else { Err(error(flag, &p.to_string(), SpecProblem::Probability)) }
}

/// `--stall-loop T:S`: the station loop stalls for S seconds at station time T, both within
/// a day, as a write that blocks would (docs/failsafes.md, "The station loop stalls").
pub fn stall_loop(spec: &str) -> Result<(f64, f64), StallSpecError> {
    let (t, s) = spec.split_once(':').ok_or_else(|| StallSpecError::Form(spec.to_owned()))?;
    let seconds = |v: &str| {
        v.trim()
            .parse::<f64>()
            .ok()
            .filter(|x| (0.0..=range::MAX_SECONDS).contains(x))
            .ok_or_else(|| StallSpecError::Seconds(v.to_owned()))
    };
    Ok((seconds(t)?, seconds(s)?))
}

/// A `--stall-loop` value that could not be used. It is parsed as the flag is read, so the
/// command line shows the flag and the value before this message.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StallSpecError {
    /// It is not `T:S`.
    #[error("{0:?}: expected T:S (seconds)")]
    Form(String),
    /// A time is not seconds from 0 to a day.
    #[error("{0:?} is not a number of seconds in [0, {max}]", max = range::MAX_SECONDS)]
    Seconds(String),
}

fn error(flag: &'static str, spec: &str, problem: SpecProblem) -> FaultSpecError {
    FaultSpecError { flag, spec: spec.to_owned(), problem }
}

/// `DRONE:REST` at the first colon.
fn split<'s>(
    flag: &'static str,
    spec: &'s str,
    form: &'static str,
) -> Result<(&'s str, &'s str), FaultSpecError> {
    spec.split_once(':').ok_or_else(|| error(flag, spec, SpecProblem::Form(form)))
}

/// `DRONE:T`.
fn drone_at(flag: &'static str, spec: &str) -> Result<(String, f64), FaultSpecError> {
    let (drone, t) = split(flag, spec, "DRONE:T")?;
    Ok((drone.to_owned(), seconds(flag, spec, t)?))
}

/// A time in a spec: seconds from 0 to a day.
fn seconds(flag: &'static str, spec: &str, text: &str) -> Result<f64, FaultSpecError> {
    range::seconds(text).map_err(|why| error(flag, spec, SpecProblem::Seconds { text: text.to_owned(), why }))
}

/// `DX,DY` in metres: two finite numbers, at most [`MAX_DISPLACEMENT_M`] each.
fn metres_xy(
    flag: &'static str,
    spec: &str,
    text: &str,
    form: &'static str,
) -> Result<[f64; 2], FaultSpecError> {
    let parsed: Result<Vec<f64>, _> = text.split(',').map(|v| v.trim().parse::<f64>()).collect();
    let parsed =
        parsed.map_err(|_| error(flag, spec, SpecProblem::NotMetres { text: text.to_owned(), form }))?;
    let [dx, dy] = parsed[..] else {
        return Err(error(flag, spec, SpecProblem::Form(form)));
    };
    if !(dx.abs() <= MAX_DISPLACEMENT_M && dy.abs() <= MAX_DISPLACEMENT_M) {
        return Err(error(flag, spec, SpecProblem::TooFar));
    }
    Ok([dx, dy])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_loop_stall_is_two_times_within_a_day() {
        assert_eq!(stall_loop("8:0.3"), Ok((8.0, 0.3)));
        assert_eq!(stall_loop(" 8 : 1 "), Ok((8.0, 1.0)));
        assert_eq!(stall_loop("8").unwrap_err().to_string(), "\"8\": expected T:S (seconds)");
        assert_eq!(
            stall_loop("8:-1").unwrap_err().to_string(),
            "\"-1\" is not a number of seconds in [0, 86400]"
        );
        assert!(stall_loop("8:1e9").is_err());
        assert!(stall_loop("NaN:1").is_err());
    }

    fn message<T: std::fmt::Debug>(r: Result<T, FaultSpecError>) -> String {
        r.unwrap_err().to_string()
    }

    #[test]
    fn good_specs_fill_the_schedule_in_order() {
        let s = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let (occlude, kill, gust, bias) =
            (s(&["cf2:5-7"]), s(&["cf1:3"]), s(&["cf1:4:-0.5, 0"]), s(&["cf3:0.5,0"]));
        let (charge, life, named) = (s(&["cf1:0.3"]), s(&["cf4:60"]), s(&["cf5"]));
        let specs = FaultSpecs {
            mocap_loss: 0.1,
            occlude: occlude.clone(),
            kill_link: kill.clone(),
            gust: gust.clone(),
            estimate_bias: bias.clone(),
            battery_charge: charge.clone(),
            battery_life: life.clone(),
            tumbled: named.clone(),
            ..FaultSpecs::default()
        };
        let f = specs.faults().unwrap();
        assert_eq!(f.mocap_loss, 0.1);
        assert_eq!(f.occlusions, [("cf2".to_string(), 5.0, 7.0)]);
        assert_eq!(f.kill_links, [("cf1".to_string(), 3.0)]);
        assert_eq!(f.gusts, [("cf1".to_string(), 4.0, [-0.5, 0.0])]);
        assert_eq!(f.estimate_bias, [("cf3".to_string(), [0.5, 0.0])]);
        assert_eq!(f.battery_charge, [("cf1".to_string(), 0.3)]);
        assert_eq!(f.battery_life, [("cf4".to_string(), 60.0)]);
        let named: Vec<_> = f.drones_named().collect();
        assert_eq!(
            named,
            [
                ("--occlude", "cf2"),
                ("--kill-link", "cf1"),
                ("--gust", "cf1"),
                ("--battery-life", "cf4"),
                ("--estimate-bias", "cf3"),
                ("--battery-charge", "cf1"),
                ("--tumbled", "cf5"),
            ]
        );
        assert_eq!(panic_task("cf2:86400"), Ok(("cf2".to_string(), 86_400.0)));
    }

    #[test]
    fn each_bad_spec_says_what_is_wrong_with_flag_and_spec() {
        assert_eq!(message(occlusion("cf1")), "--occlude cf1: expected DRONE:T0-T1");
        assert_eq!(message(occlusion("cf1:5")), "--occlude cf1:5: expected DRONE:T0-T1, e.g. cf2:5-7");
        assert_eq!(message(occlusion("cf1:7-5")), "--occlude cf1:7-5: T1 must come after T0");
        assert_eq!(
            message(occlusion("cf1:a-5")),
            "--occlude cf1:a-5: \"a\" is not a number of seconds: not a number; expected one in [0, 86400]"
        );
        assert_eq!(message(kill_link("cf1")), "--kill-link cf1: expected DRONE:T");
        assert_eq!(message(panic_task("cf2")), "--panic-task cf2: expected DRONE:T");
        assert_eq!(message(gust("cf1:2")), "--gust cf1:2: expected DRONE:T:DX,DY, e.g. cf1:4:0.5,0");
        assert_eq!(
            message(gust("cf1:2:x,0")),
            "--gust cf1:2:x,0: \"x,0\" is not DX,DY in metres (DRONE:T:DX,DY, e.g. cf1:4:0.5,0)"
        );
        assert_eq!(
            message(gust("cf1:2:1,2,3")),
            "--gust cf1:2:1,2,3: expected DRONE:T:DX,DY, e.g. cf1:4:0.5,0"
        );
        assert_eq!(
            message(estimate_bias("cf1")),
            "--estimate-bias cf1: expected DRONE:DX,DY, e.g. cf1:0.5,0"
        );
        assert_eq!(
            message(battery_charge("cf1:1.5")),
            "--battery-charge cf1:1.5: \"1.5\" is not a charge from 0 to 1: must lie in [0, 1]"
        );
        assert_eq!(
            message(battery_charge("cf1")),
            "--battery-charge cf1: expected DRONE:CHARGE, e.g. cf1:0.3"
        );
        assert_eq!(message(battery_life("cf4:0")), "--battery-life cf4:0: a battery lasts more than 0 s");
        assert_eq!(message(battery_life("cf4")), "--battery-life cf4: expected DRONE:S");
        assert_eq!(
            message(probability("--mocap-loss", 1.5)),
            "--mocap-loss 1.5: a probability is between 0 and 1"
        );
        let occlude = vec!["cf1:1-2".to_string(), "cf1:2-1".to_string()];
        let e = FaultSpecs { occlude: occlude.clone(), ..FaultSpecs::default() }.faults().unwrap_err();
        assert_eq!((e.flag, e.spec.as_str(), e.problem), ("--occlude", "cf1:2-1", SpecProblem::Order));
    }

    #[test]
    fn a_firmware_names_one_drone_or_every_one() {
        use crate::crazyflie::{FirmwareBuild, FirmwareRelease};
        let old = FirmwareBuild::new(FirmwareRelease::R2025_02);
        assert_eq!(firmware("2025.02"), Ok((None, old)));
        assert_eq!(firmware("cf2:2025.02-brushless"), Ok((Some("cf2".to_string()), old.arming_required())));
        let bad = message(firmware("cf2:2024.1"));
        assert!(
            bad.starts_with("--firmware cf2:2024.1: unknown firmware \"2024.1\": the known ones are 2023.11"),
            "{bad}"
        );
        let builds = vec!["cf3:crazysim".to_string(), "2026.04".to_string()];
        let named = vec!["cf1".to_string()];
        let specs = FaultSpecs { firmware: builds.clone(), crashed: named.clone(), ..FaultSpecs::default() };
        let f = specs.faults().unwrap();
        assert_eq!(f.drones_named().collect::<Vec<_>>(), [("--firmware", "cf3"), ("--crashed", "cf1")]);
    }

    #[test]
    fn a_link_pause_names_one_drone_or_every_one() {
        assert_eq!(link_pause("7:1.5"), Ok((None, 7.0, 1.5)));
        assert_eq!(link_pause("cf2:7:0.3"), Ok((Some("cf2".to_string()), 7.0, 0.3)));
        let form = "expected [DRONE:]T:S, e.g. 7:1.0 (every drone) or cf2:7:1.0";
        assert_eq!(message(link_pause("7")), format!("--link-pause 7: {form}"));
        assert_eq!(message(link_pause(":7:1")), format!("--link-pause :7:1: {form}"));
        assert_eq!(message(link_pause("cf1:7:1:2")), format!("--link-pause cf1:7:1:2: {form}"));
        assert_eq!(message(link_pause("cf1:7:0")), "--link-pause cf1:7:0: a pause lasts more than 0 s");
        assert!(message(link_pause("7:1e300")).contains("must lie in [0, 86400]"));
        let pauses = vec!["cf3:1:1".to_string(), "2:1".to_string()];
        let f = FaultSpecs { link_pause: pauses.clone(), ..FaultSpecs::default() }.faults().unwrap();
        assert_eq!(f.drones_named().collect::<Vec<_>>(), [("--link-pause", "cf3")], "every drone names none");
    }

    #[test]
    fn times_and_displacements_that_would_overflow_are_refused() {
        assert_eq!(
            message(kill_link("cf1:1e300")),
            "--kill-link cf1:1e300: \"1e300\" is not a number of seconds: must lie in [0, 86400]"
        );
        assert_eq!(
            message(panic_task("cf2:inf")),
            "--panic-task cf2:inf: \"inf\" is not a number of seconds: must lie in [0, 86400]"
        );
        assert!(
            message(occlusion("cf2:0-1e300")).starts_with("--occlude cf2:0-1e300: \"1e300\" is not a number")
        );
        assert!(message(battery_life("cf4:1e300")).contains("must lie in [0, 86400]"));
        for d in ["1e300,0", "0,NaN", "100.5,0", "0,-inf"] {
            assert_eq!(
                message(gust(&format!("cf1:1:{d}"))),
                format!("--gust cf1:1:{d}: DX,DY must be finite metres, at most 100 each")
            );
        }
        assert_eq!(gust("cf1:1:-100,100").unwrap().2, [-100.0, 100.0]);
        assert!(probability("--radio-loss", f64::NAN).is_err());
    }
}
