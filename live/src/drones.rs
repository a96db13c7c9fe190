//! `/station/drones`: one JSON message per tick with a row per drone, the figures a lab
//! plots and tabulates (Foxglove's Plot panel takes paths such as
//! `/station/drones.drones[:]{name=="cf1"}.eta`; its Table panel shows the rows).

use serde::Serialize;

use rpf_record::ChannelDef;
use rpf_station::{Fleet, Flight};

/// `/station/drones`: a row per enabled drone, each tick (JSON, schema `rpf.live.Drones`).
pub const CHANNEL: ChannelDef = ChannelDef::json("/station/drones", "rpf.live.Drones", SCHEMA);

const SCHEMA: &str = r#"{"title":"rpf.live.Drones","type":"object","properties":{
"t":{"type":"number","description":"station time, s"},
"drones":{"type":"array","items":{"type":"object","properties":{
"name":{"type":"string"},
"phase":{"type":"string","description":"the mission's phase, as the status table says it (held: the operator's hold keeps it)"},
"held":{"type":"boolean","description":"the operator's hold keeps it where it is"},
"mission_phase":{"type":"string","description":"the mission's own phase, held or not (holding: arrived at its goal)"},
"leg":{"type":"integer","description":"the leg flown now, from 1"},
"legs":{"type":"integer","description":"how many legs in all"},
"goal":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}},"description":"m; z the height it flies the leg at"},
"position":{"type":["object","null"],"properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}},"description":"latest pose, m"},
"setpoint":{"type":["object","null"],"properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}},"description":"streamed this tick, m"},
"eta":{"type":["number","null"],"description":"η, the repulsive gain the policy set"},
"lambda":{"type":["number","null"],"description":"λ, the attractive gain the policy set"},
"battery_v":{"type":["number","null"]},
"link_quality":{"type":["number","null"],"description":"0 to 1"},
"pose_age_s":{"type":["number","null"],"description":"age of the latest pose, s"}}}}}}"#;

#[derive(Serialize)]
struct Goal {
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Serialize)]
struct Xyz {
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Serialize)]
struct Row<'a> {
    name: &'a str,
    phase: String,
    held: bool,
    mission_phase: String,
    leg: usize,
    legs: usize,
    goal: Goal,
    position: Option<Xyz>,
    setpoint: Option<Xyz>,
    eta: Option<f64>,
    lambda: Option<f64>,
    battery_v: Option<f64>,
    link_quality: Option<f64>,
    pose_age_s: Option<f64>,
}

#[derive(Serialize)]
struct Rows<'a> {
    t: f64,
    drones: Vec<Row<'a>>,
}

pub(crate) struct Table {
    names: Vec<String>,
    enabled: Vec<bool>,
}

impl Table {
    pub(crate) fn new(fleet: &Fleet) -> Self {
        Table {
            names: fleet.drones.iter().map(|d| d.name.clone()).collect(),
            enabled: fleet.drones.iter().map(|d| d.enabled).collect(),
        }
    }

    /// The rows at station time `t`, as JSON (a NaN is written as null).
    pub(crate) fn json(&self, t: f64, flight: &Flight) -> String {
        let xyz = |v: rpf_station::Vec3| Xyz { x: v.x, y: v.y, z: v.z };
        let drones = self
            .names
            .iter()
            .enumerate()
            .filter(|(i, _)| self.enabled.get(*i) == Some(&true))
            .filter_map(|(i, name)| {
                let m = flight.missions().get(i)?;
                let goal = m.goal();
                let gains = flight.gains().get(i).copied().flatten();
                Some(Row {
                    name,
                    phase: flight.state_words(i),
                    held: flight.held_drone(i),
                    mission_phase: m.phase().to_string(),
                    leg: m.leg() + 1,
                    legs: m.leg_count(),
                    goal: Goal { x: goal.x, y: goal.y, z: m.height() },
                    position: flight.poses().latest(i).map(|p| xyz(p.position)),
                    setpoint: flight.actions().get(i).and_then(|a| a.setpoint()).map(|s| xyz(s.position)),
                    eta: gains.map(|g| g.0),
                    lambda: gains.map(|g| g.1),
                    battery_v: flight.batteries().get(i).copied().flatten(),
                    link_quality: flight.link_quality().get(i).copied().flatten(),
                    pose_age_s: flight.poses().age(i, t),
                })
            })
            .collect();
        serde_json::to_string(&Rows { t, drones }).unwrap_or_else(|_| "{}".to_owned())
    }
}
