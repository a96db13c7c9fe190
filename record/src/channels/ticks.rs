//! `/station/ticks`: every planner tick's station time and the frames handled before it, so
//! a replay ticks at the very same instants and in the same order among the frames.

use serde::{Deserialize, Serialize};

use super::ChannelDef;

/// The planner ticks (JSON, schema `rpf.station.Tick`).
pub const CHANNEL: ChannelDef = ChannelDef::json("/station/ticks", "rpf.station.Tick", SCHEMA);

const SCHEMA: &str = r#"{"title":"rpf.station.Tick","type":"object","properties":{
"t":{"type":"number","description":"station time of the tick, s"},
"frames":{"type":"integer","description":"mocap frames the flight handled before this tick"}}}"#;

#[derive(Serialize)]
pub(crate) struct Out {
    pub(crate) t: f64,
    pub(crate) frames: u64,
}

/// A tick as read; `frames` is absent in recordings made before rpf recorded it. The reader
/// checks `t` against the tick before (it needs the record so far).
#[derive(Deserialize)]
pub(crate) struct In {
    pub(crate) t: f64,
    #[serde(default)]
    pub(crate) frames: Option<u64>,
}
