//! Reading the station's side of a flight recording back.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;
use std::time::Duration;

use mcap::records::Record;
use serde::Deserialize;

use super::{
    CLOCK_ORIGIN_KEY, CLOCK_SPEED_KEY, FLEET_ORIGIN_KEY, FLEET_TEXT_KEY, METADATA_NAME, RecordError,
};
use crate::channels::{self, ChannelDef};
use rpf_station::Action;
use rpf_station::duration::MAX_SECONDS;

/// A setpoint read from [`channels::SETPOINTS`], or produced by a replay for comparison.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordedSetpoint {
    /// Station time, s.
    pub t: f64,
    /// Index of the drone in the fleet file.
    pub drone: usize,
    /// The drone's name.
    pub name: String,
    /// A hold (the last setpoint again) rather than a planned step.
    pub hold: bool,
    /// m, Z-up world frame.
    pub position: [f64; 3],
    /// rad, counter-clockwise from +x.
    pub yaw: f64,
}

impl RecordedSetpoint {
    /// The setpoint `action` streams, as [`FlightRecorder::record_setpoint`](super::FlightRecorder::record_setpoint) records it, or
    /// `None` for actions that stream none: what a replay compares with the recording.
    pub fn from_action(t: f64, drone: usize, name: &str, action: &Action) -> Option<Self> {
        let hold = matches!(action, Action::Hold(..));
        action.setpoint().map(|s| Self {
            t,
            drone,
            name: name.to_owned(),
            hold,
            position: s.position.into(),
            yaw: s.yaw,
        })
    }
}

/// A planner tick read from [`channels::TICKS`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RecordedTick {
    /// Station time, s.
    pub t: f64,
    /// How many mocap frames the flight had handled before this tick; `None` in recordings
    /// made before rpf recorded it. In simulated time a frame and a tick often fall on the
    /// same instant, and only this says which came first.
    pub frames_before: Option<u64>,
}

/// A phase change read from [`channels::PHASES`].
#[derive(Clone, Debug, PartialEq)]
pub struct RecordedPhase {
    /// Station time, s.
    pub t: f64,
    /// Index of the drone in the fleet file.
    pub drone: usize,
    /// The drone's name.
    pub name: String,
    /// The phase's label.
    pub phase: String,
}

/// Gains read from [`channels::GAINS`].
#[derive(Clone, Debug, PartialEq)]
pub struct RecordedGains {
    /// Station time, s.
    pub t: f64,
    /// Index of the drone in the fleet file.
    pub drone: usize,
    /// The drone's name.
    pub name: String,
    /// Repulsive gain η.
    pub eta: f64,
    /// Attractive gain λ.
    pub lambda: f64,
}

/// An event read from [`channels::EVENTS`].
#[derive(Clone, Debug, PartialEq)]
pub struct RecordedEvent {
    /// Station time, s.
    pub t: f64,
    /// What kind of event.
    pub kind: String,
    /// The drone's name, `None` for the whole station.
    pub drone: Option<String>,
    /// What happened, for people.
    pub text: String,
}

/// The station's side of a flight recording: metadata and the `/station/*` and `/crtp/*`
/// channels, in file order. A recording of motion capture only (`rpf mocap record`) gives
/// `None`s and empty lists.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FlightRecord {
    /// The fleet file's text, to rebuild the fleet.
    pub fleet_text: Option<String>,
    /// Where the fleet file came from.
    pub fleet_origin: Option<String>,
    /// Station time 0, since the UNIX epoch.
    pub clock_origin: Option<Duration>,
    /// Station seconds per second of the recording machine's clock (`rpf sim --speed`).
    pub clock_speed: Option<f64>,
    /// The flight's `--time-limit`, s, if it had one.
    pub time_limit_s: Option<f64>,
    /// The setpoints streamed.
    pub setpoints: Vec<RecordedSetpoint>,
    /// The planner's gains.
    pub gains: Vec<RecordedGains>,
    /// The station times of the planner ticks, in order.
    pub ticks: Vec<RecordedTick>,
    /// The phase changes.
    pub phases: Vec<RecordedPhase>,
    /// The events.
    pub events: Vec<RecordedEvent>,
    /// The operator's accepted commands, in order.
    pub commands: Vec<crate::RecordedCommand>,
    /// The drones' link reports the flight took, in the order it took them (none in
    /// recordings made before rpf recorded them: a replay then skips the pre-flight gates).
    pub reports: Vec<crate::RecordedReport>,
    /// CRTP packets sent, per drone name.
    pub crtp_packets: BTreeMap<String, usize>,
    /// Where and why reading stopped early, for a file cut off mid-write (a crash, a kill, a
    /// full disk): everything before its last complete chunk was read.
    pub truncated: Option<String>,
}

/// The slowest and fastest station clock a recording may declare (`clock_speed`): `rpf sim
/// --speed` records 0.01 to 20; beyond these bounds a receive time times the speed is no
/// station time the replay could wait for.
const MIN_CLOCK_SPEED: f64 = 1e-3;
const MAX_CLOCK_SPEED: f64 = 1e3;

/// What a channel of the file holds, for the reader.
enum Content {
    Setpoints,
    Gains,
    Ticks,
    Phases,
    Events,
    Commands,
    Reports,
    Crtp(String),
    Other,
}

impl Content {
    /// What the channel on `topic` (with its channel `metadata`) holds.
    fn of(topic: &str, metadata: &BTreeMap<String, String>) -> Self {
        let is = |def: &ChannelDef| def.holds(topic);
        if is(&channels::SETPOINTS) {
            Content::Setpoints
        } else if is(&channels::GAINS) {
            Content::Gains
        } else if is(&channels::TICKS) {
            Content::Ticks
        } else if is(&channels::PHASES) {
            Content::Phases
        } else if is(&channels::EVENTS) {
            Content::Events
        } else if is(&channels::COMMANDS) {
            Content::Commands
        } else if is(&channels::REPORTS) {
            Content::Reports
        } else if let Some(name) = topic.strip_prefix(channels::CRTP.topic).filter(|_| is(&channels::CRTP)) {
            Content::Crtp(metadata.get(channels::crtp::DRONE_KEY).map_or(name, |d| d).to_owned())
        } else {
            Content::Other
        }
    }
}

struct Channel {
    topic: String,
    content: Content,
    /// Messages seen so far: the next message's index.
    messages: usize,
}

impl FlightRecord {
    /// Reads the station's channels and metadata of the recording at `path`, skipping the
    /// mocap ones. A file cut off mid-write reads up to its last complete chunk and says so
    /// in [`Self::truncated`]; a message that is not the JSON of its topic is an error.
    pub fn read(path: &Path) -> Result<Self, RecordError> {
        let bytes = rpf_files::read(path, u64::MAX, "a recording")
            .map_err(|source| RecordError::Read { path: path.to_owned(), source })?;
        Self::from_bytes(&bytes, path)
    }

    pub(super) fn from_bytes(bytes: &[u8], path: &Path) -> Result<Self, RecordError> {
        let mcap_error = |reason: String| RecordError::Mcap { path: path.to_owned(), reason };
        // The reader reports a bad magic like a cut: tell "not a recording" from "cut short".
        if !bytes.starts_with(mcap::MAGIC) {
            return Err(mcap_error("not an MCAP file (no MCAP magic at the start)".to_owned()));
        }
        // mcap 0.26 panics on some malformed records: refuse those before it reads them.
        if let Some(bad) = super::find_unsafe_mcap_record(bytes) {
            return Err(mcap_error(bad.to_string()));
        }
        let records =
            mcap::read::ChunkFlattener::new_with_options(bytes, mcap::read::Options::IgnoreEndMagic.into())
                .map_err(|e| mcap_error(format!("not an MCAP file: {e}")))?;
        let mut record = FlightRecord::default();
        let mut channels: HashMap<u16, Channel> = HashMap::new();
        let mut data_end = false;
        for r in records {
            let r = match r {
                Ok(r) => r,
                Err(e) => {
                    record.truncated = Some(format!("{}: {e}", path.display()));
                    break;
                }
            };
            match r {
                Record::Metadata(m) if m.name == METADATA_NAME => record.metadata(&m.metadata, path)?,
                Record::Channel(c) => {
                    let content = Content::of(&c.topic, &c.metadata);
                    channels.insert(c.id, Channel { topic: c.topic, content, messages: 0 });
                }
                Record::Message { header, data } => {
                    let Some(channel) = channels.get_mut(&header.channel_id) else {
                        return Err(mcap_error(format!(
                            "message {} on channel {}, which no channel record defines",
                            header.sequence, header.channel_id
                        )));
                    };
                    record.message(channel, &data, path)?;
                    channel.messages += 1;
                }
                // The summary after it repeats the channels; the messages are all read.
                Record::DataEnd(_) => {
                    data_end = true;
                    break;
                }
                _ => {}
            }
        }
        if !data_end && record.truncated.is_none() {
            record.truncated = Some(format!("{}: ends before its data end record", path.display()));
        }
        Ok(record)
    }

    fn metadata(&mut self, m: &BTreeMap<String, String>, path: &Path) -> Result<(), RecordError> {
        self.fleet_text = m.get(FLEET_TEXT_KEY).cloned();
        self.fleet_origin = m.get(FLEET_ORIGIN_KEY).cloned();
        if let Some(value) = m.get(CLOCK_ORIGIN_KEY) {
            let ns = value.parse::<u64>().map_err(|_| RecordError::Metadata {
                path: path.to_owned(),
                key: CLOCK_ORIGIN_KEY,
                value: value.clone(),
                expected: "a whole number of nanoseconds",
            })?;
            self.clock_origin = Some(Duration::from_nanos(ns));
        }
        if let Some(value) = m.get(CLOCK_SPEED_KEY) {
            // Station time is receive time times this: keep it a speed a dry run can have.
            let speed = value.parse::<f64>().ok().filter(|s| (MIN_CLOCK_SPEED..=MAX_CLOCK_SPEED).contains(s));
            let speed = speed.ok_or_else(|| RecordError::Metadata {
                path: path.to_owned(),
                key: CLOCK_SPEED_KEY,
                value: value.clone(),
                expected: "a speed from 0.001 to 1000",
            })?;
            self.clock_speed = Some(speed);
        }
        if let Some(value) = m.get(crate::TIME_LIMIT_KEY) {
            let limit = value.parse::<f64>().ok().filter(|s| *s > 0.0 && *s <= MAX_SECONDS);
            let limit = limit.ok_or_else(|| RecordError::Metadata {
                path: path.to_owned(),
                key: crate::TIME_LIMIT_KEY,
                value: value.clone(),
                expected: "seconds, above 0 and at most a day",
            })?;
            self.time_limit_s = Some(limit);
        }
        Ok(())
    }

    fn message(&mut self, channel: &Channel, data: &[u8], path: &Path) -> Result<(), RecordError> {
        fn parse<'a, T: Deserialize<'a>>(
            data: &'a [u8],
            channel: &Channel,
            path: &Path,
        ) -> Result<T, RecordError> {
            serde_json::from_slice(data).map_err(|source| RecordError::Message {
                path: path.to_owned(),
                topic: channel.topic.clone(),
                index: channel.messages,
                source,
            })
        }
        match &channel.content {
            Content::Setpoints => {
                let s: channels::setpoints::In = parse(data, channel, path)?;
                self.setpoints.push(s.decode());
            }
            Content::Gains => {
                let g: channels::gains::In = parse(data, channel, path)?;
                self.gains.push(g.decode());
            }
            Content::Ticks => {
                let channels::ticks::In { t, frames } = parse(data, channel, path)?;
                // A replay waits for each tick: it must be a station time, in order.
                let after = self.ticks.last().map_or(0.0, |k| k.t);
                if !(after..=MAX_SECONDS).contains(&t) {
                    return Err(RecordError::Value {
                        path: path.to_owned(),
                        topic: channel.topic.clone(),
                        index: channel.messages,
                        field: "t",
                        value: t,
                        expected: format!(
                            "a station time from {after} (the tick before) to {MAX_SECONDS} s (a day)"
                        ),
                    });
                }
                self.ticks.push(RecordedTick { t, frames_before: frames });
            }
            Content::Phases => {
                let p: channels::phases::In = parse(data, channel, path)?;
                self.phases.push(p.decode());
            }
            Content::Events => {
                let e: channels::events::In = parse(data, channel, path)?;
                self.events.push(e.decode());
            }
            Content::Commands => {
                let c: channels::commands::CommandJson = parse(data, channel, path)?;
                let after = self.commands.last().map_or(0.0, |c| c.t);
                let command = c.command(after).map_err(|(field, value, expected)| RecordError::Value {
                    path: path.to_owned(),
                    topic: channel.topic.clone(),
                    index: channel.messages,
                    field,
                    value,
                    expected,
                })?;
                self.commands.push(command);
            }
            Content::Reports => {
                let r: channels::reports::ReportJson = parse(data, channel, path)?;
                // The drone's index is checked against the fleet by the replay.
                let report = r.report(usize::MAX).map_err(|field| RecordError::Value {
                    path: path.to_owned(),
                    topic: channel.topic.clone(),
                    index: channel.messages,
                    field,
                    value: f64::NAN,
                    expected: "a value of its kind in range (docs/recording.md)".to_owned(),
                })?;
                self.reports.push(report);
            }
            Content::Crtp(name) => *self.crtp_packets.entry(name.clone()).or_default() += 1,
            Content::Other => {}
        }
        Ok(())
    }
}
