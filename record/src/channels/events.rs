//! `/station/events`: what the operator was told, with a machine-readable kind.

use serde::{Deserialize, Serialize};

use super::{ChannelDef, null_as_nan};
use crate::RecordedEvent;

/// The station's events (JSON, schema `rpf.station.Event`).
pub const CHANNEL: ChannelDef = ChannelDef::json("/station/events", "rpf.station.Event", SCHEMA);

const SCHEMA: &str = r#"{"title":"rpf.station.Event","type":"object","properties":{
"t":{"type":"number","description":"station time, s"},
"kind":{"type":"string"},
"drone":{"type":["string","null"],"description":"drone name, null for the whole station"},
"text":{"type":"string"}}}"#;

#[derive(Serialize)]
pub(crate) struct Out<'a> {
    pub(crate) t: f64,
    pub(crate) kind: &'a str,
    pub(crate) drone: Option<&'a str>,
    pub(crate) text: &'a str,
}

#[derive(Deserialize)]
pub(crate) struct In {
    #[serde(deserialize_with = "null_as_nan")]
    t: f64,
    kind: String,
    drone: Option<String>,
    text: String,
}

impl In {
    pub(crate) fn decode(self) -> RecordedEvent {
        let In { t, kind, drone, text } = self;
        RecordedEvent { t, kind, drone, text }
    }
}
