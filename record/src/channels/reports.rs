//! `/station/reports`: every report of the drones' links the flight took (telemetry samples,
//! on-board poses, link quality, connect and handshake outcomes, link losses, emergency-stop
//! words), at its station time and its place among the frames and ticks, so that `rpf
//! replay` feeds the flight the very inputs it had and every failsafe, refusal and landing
//! happens again at the same tick.

use serde::{Deserialize, Serialize};

use rpf_station::duration::MAX_SECONDS;
use rpf_station::{DroneStatus, LinkReport, MissionInput, OnboardPose, StopReport, SupervisorState, Vec3};

use super::ChannelDef;

/// The drones' link reports (JSON, schema `rpf.station.Report`).
pub const CHANNEL: ChannelDef = ChannelDef::json("/station/reports", "rpf.station.Report", SCHEMA);

const SCHEMA: &str = r#"{"title":"rpf.station.Report","type":"object","properties":{
"t":{"type":"number","description":"station time the flight took it, s"},
"frames":{"type":"integer","description":"mocap frames the flight had handled before it"},
"ticks":{"type":"integer","description":"planner ticks the flight had run before it"},
"drone":{"type":"integer","description":"index in the fleet file"},"name":{"type":"string"},
"report":{"type":"string","enum":["input","status","quality","pose","stop"]},
"input":{"type":["string","null"],"enum":["connected","configured","armed","disarmed","link_lost","link_silent","link_found","no_telemetry","no_battery_log",null]},
"battery_v":{"type":["number","null"]},"estimate":{"type":["array","null"],"items":{"type":"number"}},
"variance_m2":{"type":["array","null"],"items":{"type":"number"}},
"supervisor":{"type":["integer","null"],"description":"supervisor.info bits as the station decoded them"},
"quality":{"type":["number","null"],"description":"share of packets acknowledged, 0..1"},
"position":{"type":["array","null"],"items":{"type":"number"}},"yaw":{"type":["number","null"],"description":"rad"},
"stop":{"type":["string","null"],"enum":["confirmed","unconfirmed",null]},
"means":{"type":["string","null"]},"after_s":{"type":["number","null"]},"locked":{"type":["boolean","null"]}}}"#;

/// A link report as the recording holds it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RecordedReport {
    /// Station time the flight took it, s.
    pub t: f64,
    /// Mocap frames the flight had handled before it.
    pub frames_before: u64,
    /// Planner ticks the flight had run before it.
    pub ticks_before: u64,
    /// The drone's index in the fleet file.
    pub drone: usize,
    /// The report.
    pub report: LinkReport,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
enum Kind {
    Input,
    Status,
    Quality,
    Pose,
    Stop,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
enum Input {
    Connected,
    Configured,
    Armed,
    Disarmed,
    LinkLost,
    LinkSilent,
    LinkFound,
    NoTelemetry,
    NoBatteryLog,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
enum Stop {
    Confirmed,
    Unconfirmed,
}

#[derive(Serialize, Deserialize, Default)]
pub(crate) struct ReportJson {
    t: f64,
    frames: u64,
    ticks: u64,
    drone: usize,
    name: String,
    report: Option<Kind>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    input: Option<Input>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    battery_v: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    estimate: Option<[Option<f64>; 3]>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    variance_m2: Option<[Option<f64>; 3]>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    supervisor: Option<u16>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    quality: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    position: Option<[f32; 3]>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    yaw: Option<f32>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    stop: Option<Stop>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    means: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    after_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    locked: Option<bool>,
}

/// The supervisor's bits as the station decoded them (the firmware's `supervisor.info`
/// layout, which rpf-link owns; here only as the recording's compact form).
fn supervisor_bits(s: &SupervisorState) -> u16 {
    let bits = [
        s.can_be_armed,
        s.armed,
        false, // 0x0004, auto-arm: not kept by the station
        s.can_fly,
        s.flying,
        s.tumbled,
        s.locked,
        s.crashed,
        s.high_level_active,
    ];
    bits.iter().enumerate().fold(0, |acc, (i, &on)| if on { acc | (1 << i) } else { acc })
}

fn supervisor_state(bits: u16) -> SupervisorState {
    let on = |i: u16| bits & (1 << i) != 0;
    SupervisorState {
        can_be_armed: on(0),
        armed: on(1),
        can_fly: on(3),
        flying: on(4),
        tumbled: on(5),
        locked: on(6),
        crashed: on(7),
        high_level_active: on(8),
    }
}

/// A number as JSON can hold it: NaN and the infinities as null.
fn number(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

fn nan_if_null(x: Option<f64>) -> f64 {
    x.unwrap_or(f64::NAN)
}

/// The means a confirmed stop names, as the static text the flight carries: rpf-link's
/// labels, or "an unrecorded means" for one this build does not know.
fn means_label(text: &str) -> &'static str {
    const KNOWN: [&str; 3] = ["the supervisor port", "the localization port", "the param stabilizer.stop"];
    KNOWN.into_iter().find(|k| *k == text).unwrap_or("an unrecorded means")
}

impl ReportJson {
    pub(crate) fn new(
        t: f64,
        frames: u64,
        ticks: u64,
        drone: usize,
        name: &str,
        report: &LinkReport,
    ) -> Self {
        let mut j = ReportJson { t, frames, ticks, drone, name: name.to_owned(), ..ReportJson::default() };
        match *report {
            LinkReport::Input(input) => {
                j.report = Some(Kind::Input);
                j.input = Some(match input {
                    MissionInput::Connected => Input::Connected,
                    MissionInput::Configured => Input::Configured,
                    MissionInput::Armed => Input::Armed,
                    MissionInput::Disarmed => Input::Disarmed,
                    MissionInput::LinkLost => Input::LinkLost,
                    MissionInput::LinkSilent => Input::LinkSilent,
                    MissionInput::LinkFound => Input::LinkFound,
                    MissionInput::NoTelemetry => Input::NoTelemetry,
                    MissionInput::NoBatteryLog => Input::NoBatteryLog,
                });
            }
            LinkReport::Status(s) => {
                j.report = Some(Kind::Status);
                // JSON has no NaN: a value the drone did not give (no `pm` group: NaN volts)
                // is null, and reads back as NaN.
                j.battery_v = s.battery_v.is_finite().then_some(s.battery_v);
                j.estimate = Some([s.estimate.x, s.estimate.y, s.estimate.z].map(number));
                j.variance_m2 = Some(s.position_variance_m2.map(number));
                j.supervisor = Some(supervisor_bits(&s.supervisor));
            }
            LinkReport::Quality(q) => {
                j.report = Some(Kind::Quality);
                j.quality = Some(q);
            }
            LinkReport::Pose(p) => {
                j.report = Some(Kind::Pose);
                j.position = Some(p.position);
                j.yaw = Some(p.yaw);
            }
            LinkReport::Stop(StopReport::Confirmed { means, after_s, locked }) => {
                j.report = Some(Kind::Stop);
                j.stop = Some(Stop::Confirmed);
                j.means = Some(means.to_owned());
                j.after_s = Some(after_s);
                j.locked = Some(locked);
            }
            LinkReport::Stop(StopReport::Unconfirmed { supervisor_bits }) => {
                j.report = Some(Kind::Stop);
                j.stop = Some(Stop::Unconfirmed);
                j.supervisor = Some(supervisor_bits);
            }
        }
        j
    }

    /// The report, or which field is missing or out of range.
    pub(crate) fn report(&self, drones: usize) -> Result<RecordedReport, &'static str> {
        if !(0.0..=MAX_SECONDS).contains(&self.t) {
            return Err("t");
        }
        if self.drone >= drones {
            return Err("drone");
        }
        let report = match self.report.ok_or("report")? {
            Kind::Input => LinkReport::Input(match self.input.ok_or("input")? {
                Input::Connected => MissionInput::Connected,
                Input::Configured => MissionInput::Configured,
                Input::Armed => MissionInput::Armed,
                Input::Disarmed => MissionInput::Disarmed,
                Input::LinkLost => MissionInput::LinkLost,
                Input::LinkSilent => MissionInput::LinkSilent,
                Input::LinkFound => MissionInput::LinkFound,
                Input::NoTelemetry => MissionInput::NoTelemetry,
                Input::NoBatteryLog => MissionInput::NoBatteryLog,
            }),
            Kind::Status => {
                // Null volts: a firmware without a `pm` group (the battery gate is off).
                let battery_v = self.battery_v.unwrap_or(f64::NAN);
                let [x, y, z] = self.estimate.ok_or("estimate")?.map(nan_if_null);
                let variance = self.variance_m2.ok_or("variance_m2")?.map(nan_if_null);
                LinkReport::Status(DroneStatus {
                    battery_v,
                    estimate: Vec3::new(x, y, z),
                    position_variance_m2: variance,
                    supervisor: supervisor_state(self.supervisor.ok_or("supervisor")?),
                })
            }
            Kind::Quality => {
                LinkReport::Quality(self.quality.filter(|q| (0.0..=1.0).contains(q)).ok_or("quality")?)
            }
            Kind::Pose => {
                let position = self.position.filter(|p| p.iter().all(|x| x.is_finite())).ok_or("position")?;
                LinkReport::Pose(OnboardPose {
                    position,
                    yaw: self.yaw.filter(|y| y.is_finite()).ok_or("yaw")?,
                })
            }
            Kind::Stop => LinkReport::Stop(match self.stop.ok_or("stop")? {
                Stop::Confirmed => StopReport::Confirmed {
                    means: means_label(self.means.as_deref().ok_or("means")?),
                    after_s: self.after_s.filter(|s| s.is_finite()).ok_or("after_s")?,
                    locked: self.locked.ok_or("locked")?,
                },
                Stop::Unconfirmed => {
                    StopReport::Unconfirmed { supervisor_bits: self.supervisor.ok_or("supervisor")? }
                }
            }),
        };
        let (t, frames_before, ticks_before, drone) = (self.t, self.frames, self.ticks, self.drone);
        Ok(RecordedReport { t, frames_before, ticks_before, drone, report })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kind_of_report_reads_back_as_it_was_written() {
        let status = DroneStatus {
            battery_v: 3.9,
            estimate: Vec3::new(0.5, -1.25, 0.3),
            position_variance_m2: [1e-4, 2e-4, 3e-4],
            supervisor: SupervisorState { flying: true, high_level_active: true, ..SupervisorState::READY },
        };
        let reports = [
            LinkReport::Input(MissionInput::Connected),
            LinkReport::Input(MissionInput::NoBatteryLog),
            LinkReport::Status(status),
            LinkReport::Status(DroneStatus { battery_v: f64::NAN, ..status }),
            LinkReport::Quality(0.75),
            LinkReport::Pose(OnboardPose { position: [1.0, 2.0, 0.5], yaw: 0.25 }),
            LinkReport::Stop(StopReport::Confirmed {
                means: "the param stabilizer.stop",
                after_s: 0.6,
                locked: false,
            }),
            LinkReport::Stop(StopReport::Unconfirmed { supervisor_bits: 0x011e }),
        ];
        for (k, report) in reports.iter().enumerate() {
            let json = serde_json::to_string(&ReportJson::new(1.5, 7, 3, 2, "cf3", report)).unwrap();
            let back: ReportJson = serde_json::from_str(&json).unwrap();
            let got = back.report(6).unwrap();
            assert_eq!((got.t, got.frames_before, got.ticks_before, got.drone), (1.5, 7, 3, 2), "{json}");
            match (got.report, *report) {
                // NaN is not equal to itself: the battery reads back as NaN, the rest as written.
                (LinkReport::Status(a), LinkReport::Status(b)) if b.battery_v.is_nan() => {
                    assert!(a.battery_v.is_nan(), "{k}: {json}");
                    assert_eq!((a.estimate, a.supervisor), (b.estimate, b.supervisor));
                }
                (a, b) => assert_eq!(a, b, "{k}: {json}"),
            }
        }
    }

    #[test]
    fn a_report_out_of_range_names_its_field() {
        let mut j = ReportJson::new(1.0, 0, 0, 0, "cf1", &LinkReport::Quality(0.5));
        j.quality = Some(7.0);
        assert_eq!(j.report(1).unwrap_err(), "quality");
        let j = ReportJson::new(1.0, 0, 0, 3, "cf4", &LinkReport::Quality(0.5));
        assert_eq!(j.report(2).unwrap_err(), "drone");
    }
}
