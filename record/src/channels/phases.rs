//! `/station/phases`: each drone's mission phases as it entered them.

use serde::{Deserialize, Serialize};

use super::{ChannelDef, null_as_nan};
use crate::RecordedPhase;

/// The drones' mission phases (JSON, schema `rpf.station.Phase`).
pub const CHANNEL: ChannelDef = ChannelDef::json("/station/phases", "rpf.station.Phase", SCHEMA);

const SCHEMA: &str = r#"{"title":"rpf.station.Phase","type":"object","properties":{
"t":{"type":"number","description":"station time, s"},
"drone":{"type":"integer"},"name":{"type":"string"},
"phase":{"type":"string","description":"the phase the drone entered"}}}"#;

#[derive(Serialize)]
pub(crate) struct Out<'a> {
    pub(crate) t: f64,
    pub(crate) drone: usize,
    pub(crate) name: &'a str,
    pub(crate) phase: &'a str,
}

#[derive(Deserialize)]
pub(crate) struct In {
    #[serde(deserialize_with = "null_as_nan")]
    t: f64,
    drone: usize,
    name: String,
    phase: String,
}

impl In {
    pub(crate) fn decode(self) -> RecordedPhase {
        let In { t, drone, name, phase } = self;
        RecordedPhase { t, drone, name, phase }
    }
}
