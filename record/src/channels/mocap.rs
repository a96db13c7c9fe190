//! The mocap channels: the raw NatNet datagrams, the record of truth (a replay re-decodes
//! them, [`read_mocap`](crate::read_mocap)), and the decoded frames for people and tools, as
//! rpf's pose JSON and as Foxglove transforms (which the live view publishes too, with
//! [`transforms_json`], so a recording and the live view draw alike).

use rpf_mocap::PoseFrame;

use super::ChannelDef;

/// `/natnet/datagram`: one whole UDP payload per message, as received; no schema.
pub const DATAGRAMS: ChannelDef = ChannelDef::raw("/natnet/datagram", "natnet");

/// `/mocap/poses`: one decoded frame per message (JSON, schema `rpf.mocap.PoseFrame`).
pub const POSES: ChannelDef = ChannelDef::json("/mocap/poses", "rpf.mocap.PoseFrame", POSE_SCHEMA);

/// `/mocap/tf`: one frame's tracked bodies as Foxglove's `FrameTransforms`, in JSON.
pub const TRANSFORMS: ChannelDef =
    ChannelDef::json("/mocap/tf", "foxglove.FrameTransforms", TRANSFORMS_SCHEMA);

/// Parent frame of the transforms on [`TRANSFORMS`], and the live view's scene frame.
pub const WORLD_FRAME: &str = "world";

const POSE_SCHEMA: &str = r#"{"title":"rpf.mocap.PoseFrame","type":"object","properties":{
"frame":{"type":"integer","description":"Motive frame number"},
"t":{"type":"number","description":"Motive timestamp, s since Motive started"},
"received":{"type":"number","description":"local receive time, s since the UNIX epoch"},
"mid_exposure":{"type":["number","null"],"description":"camera mid-exposure, s on the server clock"},
"server_latency":{"type":["number","null"],"description":"mid-exposure to transmit, s"},
"bodies":{"type":"array","items":{"type":"object","properties":{
"id":{"type":"integer"},"name":{"type":["string","null"]},
"pos":{"type":"array","items":{"type":["number","null"]},"description":"m, Z-up world"},
"quat":{"type":"array","items":{"type":["number","null"]},"description":"x, y, z, w"},
"valid":{"type":"boolean"},"err":{"type":["number","null"],"description":"mean marker error, m"}}}}}}"#;

const TRANSFORMS_SCHEMA: &str = r#"{"title":"foxglove.FrameTransforms","type":"object","properties":{
"transforms":{"type":"array","items":{"type":"object","properties":{
"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},
"parent_frame_id":{"type":"string"},"child_frame_id":{"type":"string"},
"translation":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}},
"rotation":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}}}}}}}"#;

/// A frame's message on [`POSES`] (rpf-mocap's JSON of a [`PoseFrame`]).
pub fn pose_json(frame: &PoseFrame) -> String {
    frame.to_json().to_string()
}

/// A frame's message on [`TRANSFORMS`]: each tracked body, [`WORLD_FRAME`] → its name.
pub fn transforms_json(frame: &PoseFrame) -> String {
    frame.transforms_json(WORLD_FRAME).to_string()
}
