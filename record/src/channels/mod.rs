//! The recording's channels as data: each one's topic, message encoding and schema, defined
//! once in its own module beside the code that encodes its messages and decodes them. The
//! writers ([`Recorder`](crate::Recorder), [`FlightRecorder`](crate::FlightRecorder)), the
//! reader ([`FlightRecord::read`](crate::FlightRecord::read), [`read_mocap`](crate::read_mocap))
//! and the live view (rpf-live publishes [`TRANSFORMS`] with its encoder) all take them from
//! here, so a topic cannot be spelled two ways or a schema drift from its writer.
//!
//! A new recording channel is a module here (its [`ChannelDef`], its JSON schema, its encoder
//! and decoder) and a row in [`ALL`]; [`FlightRecorder::create`](crate::FlightRecorder::create)
//! adds every station channel of [`ALL`] in order, and a test checks that a flight's file holds
//! exactly these channels (the live view's beside them, which rpf-live defines the same way).

pub(crate) mod commands;
pub(crate) mod crtp;
pub(crate) mod events;
pub(crate) mod gains;
pub mod mocap;
pub(crate) mod phases;
pub(crate) mod reports;
pub(crate) mod setpoints;
pub(crate) mod ticks;

pub use commands::CHANNEL as COMMANDS;
pub use crtp::CHANNEL as CRTP;
pub use events::CHANNEL as EVENTS;
pub use gains::CHANNEL as GAINS;
pub use mocap::{DATAGRAMS, POSES, TRANSFORMS};
pub use phases::CHANNEL as PHASES;
pub use reports::CHANNEL as REPORTS;
pub use setpoints::CHANNEL as SETPOINTS;
pub use ticks::CHANNEL as TICKS;

/// How a channel's messages are encoded, and the schema that describes them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    /// Bytes as they went over the wire (`natnet`, `crtp`): the message encoding names the
    /// format; no schema.
    Raw(&'static str),
    /// JSON (`json`) with a JSON schema (`jsonschema`): its name (the schema's `title`) and
    /// its text.
    Json {
        /// The schema's name.
        name: &'static str,
        /// The JSON schema.
        schema: &'static str,
    },
    /// A Foxglove SDK message in protobuf: the SDK's type holds the descriptor (the live view
    /// checks the two agree).
    Protobuf {
        /// The schema's name (`foxglove.SceneUpdate`).
        name: &'static str,
    },
}

/// One channel: a topic and how its messages are encoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ChannelDef {
    /// The topic; for a channel [`per_name`](Self::per_name), the prefix before the name.
    pub topic: &'static str,
    /// How its messages are encoded.
    pub encoding: Encoding,
    /// One channel per drone (or radio): the topic is `topic` followed by the name.
    pub per_name: bool,
}

impl ChannelDef {
    /// A JSON channel with its JSON schema.
    pub const fn json(topic: &'static str, name: &'static str, schema: &'static str) -> Self {
        ChannelDef { topic, encoding: Encoding::Json { name, schema }, per_name: false }
    }

    /// A channel of raw bytes in `message_encoding`.
    pub const fn raw(topic: &'static str, message_encoding: &'static str) -> Self {
        ChannelDef { topic, encoding: Encoding::Raw(message_encoding), per_name: false }
    }

    /// A channel of the Foxglove SDK's protobuf message `name`.
    pub const fn protobuf(topic: &'static str, name: &'static str) -> Self {
        ChannelDef { topic, encoding: Encoding::Protobuf { name }, per_name: false }
    }

    /// The MCAP message encoding: `json`, `protobuf`, or the raw format's name.
    pub const fn message_encoding(&self) -> &'static str {
        match self.encoding {
            Encoding::Raw(encoding) => encoding,
            Encoding::Json { .. } => "json",
            Encoding::Protobuf { .. } => "protobuf",
        }
    }

    /// The schema's name and encoding (`jsonschema`, `protobuf`), if it has one.
    pub const fn schema_name(&self) -> Option<(&'static str, &'static str)> {
        match self.encoding {
            Encoding::Raw(_) => None,
            Encoding::Json { name, .. } => Some((name, "jsonschema")),
            Encoding::Protobuf { name } => Some((name, "protobuf")),
        }
    }

    /// Whether `topic` is this channel's (one of its per-name topics, for those).
    pub fn holds(&self, topic: &str) -> bool {
        if self.per_name {
            topic.strip_prefix(self.topic).is_some_and(|name| !name.is_empty())
        } else {
            topic == self.topic
        }
    }
}

/// Every channel the recording format writes itself, in the order a flight's file adds them:
/// the mocap channels ([`Recorder`](crate::Recorder), `rpf mocap record` too), the station's
/// JSON channels ([`FlightRecorder`](crate::FlightRecorder)), and the CRTP channels, added per
/// drone at its first packet. The live view's own channels (`/scene`, …) are rpf-live's.
pub const ALL: [&ChannelDef; 11] = [
    &DATAGRAMS,
    &POSES,
    &TRANSFORMS,
    &SETPOINTS,
    &GAINS,
    &TICKS,
    &PHASES,
    &EVENTS,
    &COMMANDS,
    &REPORTS,
    &CRTP,
];

/// The station's JSON channels, in the order [`FlightRecorder::create`](crate::FlightRecorder::create) adds them.
pub(crate) const STATION: [&ChannelDef; 7] =
    [&SETPOINTS, &GAINS, &TICKS, &PHASES, &EVENTS, &COMMANDS, &REPORTS];

/// The channel of [`ALL`] that `topic` belongs to.
pub fn find(topic: &str) -> Option<&'static ChannelDef> {
    ALL.into_iter().find(|c| c.holds(topic))
}

/// A number written as null (JSON has no NaN: the writers write a NaN as null) reads as NaN.
pub(crate) fn null_as_nan<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(<Option<f64> as serde::Deserialize>::deserialize(d)?.unwrap_or(f64::NAN))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_topic_is_defined_once_and_no_topic_is_another_s_prefix() {
        for (i, a) in ALL.iter().enumerate() {
            for b in &ALL[i + 1..] {
                assert_ne!(a.topic, b.topic, "two channels on one topic");
                // A per-name family must not swallow another channel's topic.
                assert!(!a.holds(b.topic) && !b.holds(a.topic), "{} and {}", a.topic, b.topic);
            }
            assert_eq!(find(a.topic).map(|c| c.topic), (!a.per_name).then_some(a.topic));
        }
        assert_eq!(find("/crtp/cf2"), Some(&CRTP));
        assert_eq!(find("/crtp/"), None);
    }

    #[test]
    fn every_json_schema_is_json_titled_with_its_name() {
        for c in ALL {
            if let Encoding::Json { name, schema } = c.encoding {
                let v: serde_json::Value =
                    serde_json::from_str(schema).unwrap_or_else(|e| panic!("{name}: {e}"));
                assert_eq!(v["title"], name, "{}", c.topic);
            }
        }
    }

    #[test]
    fn the_station_channels_are_the_json_ones_of_all_after_the_mocap_ones() {
        let json: Vec<_> = ALL.iter().filter(|c| c.topic.starts_with("/station/")).collect();
        assert_eq!(json.len(), STATION.len());
        assert!(json.iter().zip(STATION).all(|(a, b)| a.topic == b.topic));
        assert!(STATION.iter().all(|c| c.message_encoding() == "json"));
    }

    #[test]
    fn a_protobuf_channel_is_not_added_without_its_descriptor() {
        let mut r = crate::Recorder::new(std::io::Cursor::new(Vec::new()), &Default::default()).unwrap();
        let scene = ChannelDef::protobuf("/scene", "foxglove.SceneUpdate");
        let e = r.add(&scene, &Default::default()).unwrap_err();
        assert!(e.to_string().contains("/scene"), "{e}");
        assert!(r.add(&ChannelDef::raw("/raw", "bytes"), &Default::default()).is_ok());
    }
}
