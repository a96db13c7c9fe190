//! Writing the mocap channels of an MCAP recording: the raw NatNet datagrams with their
//! receive times, and the decoded poses, on channels documented in `docs/recording.md`.
//!
//! The raw datagrams are the record of truth: a replay re-decodes them with the same
//! [`Session`](rpf_mocap::Session) code as the live client ([`read_mocap`](crate::read_mocap)),
//! so a decoder fix applies to old recordings too. The decoded channels are for people and
//! tools (Foxglove, scripts). Other components add their own channels with
//! [`Recorder::add_channel`] and [`Recorder::write`]; [`FlightRecorder`](crate::FlightRecorder)
//! adds the station's.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

use rpf_mocap::PoseFrame;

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

/// Topic of the raw NatNet datagrams (message encoding `natnet`, no schema).
pub const DATAGRAM_TOPIC: &str = "/natnet/datagram";
/// Topic of the decoded poses (JSON, schema `rpf.mocap.PoseFrame`).
pub const POSES_TOPIC: &str = "/mocap/poses";
/// Topic of the poses as Foxglove transforms (JSON, schema `foxglove.FrameTransforms`).
pub const TRANSFORMS_TOPIC: &str = "/mocap/tf";
/// How often a flight recording keeps the decoded views of the frames (30 Hz: smooth in
/// Foxglove's 3D panel and plots); see [`Recorder::set_view_interval`].
pub const FLIGHT_VIEW_INTERVAL: Duration = Duration::from_nanos(1_000_000_000 / 30);
/// MCAP message encoding of [`DATAGRAM_TOPIC`]: one whole UDP payload per message.
pub const NATNET_ENCODING: &str = "natnet";
/// Parent frame of the transforms on [`TRANSFORMS_TOPIC`].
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

/// JSON schema of [`TRANSFORMS_TOPIC`], Foxglove's `FrameTransforms` in JSON: the live view
/// publishes its `/mocap/tf` with the same, so a recording and the live view draw alike.
pub const TRANSFORMS_SCHEMA: &str = r#"{"title":"foxglove.FrameTransforms","type":"object","properties":{
"transforms":{"type":"array","items":{"type":"object","properties":{
"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},
"parent_frame_id":{"type":"string"},"child_frame_id":{"type":"string"},
"translation":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}},
"rotation":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}}}}}}}"#;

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
        let mut writer = options.create(w).map_err(mcap_error("create"))?;
        let datagrams = writer
            .add_channel(0, DATAGRAM_TOPIC, NATNET_ENCODING, metadata)
            .map_err(mcap_error("add channel"))?;
        let pose_schema = writer
            .add_schema("rpf.mocap.PoseFrame", "jsonschema", POSE_SCHEMA.as_bytes())
            .map_err(mcap_error("add schema"))?;
        let poses = writer
            .add_channel(pose_schema, POSES_TOPIC, "json", &BTreeMap::new())
            .map_err(mcap_error("add channel"))?;
        let tf_schema = writer
            .add_schema("foxglove.FrameTransforms", "jsonschema", TRANSFORMS_SCHEMA.as_bytes())
            .map_err(mcap_error("add schema"))?;
        let transforms = writer
            .add_channel(tf_schema, TRANSFORMS_TOPIC, "json", &BTreeMap::new())
            .map_err(mcap_error("add channel"))?;
        Ok(Self {
            writer,
            datagrams,
            poses,
            transforms,
            sequence: 0,
            flush_interval: Duration::from_secs(1),
            last_flush: None,
            view_every: None,
            last_view: None,
            datagrams_recorded: 0,
        })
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

    /// Adds a channel of the station's own (setpoints, CRTP bytes, gains, events, …).
    /// `schema` is `(name, encoding, data)`, or `None` for schemaless channels.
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
        let json = frame.to_json().to_string();
        self.write(self.poses, frame.received, json.as_bytes())?;
        let tf = frame.transforms_json(WORLD_FRAME).to_string();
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
