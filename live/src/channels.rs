//! The live view's channels as data, in the recording format's terms (rpf-record's
//! [`ChannelDef`]): each topic and schema is defined once, here or beside its encoder, and
//! [`Live`](crate::Live) builds its Foxglove channels from these.
//!
//! `/mocap/tf` is the recording's channel ([`TRANSFORMS`], with its encoder): the view
//! publishes the same messages, so a recording and the view draw alike, and the recorder
//! writes it itself. The view's [`OWN`] channels reach a recording through the view's sink.
//! A new live channel: its [`ChannelDef`] here (a JSON one beside its encoder, as
//! [`DRONES`] is), a row in [`ALL`] and [`OWN`], and its logging call in [`Live`](crate::Live).

use std::sync::Arc;

use foxglove::{Context, RawChannel, Schema};
pub use rpf_record::channels::TRANSFORMS;
use rpf_record::{ChannelDef, Encoding};

use crate::LiveError;
pub use crate::drones::CHANNEL as DRONES;

/// `/scene`: the arena and the fleet, whole in every message (`foxglove.SceneUpdate`).
pub const SCENE: ChannelDef = ChannelDef::protobuf("/scene", "foxglove.SceneUpdate");
/// `/station/log`: the operator's log (`foxglove.Log`).
pub const LOG: ChannelDef = ChannelDef::protobuf("/station/log", "foxglove.Log");

/// Every channel the view publishes.
pub const ALL: [&ChannelDef; 4] = [&SCENE, &TRANSFORMS, &DRONES, &LOG];
/// The view's own channels: a recording takes these from the view; the recorder writes the
/// rest of [`ALL`] itself.
pub const OWN: [&ChannelDef; 3] = [&SCENE, &DRONES, &LOG];

/// A raw channel for `def`, a JSON one: its messages are logged as encoded bytes.
pub(crate) fn json(context: &Arc<Context>, def: &'static ChannelDef) -> Result<Arc<RawChannel>, LiveError> {
    let mut builder = context.channel_builder(def.topic).message_encoding(def.message_encoding());
    if let Encoding::Json { name, schema } = def.encoding {
        builder = builder.schema(Schema::new(name, "jsonschema", schema.as_bytes().to_vec()));
    }
    builder.build_raw().map_err(|source| LiveError::Channel { topic: def.topic, source })
}

#[cfg(test)]
mod tests {
    use foxglove::messages::{Log, SceneUpdate};

    use super::*;

    #[test]
    fn each_topic_has_one_channel_and_the_view_s_own_are_not_the_recording_s() {
        for (i, a) in ALL.iter().enumerate() {
            assert!(ALL[i + 1..].iter().all(|b| a.topic != b.topic), "{} twice", a.topic);
        }
        for own in OWN {
            assert!(ALL.contains(&own));
            // A recording holds both: one topic in both would be two channels of one name.
            assert_eq!(rpf_record::channels::find(own.topic), None, "{} is the recording's", own.topic);
        }
        for def in ALL.iter().filter(|d| !OWN.contains(d)) {
            assert!(rpf_record::channels::find(def.topic).is_some(), "{} has no writer", def.topic);
        }
    }

    #[test]
    fn the_sdk_s_typed_channels_are_as_their_defs_say() {
        let context = Context::new();
        let scene = context.channel_builder(SCENE.topic).build::<SceneUpdate>();
        let log = context.channel_builder(LOG.topic).build::<Log>();
        let said = |encoding: &str, schema: Option<&Schema>| {
            (encoding.to_owned(), schema.map(|s| (s.name.clone(), s.encoding.clone())))
        };
        for (def, got) in [
            (SCENE, said(scene.message_encoding(), scene.schema())),
            (LOG, said(log.message_encoding(), log.schema())),
        ] {
            let (name, encoding) = def.schema_name().unwrap();
            assert_eq!(
                got,
                (def.message_encoding().to_owned(), Some((name.to_owned(), encoding.to_owned())))
            );
        }
    }

    /// A frame with one tracked body, received at `received`.
    fn frame(received: std::time::Duration) -> rpf_mocap::PoseFrame {
        rpf_mocap::PoseFrame {
            frame_number: 1,
            timestamp: 0.5,
            mid_exposure: None,
            server_latency: None,
            received,
            models_changed: false,
            bodies: vec![rpf_mocap::BodyPose {
                id: 1,
                name: Some("cf1".into()),
                position: [0.5, 0.0, 1.0],
                orientation: [0.0, 0.0, 0.0, 1.0],
                valid: true,
                mean_marker_error: 0.0,
            }],
        }
    }

    #[test]
    fn the_recording_gets_the_view_s_own_channels_as_defined_and_not_the_transforms() {
        let fleet = rpf_station::Fleet::from_toml(include_str!("../../fleet.toml"), "fleet.toml").unwrap();
        let policy = rpf_policy::policy_for(fleet.planner.method, &fleet.planner.policy).unwrap();
        let planning = rpf_station::Planning::new(&fleet, policy).unwrap();
        let flight = rpf_station::Flight::new(&fleet, planning, 0.0);
        let mut live = crate::Live::new(&fleet).unwrap();
        let got = Arc::new(std::sync::Mutex::new(Vec::new()));
        let into = Arc::clone(&got);
        live.record_into(move |p| into.lock().unwrap().push(p));
        let stamp = std::time::Duration::from_secs(1_765_616_400);
        live.frame(stamp, &frame(stamp));
        live.tick(stamp, 0.0, &flight);
        live.event(stamp, crate::LogLevel::Info, "take-off");
        live.stop();
        let got = got.lock().unwrap();
        let topics: Vec<&str> = got.iter().map(|p| p.topic.as_str()).collect();
        assert_eq!(topics, OWN.map(|d| d.topic), "each of the view's own channels, once, in order");
        for (p, def) in got.iter().zip(OWN) {
            assert_eq!(p.encoding, def.message_encoding(), "{}", def.topic);
            let schema = p.schema.as_ref().map(|(name, encoding, _)| (name.as_str(), encoding.as_str()));
            assert_eq!(schema, def.schema_name(), "{}", def.topic);
            if let Encoding::Json { schema, .. } = def.encoding {
                assert_eq!(p.schema.as_ref().map(|s| s.2.as_slice()), Some(schema.as_bytes()));
            }
        }
    }
}
