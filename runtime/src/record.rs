//! The recorder: a thread that writes what the station hands it to an MCAP file through
//! `rpf_record::FlightRecorder`, so file I/O never stalls the station loop. The
//! station sends and moves on; the channel is unbounded because dropping a record would
//! lose data, and the writer keeps up with a fleet's few hundred messages per second.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use rpf_record::FlightRecorder;

use crate::RuntimeError;
use rpf_mocap::PoseFrame;
use rpf_station::summary::RecordedCounts;
use rpf_station::{Action, Phase};
use tokio::sync::mpsc;

/// One thing to record.
#[derive(Debug)]
pub enum Record {
    /// A raw NatNet datagram with its receive time (UNIX epoch).
    Datagram {
        /// When it arrived.
        received: Duration,
        /// Its bytes.
        bytes: Vec<u8>,
    },
    /// A decoded mocap frame.
    Frame(PoseFrame),
    /// A setpoint the tick decided for a drone.
    Setpoint {
        /// Station time, s.
        t: f64,
        /// The drone.
        drone: usize,
        /// A fly or hold action.
        action: Action,
    },
    /// A CRTP packet sent to a drone, as bytes (header first).
    Crtp {
        /// The drone.
        drone: usize,
        /// The packet.
        bytes: Vec<u8>,
    },
    /// A packed-pose broadcast sent on a radio, as bytes (recorded as drone `radio<N>`).
    Broadcast {
        /// The radio's index in `[[radio]]`.
        radio: usize,
        /// The packet.
        bytes: Vec<u8>,
    },
    /// The planner's gains for a drone this tick.
    Gains {
        /// Station time, s.
        t: f64,
        /// The drone.
        drone: usize,
        /// η.
        eta: f64,
        /// λ.
        lambda: f64,
    },
    /// A drone's mission moved on.
    Phase {
        /// Station time, s.
        t: f64,
        /// The drone.
        drone: usize,
        /// The new phase.
        phase: Phase,
    },
    /// Something the operator was told.
    Event {
        /// Station time, s.
        t: f64,
        /// A short kind: "safety", "fleet", "link", "operator".
        kind: &'static str,
        /// The drone concerned, if one.
        drone: Option<usize>,
        /// The message.
        text: String,
    },
    /// A planner tick ran at this station time (a replay ticks at the same instants).
    Tick {
        /// Station time, s.
        t: f64,
    },
    /// The flight took an operator's command (a replay gives it the same, at the same time).
    Command {
        /// Station time, s.
        t: f64,
        /// The command.
        command: rpf_station::OperatorCommand,
        /// Who sent it.
        client: String,
    },
    /// A message of the live view, on its own channel.
    Published(rpf_live::Published),
}

/// The station's end of the recorder; cheap to clone. Sending never blocks.
#[derive(Clone, Debug)]
pub struct RecordTx {
    tx: mpsc::UnboundedSender<(Duration, Record)>,
    clock: rpf_mocap::Clock,
    sent: Arc<Sent>,
}

/// What the station handed over, by kind, counted as it is queued.
#[derive(Debug, Default)]
struct Sent {
    ticks: AtomicU64,
    setpoints: AtomicU64,
    crtp: AtomicU64,
    datagrams: AtomicU64,
}

impl RecordTx {
    /// Queues `record`, stamped with the station's clock (the wall clock, or a dry run's,
    /// which its NatNet datagrams are stamped with too).
    pub fn send(&self, record: Record) {
        let counter = match &record {
            Record::Tick { .. } => Some(&self.sent.ticks),
            Record::Setpoint { .. } => Some(&self.sent.setpoints),
            Record::Crtp { .. } | Record::Broadcast { .. } => Some(&self.sent.crtp),
            Record::Datagram { .. } => Some(&self.sent.datagrams),
            _ => None,
        };
        // After the recorder failed its error is reported at the end; nothing to do here.
        if self.tx.send((self.clock.now(), record)).is_ok()
            && let Some(c) = counter
        {
            c.fetch_add(1, Ordering::Relaxed);
        }
    }
}

/// A running recorder: [`RecorderThread::finish`] waits for everything sent to be written.
pub struct RecorderThread {
    tx: RecordTx,
    thread: std::thread::JoinHandle<Result<PathBuf, RuntimeError>>,
}

impl RecorderThread {
    /// Starts writing `path` (its directory is created). The fleet file's text and name and
    /// the station clock's origin go into the file's metadata, so a replay can rebuild the
    /// same fleet and timeline.
    pub fn start(
        path: &Path,
        fleet_text: &str,
        fleet_origin: &str,
        names: Vec<String>,
        clock_origin: Duration,
        clock_speed: f64,
        clock: rpf_mocap::Clock,
    ) -> Result<Self, RuntimeError> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .map_err(|source| RuntimeError::CreateDir { path: dir.to_path_buf(), source })?;
        }
        let mut metadata = BTreeMap::new();
        metadata.insert("rpf_version".to_owned(), env!("CARGO_PKG_VERSION").to_owned());
        let mut recorder =
            FlightRecorder::create(path, fleet_text, fleet_origin, clock_origin, clock_speed, &metadata)?;
        let (tx, mut rx) = mpsc::unbounded_channel::<(Duration, Record)>();
        let path = path.to_owned();
        let thread = std::thread::Builder::new()
            .name("recorder".into())
            .spawn(move || {
                while let Some((log, record)) = rx.blocking_recv() {
                    write(&mut recorder, &names, log, record)?;
                }
                recorder.finish()?;
                Ok(path)
            })
            .map_err(RuntimeError::RecorderThread)?;
        Ok(Self { tx: RecordTx { tx, clock, sent: Arc::default() }, thread })
    }

    /// What the station has handed over so far, by kind.
    pub fn counts(&self) -> RecordedCounts {
        let s = &self.tx.sent;
        RecordedCounts {
            ticks: s.ticks.load(Ordering::Relaxed),
            setpoints: s.setpoints.load(Ordering::Relaxed),
            crtp_packets: s.crtp.load(Ordering::Relaxed),
            datagrams: s.datagrams.load(Ordering::Relaxed),
        }
    }

    /// A sender for the station and the drone tasks.
    pub fn sender(&self) -> RecordTx {
        self.tx.clone()
    }

    /// Closes the channel (every sender must be dropped) and waits for the file.
    pub fn finish(self) -> Result<PathBuf, RuntimeError> {
        drop(self.tx);
        self.thread.join().map_err(|_| RuntimeError::RecorderPanicked)?
    }
}

fn write(
    r: &mut FlightRecorder,
    names: &[String],
    log: Duration,
    record: Record,
) -> Result<(), rpf_record::RecordError> {
    let name = |i: usize| names.get(i).map_or("?", String::as_str);
    match record {
        Record::Datagram { received, bytes } => r.record_datagram(received, &bytes)?,
        Record::Frame(frame) => r.record_frame(&frame)?,
        Record::Setpoint { t, drone, action } => r.record_setpoint(log, t, drone, name(drone), &action)?,
        Record::Crtp { drone, bytes } => r.record_crtp(log, name(drone), &bytes)?,
        Record::Broadcast { radio, bytes } => r.record_crtp(log, &format!("radio{radio}"), &bytes)?,
        Record::Gains { t, drone, eta, lambda } => r.record_gains(log, t, drone, name(drone), eta, lambda)?,
        Record::Phase { t, drone, phase } => {
            r.record_phase(log, t, drone, name(drone), &phase.to_string())?
        }
        Record::Event { t, kind, drone, text } => r.record_event(log, t, kind, drone.map(name), &text)?,
        Record::Tick { t } => r.record_tick(log, t)?,
        Record::Command { t, command, client } => r.record_command(log, t, &command, names, &client)?,
        Record::Published(p) => {
            let schema = p.schema.as_ref().map(|(n, e, d)| (n.as_str(), e.as_str(), d.as_slice()));
            r.record_published(log, &p.topic, &p.encoding, schema, &p.data)?;
        }
    }
    Ok(())
}

/// A drone's own pose sample (`source = "onboard"`) as a one-body frame received at
/// `received`: the recording keeps it on the pose and transform channels, where Foxglove and
/// `rpf mocap` read positions. A non-finite sample is kept, marked untracked.
pub fn onboard_frame(
    frame_number: i32,
    received: Duration,
    (id, name): (i32, &std::sync::Arc<str>),
    pose: rpf_station::OnboardPose,
) -> PoseFrame {
    let (sin, cos) = (pose.yaw / 2.0).sin_cos();
    let valid = pose.position.iter().all(|v| v.is_finite()) && pose.yaw.is_finite();
    PoseFrame {
        frame_number,
        timestamp: received.as_secs_f64(),
        mid_exposure: None,
        server_latency: None,
        received,
        models_changed: false,
        bodies: vec![rpf_mocap::BodyPose {
            id,
            name: Some(std::sync::Arc::clone(name)),
            position: pose.position,
            orientation: [0.0, 0.0, sin, cos],
            valid,
            mean_marker_error: 0.0,
        }],
    }
}
