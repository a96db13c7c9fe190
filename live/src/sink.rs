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
use rpf_record::ChannelDef;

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
    /// The channels recorded: the view's own ([`crate::channels::OWN`]).
    own: &'static [&'static ChannelDef],
    /// Topics recorded at most once per so many nanoseconds of log time (`/scene`: each
    /// update is whole, so a thinned recording still draws the whole scene at every one).
    thin: &'static [(&'static str, u64)],
    /// Each thinned topic's last recorded log time.
    last: std::sync::Mutex<Vec<Option<u64>>>,
}

impl<F: Fn(Published) + Send + Sync> RecordSink<F> {
    pub(crate) fn new(
        record: F,
        own: &'static [&'static ChannelDef],
        thin: &'static [(&'static str, u64)],
    ) -> Self {
        let last = std::sync::Mutex::new(vec![None; thin.len()]);
        RecordSink { id: SinkId::next(), record, own, thin, last }
    }

    /// Whether a message on `topic` logged at `log_time` (ns) is recorded.
    fn due(&self, topic: &str, log_time: u64) -> bool {
        let Some(k) = self.thin.iter().position(|(t, _)| *t == topic) else { return true };
        let Ok(mut last) = self.last.lock() else { return true };
        let every = self.thin[k].1;
        // A clock that steps back (a replay's timeline restarting) records again at once.
        let due = last[k].is_none_or(|l| log_time < l || log_time - l >= every);
        if due {
            last[k] = Some(log_time);
        }
        due
    }
}

impl<F: Fn(Published) + Send + Sync> Sink for RecordSink<F> {
    fn id(&self) -> SinkId {
        self.id
    }

    fn log(&self, channel: &RawChannel, msg: &[u8], metadata: &Metadata) -> Result<(), FoxgloveError> {
        let own = self.own.iter().any(|c| c.holds(channel.topic()));
        if !own || !self.due(channel.topic(), metadata.log_time) {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_thinned_topic_is_recorded_once_per_period_and_others_always() {
        let sink = RecordSink::new(|_| {}, &crate::channels::OWN, &[("/scene", 500)]);
        let kept: Vec<u64> = (0..20).map(|k| k * 100).filter(|&t| sink.due("/scene", t)).collect();
        assert_eq!(kept, [0, 500, 1000, 1500]);
        assert!((0..5).all(|t| sink.due("/station/drones", t)));
        // A timeline that starts again records at once.
        assert!(sink.due("/scene", 10));
    }
}
