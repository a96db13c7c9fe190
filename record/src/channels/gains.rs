//! `/station/gains`: the gains (η, λ) the planner used for each drone, each tick.

use serde::{Deserialize, Serialize};

use super::{ChannelDef, null_as_nan};
use crate::RecordedGains;

/// The planner's gains per drone and tick (JSON, schema `rpf.station.Gains`).
pub const CHANNEL: ChannelDef = ChannelDef::json("/station/gains", "rpf.station.Gains", SCHEMA);

const SCHEMA: &str = r#"{"title":"rpf.station.Gains","type":"object","properties":{
"t":{"type":"number","description":"station time, s"},
"drone":{"type":"integer"},"name":{"type":"string"},
"eta":{"type":"number","description":"repulsive gain"},
"lambda":{"type":"number","description":"attractive gain"}}}"#;

#[derive(Serialize)]
pub(crate) struct Out<'a> {
    pub(crate) t: f64,
    pub(crate) drone: usize,
    pub(crate) name: &'a str,
    pub(crate) eta: f64,
    pub(crate) lambda: f64,
}

#[derive(Deserialize)]
pub(crate) struct In {
    #[serde(deserialize_with = "null_as_nan")]
    t: f64,
    drone: usize,
    name: String,
    #[serde(deserialize_with = "null_as_nan")]
    eta: f64,
    #[serde(deserialize_with = "null_as_nan")]
    lambda: f64,
}

impl In {
    pub(crate) fn decode(self) -> RecordedGains {
        let In { t, drone, name, eta, lambda } = self;
        RecordedGains { t, drone, name, eta, lambda }
    }
}
