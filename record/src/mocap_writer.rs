//! Writing the mocap channels of an MCAP recording: the raw NatNet datagrams with their
//! receive times, and the decoded poses, on channels documented in `docs/recording.md`.
//!
//! The raw datagrams are the record of truth: a replay re-decodes them with the same
//! [`NatNetSession`](rpf_mocap::NatNetSession) code as the live client ([`read_mocap`](crate::read_mocap)),
//! so a decoder fix applies to old recordings too. The decoded channels are for people and
//! tools (Foxglove, scripts). The channels and their encoders are defined in
//! [`channels::mocap`](crate::channels::mocap). Other components add their own channels with
//! [`Recorder::add`] (a [`ChannelDef`]) or [`Recorder::add_channel`] and write with
//! [`Recorder::write`]; [`FlightRecorder`](crate::FlightRecorder) adds the station's.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

use rpf_mocap::PoseFrame;

use crate::channels::{self, ChannelDef, Encoding};

/// Why the [`Recorder`] could not write (the texts rpf-mocap's `Error::File` and
/// `Error::Mcap` had when the recorder lived there).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WriteError {
    /// The file could not be created or written.
    #[error("{path}: {source}")]
    File {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A protobuf channel was added from its [`ChannelDef`] alone: its descriptor is the
    /// Foxglove SDK's, so it is added as the live view hands it ([`Recorder::add_channel`]).
    #[error("MCAP add channel {topic}: a protobuf channel needs the SDK's descriptor")]
    NoDescriptor {
        /// The channel's topic.
        topic: String,
    },
    /// The mcap crate could not write a record.
    #[error("MCAP {what}: {source}")]
    Mcap {
        /// What was being done ("write on channel 3", "add schema rpf.station.Tick", …).
        what: String,
        /// The mcap crate's error.
        #[source]
        source: mcap::McapError,
    },
}

/// How often a flight recording keeps the decoded views of the frames (30 Hz: smooth in
/// Foxglove's 3D panel and plots); see [`Recorder::set_view_interval`].
pub const FLIGHT_VIEW_INTERVAL: Duration = Duration::from_nanos(1_000_000_000 / 30);

/// An MCAP recording being written. Chunks are closed (and flushed to the OS) every
/// `flush_interval` of log time, so a crash or kill loses at most that much.
pub struct Recorder<W: Write + Seek> {
    writer: mcap::Writer<W>,
    datagrams: u16,
    poses: u16,
    transforms: u16,
    sequence: u32,
    flush_interval: Duration,
    last_flush: Option<Duration>,
    /// With raw datagrams recorded, the decoded views are kept at most once per this
    /// interval of receive time (see [`Self::set_view_interval`]); `None`: every frame.
    view_every: Option<Duration>,
    last_view: Option<Duration>,
    datagrams_recorded: u64,
}

fn mcap_error(what: impl Into<String>) -> impl FnOnce(mcap::McapError) -> WriteError {
    move |source| WriteError::Mcap { what: what.into(), source }
}

impl Recorder<BufWriter<File>> {
    /// Creates (or truncates) the file at `path`. `metadata` goes on the datagram channel
    /// (server address, mode, …: whatever helps a reader of the file later).
    pub fn create(path: &Path, metadata: &BTreeMap<String, String>) -> Result<Self, WriteError> {
        let file =
            File::create(path).map_err(|source| WriteError::File { path: path.to_path_buf(), source })?;
        Self::new(BufWriter::new(file), metadata)
    }
}

impl<W: Write + Seek> Recorder<W> {
    /// Starts a recording on `w` with the three mocap channels.
    pub fn new(w: W, metadata: &BTreeMap<String, String>) -> Result<Self, WriteError> {
        // zstd chunks: a flight's JSON, protobuf and datagrams shrink about tenfold (a
        // six-drone minute from ~30 MB to ~3, docs/recording.md "Size"), and every MCAP
        // reader (Foxglove, the mcap CLI and libraries) reads zstd. The library field stays
        // "rpf-mocap", where this writer began.
        let options = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            // Compressed on the recorder's own thread: no pool of threads competing with the
            // station for the machine's cores.
            .compression_threads(0)
            .profile("")
            .library("rpf-mocap");
        let writer = options.create(w).map_err(mcap_error("create"))?;
        let mut recorder = Self {
            writer,
            datagrams: 0,
            poses: 0,
            transforms: 0,
            sequence: 0,
            flush_interval: Duration::from_secs(1),
            last_flush: None,
            view_every: None,
            last_view: None,
            datagrams_recorded: 0,
        };
        recorder.datagrams = recorder.add(&channels::DATAGRAMS, metadata)?;
        recorder.poses = recorder.add(&channels::POSES, &BTreeMap::new())?;
        recorder.transforms = recorder.add(&channels::TRANSFORMS, &BTreeMap::new())?;
        Ok(recorder)
    }

    /// Adds the channel `def` (not one [per name](ChannelDef::per_name)) with `metadata`.
    pub fn add(&mut self, def: &ChannelDef, metadata: &BTreeMap<String, String>) -> Result<u16, WriteError> {
        self.add_named(def, def.topic, metadata)
    }

    /// Adds the channel `def` on `topic` (its own, or one of a [per-name](ChannelDef::per_name)
    /// channel's), with `metadata`. A protobuf channel is refused: its descriptor is the
    /// Foxglove SDK's, and the live view's channels come with theirs ([`Self::add_channel`]).
    pub(crate) fn add_named(
        &mut self,
        def: &ChannelDef,
        topic: &str,
        metadata: &BTreeMap<String, String>,
    ) -> Result<u16, WriteError> {
        let schema = match def.encoding {
            Encoding::Json { name, schema } => Some((name, "jsonschema", schema.as_bytes())),
            Encoding::Raw(_) => None,
            Encoding::Protobuf { .. } => return Err(WriteError::NoDescriptor { topic: topic.to_owned() }),
        };
        self.add_channel(topic, def.message_encoding(), schema, metadata)
    }

    /// Keeps the decoded views of the frames (`/mocap/poses`, `/mocap/tf`) at most once per
    /// `interval` of receive time, once raw datagrams are recorded: those hold every frame
    /// (replay and `rpf export` decode them again), and the views, for Foxglove, were two
    /// thirds of a flight's recording at Motive's full rate (docs/recording.md, "Size"). A
    /// recording without datagrams (drones positioned on board) keeps every frame.
    pub fn set_view_interval(&mut self, interval: Option<Duration>) {
        self.view_every = interval;
    }

    /// How much log time may sit in an open chunk (default 1 s).
    pub fn set_flush_interval(&mut self, interval: Duration) {
        self.flush_interval = interval;
    }

    /// Adds a channel given as its parts, for one defined elsewhere (the live view's, whose
    /// protobuf descriptors come from the Foxglove SDK): prefer [`Self::add`] for the
    /// channels of [`channels::ALL`]. `schema` is `(name, encoding, data)`, or `None`.
    pub fn add_channel(
        &mut self,
        topic: &str,
        message_encoding: &str,
        schema: Option<(&str, &str, &[u8])>,
        metadata: &BTreeMap<String, String>,
    ) -> Result<u16, WriteError> {
        let schema_id = match schema {
            Some((name, encoding, data)) => self
                .writer
                .add_schema(name, encoding, data)
                .map_err(mcap_error(format!("add schema {name}")))?,
            None => 0,
        };
        self.writer
            .add_channel(schema_id, topic, message_encoding, metadata)
            .map_err(mcap_error(format!("add channel {topic}")))
    }

    /// Writes one message on `channel`, logged at `log_time` (since the UNIX epoch).
    pub fn write(&mut self, channel: u16, log_time: Duration, data: &[u8]) -> Result<(), WriteError> {
        let t = u64::try_from(log_time.as_nanos()).unwrap_or(u64::MAX);
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: self.sequence,
            log_time: t,
            publish_time: t,
        };
        self.sequence = self.sequence.wrapping_add(1);
        self.writer
            .write_to_known_channel(&header, data)
            .map_err(mcap_error(format!("write on channel {channel}")))?;
        let last = *self.last_flush.get_or_insert(log_time);
        if log_time.saturating_sub(last) >= self.flush_interval {
            self.flush()?;
            self.last_flush = Some(log_time);
        }
        Ok(())
    }

    /// Writes an MCAP metadata record `name`: facts about the whole file (the station stores
    /// its fleet file and clock origin so a replay can rebuild the flight). Metadata records
    /// sit between chunks, not in one, so one written at the start survives a crash that cuts
    /// the file later, and `mcap list metadata` and Foxglove show it without reading messages.
    pub fn write_metadata(
        &mut self,
        name: &str,
        metadata: &BTreeMap<String, String>,
    ) -> Result<(), WriteError> {
        let record = mcap::records::Metadata { name: name.to_owned(), metadata: metadata.clone() };
        self.writer.write_metadata(&record).map_err(mcap_error(format!("write metadata {name}")))
    }

    /// Records a raw NatNet datagram received at `received`.
    pub fn record_datagram(&mut self, received: Duration, datagram: &[u8]) -> Result<(), WriteError> {
        self.datagrams_recorded += 1;
        self.write(self.datagrams, received, datagram)
    }

    /// Records a decoded frame on the pose and transform channels (thinned as
    /// [`Self::set_view_interval`] says).
    pub fn record_frame(&mut self, frame: &PoseFrame) -> Result<(), WriteError> {
        if let Some(every) = self.view_every.filter(|_| self.datagrams_recorded > 0) {
            let t = frame.received;
            // A receive clock that steps back (another timeline) keeps the frame at once.
            if self.last_view.is_some_and(|last| t >= last && t - last < every) {
                return Ok(());
            }
            self.last_view = Some(t);
        }
        let json = channels::mocap::pose_json(frame);
        self.write(self.poses, frame.received, json.as_bytes())?;
        let tf = channels::mocap::transforms_json(frame);
        self.write(self.transforms, frame.received, tf.as_bytes())
    }

    /// Closes the open chunk and flushes it to the OS: everything written so far survives a
    /// crash from here on.
    pub fn flush(&mut self) -> Result<(), WriteError> {
        self.writer.flush().map_err(mcap_error("flush"))
    }

    /// Writes the summary and footer (a complete, indexed file) and returns the writer.
    pub fn finish(mut self) -> Result<W, WriteError> {
        self.writer.finish().map_err(mcap_error("finish"))?;
        Ok(self.writer.into_inner())
    }
}
