//! The recording's sink on the live view's context: every message the view logs, handed to
//! the station's recorder as it is logged, so the recording holds the view's channels in the
//! view's encoding without a second logging call.
//!
//! `foxglove::Sink` is public but hidden in the SDK's docs ("until Sink is public"): it is
//! the SDK's own extension point for writers, and the only way to share the logging calls
//! with a recorder that is not the SDK's MCAP writer (the station's recording also holds
//! the raw NatNet and CRTP channels, flushed every second). Pinned by the SDK's version in
//! Cargo.lock; a change of the trait fails the build, not a flight.

use foxglove::{FoxgloveError, Metadata, RawChannel, Sink, SinkId};

/// One message the view logged, as a recorder needs it.
#[derive(Clone, Debug)]
pub struct Published {
    /// Its topic.
    pub topic: String,
    /// Its message encoding (`protobuf`, `json`).
    pub encoding: String,
    /// Its schema: name, encoding, data.
    pub schema: Option<(String, String, Vec<u8>)>,
    /// The message.
    pub data: Vec<u8>,
}

pub(crate) struct RecordSink<F> {
    id: SinkId,
    record: F,
    skip: &'static [&'static str],
}

impl<F: Fn(Published) + Send + Sync> RecordSink<F> {
    pub(crate) fn new(record: F, skip: &'static [&'static str]) -> Self {
        RecordSink { id: SinkId::next(), record, skip }
    }
}

impl<F: Fn(Published) + Send + Sync> Sink for RecordSink<F> {
    fn id(&self) -> SinkId {
        self.id
    }

    fn log(&self, channel: &RawChannel, msg: &[u8], _metadata: &Metadata) -> Result<(), FoxgloveError> {
        if self.skip.contains(&channel.topic()) {
            return Ok(());
        }
        let schema = channel.schema().map(|s| (s.name.clone(), s.encoding.clone(), s.data.to_vec()));
        (self.record)(Published {
            topic: channel.topic().to_owned(),
            encoding: channel.message_encoding().to_owned(),
            schema,
            data: msg.to_vec(),
        });
        Ok(())
    }
}
