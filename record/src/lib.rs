//! The flight recording: the station's channels in the MCAP file of a flight, and reading them
//! back.
//!
//! This crate owns the MCAP recording format, both halves of it. A flight is one MCAP file.
//! [`FlightRecorder`] wraps the [`Recorder`], which writes the motion capture (the raw NatNet
//! datagrams, the record of truth, and the decoded poses; `rpf mocap record` uses it alone),
//! and adds what the station decided and sent: the setpoints, the raw CRTP packets per drone,
//! the planner's gains, the mission phases and the events, plus a metadata record with the
//! fleet file and the station's clock origin, so a replay rebuilds the same fleet and runs
//! it on the same clock. docs/recording.md lists every channel and key.
//!
//! Each channel is defined once, in [`channels`]: its topic, encoding and schema as a
//! [`ChannelDef`], beside its message's encoder and decoder; the writers, the reader and the
//! live view (rpf-live) all take them from there.
//!
//! [`FlightRecord::read`] reads the station's side back and [`read_mocap`] the mocap side of
//! the same file (re-decoded by rpf-mocap's passive session, the code the live client runs);
//! both refuse, before the mcap crate reads them, the records it would panic on
//! ([`find_unsafe_mcap_record`]). [`compare_setpoints`] pairs the recorded setpoints with those
//! a replay produced and reports the largest difference.
//!
//! A crate of its own rather than part of `rpf-station` because it does I/O (it writes and
//! reads files), and out of the binary because it defines a file format that the recorder,
//! `rpf replay` and tests share; like the station's cores it keeps no clock: every record takes its log time (since the UNIX epoch, the mocap channels'
//! clock) and its station time `t` as arguments.

#![forbid(unsafe_code)]

pub mod channels;
mod compare;
mod compare_events;
mod csv_export;
mod live;
mod mcap_guard;
mod mocap_reader;
mod mocap_writer;
mod pose_files;
mod read;
#[cfg(test)]
mod tests;

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

use rpf_mocap::PoseFrame;
use serde::Serialize;

use rpf_station::Action;

pub use channels::commands::RecordedCommand;
pub use channels::reports::RecordedReport;
pub use channels::{ChannelDef, Encoding};
pub use compare::{SetpointComparison, compare_setpoints};
pub use compare_events::{EventComparison, compare_events};
pub use csv_export::{CsvExport, CsvExportError, export_csv};
pub use live::{LiveRecordError, record_live};
pub use mcap_guard::{UnsafeMcapRecord, find_unsafe_mcap_record};
pub use mocap_reader::read_mocap;
pub use mocap_writer::{Recorder, WriteError};
pub use pose_files::{PoseFileError, is_mcap, read_poses};
pub use read::{FlightRecord, RecordedEvent, RecordedGains, RecordedPhase, RecordedSetpoint, RecordedTick};

/// The topic of [`channels::POSES`], for readers of the decoded frames.
pub const POSES_TOPIC: &str = channels::POSES.topic;
/// Name of the MCAP metadata record holding the keys below.
pub const METADATA_NAME: &str = "rpf.station";
/// Metadata key: the fleet file's text, byte for byte.
pub const FLEET_TEXT_KEY: &str = "fleet_text";
/// Metadata key: where the fleet file came from (its path as given), for messages.
pub const FLEET_ORIGIN_KEY: &str = "fleet_origin";
/// Metadata key: station time 0 in nanoseconds since the UNIX epoch (decimal integer).
pub const CLOCK_ORIGIN_KEY: &str = "clock_origin_ns";
/// Metadata key: how many station seconds passed per second of the recording machine's
/// clock (`rpf sim --speed`; 1 for a real flight), decimal.
pub const CLOCK_SPEED_KEY: &str = "clock_speed";
/// Metadata key: the flight's `--time-limit`, s, when it had one (a replay lands at it too).
pub const TIME_LIMIT_KEY: &str = "time_limit_s";

/// Why a flight recording could not be written or read. Every variant names the file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RecordError {
    /// Writing failed (disk full, file removed, …); `what` says which record.
    #[error("{}: {what}: {source}", path.display())]
    Write {
        /// The recording.
        path: PathBuf,
        /// What was being written ("setpoint", "CRTP packet for cf2", …).
        what: String,
        /// The [`Recorder`]'s error, with the MCAP or OS error inside.
        #[source]
        source: WriteError,
    },
    /// The file could not be read.
    #[error("{}: {source}", path.display())]
    Read {
        /// The recording.
        path: PathBuf,
        /// The operating system's reason.
        #[source]
        source: std::io::Error,
    },
    /// The file is not an MCAP file, or its records contradict each other.
    #[error("{}: {reason}", path.display())]
    Mcap {
        /// The recording.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// The mcap crate could not open the file for [`read_mocap`] (not an MCAP file, a bad
    /// header). The text is that of rpf-mocap's `MocapError::Mcap` when the reader lived there.
    #[error("MCAP open {}: {source}", path.display())]
    Open {
        /// The recording.
        path: PathBuf,
        /// The mcap crate's error.
        #[source]
        source: mcap::McapError,
    },
    /// The file holds a record the mcap crate would panic on ([`find_unsafe_mcap_record`]),
    /// found by [`read_mocap`] before the crate reads it.
    #[error("{}: byte {offset}: {reason}", path.display())]
    Malformed {
        /// The recording.
        path: PathBuf,
        /// Byte offset of the record in the file.
        offset: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// rpf-mocap could not set up the session that re-decodes the datagrams for
    /// [`read_mocap`] (not expected: a passive session without a version cannot fail).
    #[error("{source}")]
    Mocap {
        /// The recording.
        path: PathBuf,
        /// rpf-mocap's error.
        #[source]
        source: rpf_mocap::MocapError,
    },
    /// A message on a station topic is not the JSON its schema describes.
    #[error("{}: message {index} on {topic}: {source}", path.display())]
    Message {
        /// The recording.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// Index of the message among that topic's messages, from 0 in file order.
        index: usize,
        /// What serde_json found, with line and column inside the message.
        #[source]
        source: serde_json::Error,
    },
    /// A number in a station message is out of its range: a tick that is not a station
    /// time the replay could wait for (NaN, negative, beyond a day, or before the tick
    /// before it).
    #[error("{}: message {index} on {topic}: {field} = {value:?} is not {expected}", path.display())]
    Value {
        /// The recording.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// Index of the message among that topic's messages, from 0 in file order.
        index: usize,
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What it should be.
        expected: String,
    },
    /// A record could not be turned into JSON (not expected: the records are plain numbers
    /// and strings).
    #[error("{}: {what} as JSON: {source}", path.display())]
    Encode {
        /// The recording.
        path: PathBuf,
        /// What was being written.
        what: String,
        /// serde_json's reason.
        #[source]
        source: serde_json::Error,
    },
    /// A key of the `rpf.station` metadata record has a value that does not parse.
    #[error("{}: metadata {key} = {value:?} is not {expected}", path.display())]
    Metadata {
        /// The recording.
        path: PathBuf,
        /// The key.
        key: &'static str,
        /// Its value.
        value: String,
        /// What it should be.
        expected: &'static str,
    },
}

/// A flight being recorded: the mocap channels of [`Recorder`] and the station's own.
///
/// Chunks are closed every second of log time (see [`Self::set_flush_interval`]), so a crash
/// loses at most the last second; [`Self::finish`] writes the index.
pub struct FlightRecorder {
    path: PathBuf,
    recorder: Recorder<BufWriter<File>>,
    /// The channel ids of [`channels::STATION`], in its order.
    station: [u16; channels::STATION.len()],
    /// One channel per drone, created when its first packet is recorded.
    crtp: HashMap<String, u16>,
    /// The live view's channels (`/scene`, …), created when their first message is.
    published: HashMap<String, u16>,
}

impl FlightRecorder {
    /// Creates (or truncates) the recording at `path`. The fleet file's text and origin and
    /// the clock origin (station time 0, since the UNIX epoch) go into the `rpf.station`
    /// metadata record; `mocap_metadata` goes on the `/natnet/datagram` channel, as
    /// `rpf mocap record` writes it (`server`, `mode`, `up_axis_of_stream`).
    pub fn create(
        path: &Path,
        fleet_text: &str,
        fleet_origin: &str,
        clock_origin: Duration,
        clock_speed: f64,
        time_limit_s: Option<f64>,
        mocap_metadata: &BTreeMap<String, String>,
    ) -> Result<Self, RecordError> {
        let err = |what: &str| {
            let what = what.to_owned();
            move |source| RecordError::Write { path: path.to_owned(), what, source }
        };
        let mut recorder = Recorder::create(path, mocap_metadata).map_err(err("create"))?;
        // The decoded views at 30 Hz; the datagrams keep every frame (docs/recording.md, "Size").
        recorder.set_view_interval(Some(mocap_writer::FLIGHT_VIEW_INTERVAL));
        let mut metadata = BTreeMap::from([
            (FLEET_TEXT_KEY.to_owned(), fleet_text.to_owned()),
            (FLEET_ORIGIN_KEY.to_owned(), fleet_origin.to_owned()),
            (CLOCK_ORIGIN_KEY.to_owned(), clock_origin.as_nanos().to_string()),
            (CLOCK_SPEED_KEY.to_owned(), clock_speed.to_string()),
        ]);
        if let Some(limit) = time_limit_s {
            metadata.insert(TIME_LIMIT_KEY.to_owned(), limit.to_string());
        }
        recorder.write_metadata(METADATA_NAME, &metadata).map_err(err("metadata"))?;
        let mut station = [0; channels::STATION.len()];
        for (id, def) in station.iter_mut().zip(channels::STATION) {
            *id = recorder.add(def, &BTreeMap::new()).map_err(err(def.topic))?;
        }
        Ok(Self { path: path.to_owned(), recorder, station, crtp: HashMap::new(), published: HashMap::new() })
    }

    /// The id of `def`'s channel, one of [`channels::STATION`].
    fn channel(&self, def: &ChannelDef) -> u16 {
        let k = channels::STATION.iter().position(|c| c.topic == def.topic);
        debug_assert!(k.is_some(), "{} is not a station channel", def.topic);
        // Not a channel of the file: the write fails, naming what it was writing.
        k.map_or(u16::MAX, |k| self.station[k])
    }

    /// Records a drone's link report that the flight took at station time `t`, after
    /// `frames` mocap frames and `ticks` planner ticks (its place among them, for the replay).
    pub fn record_report(
        &mut self,
        log_time: Duration,
        at: (f64, u64, u64),
        drone: usize,
        name: &str,
        report: &rpf_station::LinkReport,
    ) -> Result<(), RecordError> {
        let (t, frames, ticks) = at;
        let json = channels::reports::ReportJson::new(t, frames, ticks, drone, name, report);
        self.write_json(&channels::REPORTS, log_time, "report", &json)
    }

    /// How much log time may sit in an open chunk (default 1 s): what a crash can lose.
    pub fn set_flush_interval(&mut self, interval: Duration) {
        self.recorder.set_flush_interval(interval);
    }

    fn error(&self, what: impl Into<String>) -> impl FnOnce(WriteError) -> RecordError {
        let (path, what) = (self.path.clone(), what.into());
        move |source| RecordError::Write { path, what, source }
    }

    fn write_json(
        &mut self,
        def: &ChannelDef,
        log_time: Duration,
        what: &str,
        value: &impl Serialize,
    ) -> Result<(), RecordError> {
        // A NaN is written as null, which the reader takes back as NaN.
        let json = serde_json::to_vec(value).map_err(|source| RecordError::Encode {
            path: self.path.clone(),
            what: what.to_owned(),
            source,
        })?;
        self.recorder.write(self.channel(def), log_time, &json).map_err(self.error(what))
    }

    /// Records a raw NatNet datagram received at `received` (see [`Recorder::record_datagram`]).
    pub fn record_datagram(&mut self, received: Duration, datagram: &[u8]) -> Result<(), RecordError> {
        self.recorder.record_datagram(received, datagram).map_err(self.error("NatNet datagram"))
    }

    /// Records a decoded frame on the pose and transform channels (see [`Recorder::record_frame`]).
    pub fn record_frame(&mut self, frame: &PoseFrame) -> Result<(), RecordError> {
        self.recorder.record_frame(frame).map_err(self.error(format!("frame {}", frame.frame_number)))
    }

    /// Records the setpoint of `action` for drone `drone` (`name`) at station time `t`: a
    /// [`Action::Fly`] or [`Action::Hold`] (with its reason). [`Action::Land`] and
    /// [`Action::Idle`] stream no setpoint and record nothing; the phases and events say why.
    pub fn record_setpoint(
        &mut self,
        log_time: Duration,
        t: f64,
        drone: usize,
        name: &str,
        action: &Action,
    ) -> Result<(), RecordError> {
        match channels::setpoints::encode(t, drone, name, action) {
            Some(out) => self.write_json(&channels::SETPOINTS, log_time, "setpoint", &out),
            None => Ok(()),
        }
    }

    /// Records one CRTP packet the station sent to drone `name`, header byte first, on
    /// `/crtp/<name>`.
    pub fn record_crtp(&mut self, log_time: Duration, name: &str, packet: &[u8]) -> Result<(), RecordError> {
        let channel = match self.crtp.get(name) {
            Some(&channel) => channel,
            None => {
                let topic = channels::crtp::topic(name);
                let metadata = BTreeMap::from([(channels::crtp::DRONE_KEY.to_owned(), name.to_owned())]);
                let channel = self
                    .recorder
                    .add_named(&channels::CRTP, &topic, &metadata)
                    .map_err(self.error(format!("channel {topic}")))?;
                self.crtp.insert(name.to_owned(), channel);
                channel
            }
        };
        self.recorder.write(channel, log_time, packet).map_err(self.error(format!("CRTP packet for {name}")))
    }

    /// Records one packed-pose broadcast sent on radio `radio` (`[[radio]]` order), on
    /// `/crtp/radio<N>`.
    pub fn record_broadcast(
        &mut self,
        log_time: Duration,
        radio: usize,
        packet: &[u8],
    ) -> Result<(), RecordError> {
        self.record_crtp(log_time, &channels::crtp::radio_name(radio), packet)
    }

    /// Records that a planner tick ran at station time `t`, after the flight had handled
    /// `frames` mocap frames (the order a replay must keep where the two share an instant).
    pub fn record_tick(&mut self, log_time: Duration, t: f64, frames: u64) -> Result<(), RecordError> {
        self.write_json(&channels::TICKS, log_time, "tick", &channels::ticks::Out { t, frames })
    }

    /// Records the gains (η, λ) the planner used for drone `drone` at station time `t`.
    pub fn record_gains(
        &mut self,
        log_time: Duration,
        t: f64,
        drone: usize,
        name: &str,
        eta: f64,
        lambda: f64,
    ) -> Result<(), RecordError> {
        let out = channels::gains::Out { t, drone, name, eta, lambda };
        self.write_json(&channels::GAINS, log_time, "gains", &out)
    }

    /// Records that drone `drone` entered `phase` (the station's label for it) at time `t`.
    pub fn record_phase(
        &mut self,
        log_time: Duration,
        t: f64,
        drone: usize,
        name: &str,
        phase: &str,
    ) -> Result<(), RecordError> {
        let out = channels::phases::Out { t, drone, name, phase };
        self.write_json(&channels::PHASES, log_time, "phase", &out)
    }

    /// Records an event of `kind` ("hold", "battery_low", "link_lost", …) at time `t`, about
    /// drone `drone` or (`None`) the whole station.
    pub fn record_event(
        &mut self,
        log_time: Duration,
        t: f64,
        kind: &str,
        drone: Option<&str>,
        text: &str,
    ) -> Result<(), RecordError> {
        let out = channels::events::Out { t, kind, drone, text };
        self.write_json(&channels::EVENTS, log_time, "event", &out)
    }

    /// Records an operator's command that the flight took at station time `t`, from
    /// `client`; `names` are the fleet's drone names, by index.
    pub fn record_command(
        &mut self,
        log_time: Duration,
        t: f64,
        command: &rpf_station::OperatorCommand,
        names: &[String],
        client: &str,
    ) -> Result<(), RecordError> {
        let json = channels::commands::CommandJson::new(t, command, names, client);
        self.write_json(&channels::COMMANDS, log_time, "command", &json)
    }

    /// Records a message of the live view on its own channel (`topic`, its encoding and
    /// schema `(name, encoding, data)`), made at its first message: a recording opened in
    /// Foxglove shows what the live view showed.
    pub fn record_published(
        &mut self,
        log_time: Duration,
        topic: &str,
        encoding: &str,
        schema: Option<(&str, &str, &[u8])>,
        data: &[u8],
    ) -> Result<(), RecordError> {
        let channel = match self.published.get(topic) {
            Some(&channel) => channel,
            None => {
                let channel = self
                    .recorder
                    .add_channel(topic, encoding, schema, &BTreeMap::new())
                    .map_err(self.error(format!("channel {topic}")))?;
                self.published.insert(topic.to_owned(), channel);
                channel
            }
        };
        self.recorder.write(channel, log_time, data).map_err(self.error(format!("message on {topic}")))
    }

    /// Closes the open chunk and hands it to the OS: everything so far survives a crash.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.recorder.flush().map_err(self.error("flush"))
    }

    /// Writes the summary and index: a complete file.
    pub fn finish(self) -> Result<(), RecordError> {
        let path = self.path;
        let mut file = self.recorder.finish().map_err(|source| RecordError::Write {
            path: path.clone(),
            what: "finish".into(),
            source,
        })?;
        file.flush().map_err(|source| RecordError::Write {
            path: path.clone(),
            what: "finish".into(),
            source: WriteError::File { path: path.clone(), source },
        })
    }
}
