//! `/station/setpoints`: every setpoint streamed to a drone, the figures a replay is judged by.

use serde::{Deserialize, Serialize};

use rpf_station::{Action, HoldReason};

use super::{ChannelDef, null_as_nan};
use crate::RecordedSetpoint;

/// The setpoints streamed to the drones (JSON, schema `rpf.station.Setpoint`).
pub const CHANNEL: ChannelDef = ChannelDef::json("/station/setpoints", "rpf.station.Setpoint", SCHEMA);

const SCHEMA: &str = r#"{"title":"rpf.station.Setpoint","type":"object","properties":{
"t":{"type":"number","description":"station time, s"},
"drone":{"type":"integer","description":"index in the fleet file"},
"name":{"type":"string","description":"drone name"},
"kind":{"type":"string","enum":["fly","hold"]},
"reason":{"type":"string","enum":["pose_stale","non_finite","separation","closing"],"description":"why it holds (hold only)"},
"x":{"type":"number","description":"m, Z-up world"},"y":{"type":"number"},"z":{"type":"number"},
"yaw":{"type":"number","description":"rad, counter-clockwise from +x"}}}"#;

#[derive(Serialize)]
pub(crate) struct Out<'a> {
    t: f64,
    drone: usize,
    name: &'a str,
    kind: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    reason: Option<&'static str>,
    x: f64,
    y: f64,
    z: f64,
    yaw: f64,
}

/// The label of a hold reason in the message.
fn hold_label(reason: HoldReason) -> &'static str {
    match reason {
        HoldReason::PoseStale => "pose_stale",
        HoldReason::NonFinite => "non_finite",
        HoldReason::Separation => "separation",
        HoldReason::Closing => "closing",
    }
}

/// The message of `action`'s setpoint, or `None` for an action that streams none
/// ([`Action::Land`], [`Action::Idle`]).
pub(crate) fn encode<'a>(t: f64, drone: usize, name: &'a str, action: &Action) -> Option<Out<'a>> {
    let (setpoint, kind, reason) = match action {
        Action::Fly(s) => (s, "fly", None),
        Action::Hold(s, reason) => (s, "hold", Some(hold_label(*reason))),
        Action::Land(_) | Action::Idle => return None,
    };
    let p = setpoint.position;
    Some(Out { t, drone, name, kind, reason, x: p.x, y: p.y, z: p.z, yaw: setpoint.yaw })
}

#[derive(Deserialize)]
#[serde(rename_all = "lowercase")]
enum Kind {
    Fly,
    Hold,
}

#[derive(Deserialize)]
pub(crate) struct In {
    #[serde(deserialize_with = "null_as_nan")]
    t: f64,
    drone: usize,
    name: String,
    kind: Kind,
    #[serde(deserialize_with = "null_as_nan")]
    x: f64,
    #[serde(deserialize_with = "null_as_nan")]
    y: f64,
    #[serde(deserialize_with = "null_as_nan")]
    z: f64,
    #[serde(deserialize_with = "null_as_nan")]
    yaw: f64,
}

impl In {
    pub(crate) fn decode(self) -> RecordedSetpoint {
        let In { t, drone, name, kind, x, y, z, yaw } = self;
        RecordedSetpoint { t, drone, name, hold: matches!(kind, Kind::Hold), position: [x, y, z], yaw }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every hold reason, each named once: the match has no default arm, so a new reason
    /// fails to compile here until it is listed (and so checked against the schema below).
    fn every_hold_reason() -> Vec<HoldReason> {
        let all =
            vec![HoldReason::PoseStale, HoldReason::NonFinite, HoldReason::Separation, HoldReason::Closing];
        for reason in &all {
            match reason {
                HoldReason::PoseStale
                | HoldReason::NonFinite
                | HoldReason::Separation
                | HoldReason::Closing => {}
            }
        }
        all
    }

    #[test]
    fn the_schema_lists_exactly_the_hold_reasons_the_messages_carry() {
        let schema: serde_json::Value = serde_json::from_str(SCHEMA).unwrap();
        let listed: Vec<&str> = schema["properties"]["reason"]["enum"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap())
            .collect();
        let labels: Vec<&str> = every_hold_reason().into_iter().map(hold_label).collect();
        assert_eq!(listed, labels);
    }
}
