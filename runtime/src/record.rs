//! The recorder: a thread that writes what the station hands it to an MCAP file through
//! `rpf_record::FlightRecorder`, so file I/O never stalls the station loop. The station
//! hands records over a bounded queue ([`RECORD_QUEUE`] records, seconds of a large fleet's
//! traffic) and moves on: a disk that does not keep up loses records, counted and told
//! once, rather than the loop waiting or the queue growing without bound. A write that
//! fails (a full disk, a removed drive) is told at once, in the terminal and the live view's
//! log; the flight goes on unrecorded, and its summary is still printed and written, with
//! the recording's error (docs/recording.md, "When the disk fails").
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

use rpf_record::FlightRecorder;

use crate::RuntimeError;
use rpf_mocap::PoseFrame;
use rpf_station::summary::RecordedCounts;
use rpf_station::{Action, Phase};
use tokio::sync::mpsc;

/// One thing to record.
#[derive(Debug)]
pub enum RecordItem {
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
    /// The flight took a drone's link report (a replay gives it the same, in the same place).
    Report {
        /// Station time, s.
        t: f64,
        /// Mocap frames the flight had handled before it.
        frames: u64,
        /// Planner ticks the flight had run before it.
        ticks: u64,
        /// The drone, by index.
        drone: usize,
        /// The report.
        report: rpf_station::LinkReport,
    },
    /// A planner tick ran at this station time (a replay ticks at the same instants).
    Tick {
        /// Station time, s.
        t: f64,
        /// Mocap frames the flight had handled before it.
        frames: u64,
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

/// Records the queue to the recorder thread holds; more are dropped and counted.
pub const RECORD_QUEUE: usize = 32 * 1024;

/// The station's clock as the recording keeps it: its origin (UNIX epoch), its speed
/// (station seconds per second of it) and the clock that stamps the records.
#[derive(Clone, Debug)]
pub struct StationClock {
    /// Station time 0, on `clock`.
    pub origin: Duration,
    /// Station seconds per second of `clock`.
    pub speed: f64,
    /// The clock.
    pub clock: rpf_mocap::Clock,
}

/// What the station's end does when the recorder's queue is full.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WhenFull {
    /// Drop the record and count it: on real time, the loop never waits for a disk.
    Drop,
    /// Wait until the recorder took one: on a dry run's simulated time, where waiting
    /// costs the flight no time (nothing moves meanwhile) and a recording loses nothing.
    Wait,
}

/// How long a waiting sender sleeps before it tries a full queue again.
const FULL_RETRY: Duration = Duration::from_micros(200);

/// The station's end of the recorder; cheap to clone. Sending never blocks, except on a
/// dry run's simulated time ([`WhenFull::Wait`]).
#[derive(Clone, Debug)]
pub struct RecordTx {
    tx: mpsc::Sender<(Duration, RecordItem)>,
    clock: rpf_mocap::Clock,
    sent: Arc<Sent>,
    when_full: WhenFull,
}

/// What the station handed over, by kind, counted as it is queued; what was dropped; and
/// the warnings for the operator, which the station loop takes ([`RecorderThread::warnings`]).
#[derive(Debug)]
struct Sent {
    ticks: AtomicU64,
    setpoints: AtomicU64,
    crtp: AtomicU64,
    datagrams: AtomicU64,
    dropped: AtomicU64,
    told_full: AtomicBool,
    warnings: std::sync::mpsc::Sender<String>,
}

impl RecordTx {
    /// Queues `record`, stamped with the station's clock (the wall clock, or a dry run's,
    /// which its NatNet datagrams are stamped with too).
    pub fn send(&self, record: RecordItem) {
        let counter = match &record {
            RecordItem::Tick { .. } => Some(&self.sent.ticks),
            RecordItem::Setpoint { .. } => Some(&self.sent.setpoints),
            RecordItem::Crtp { .. } | RecordItem::Broadcast { .. } => Some(&self.sent.crtp),
            RecordItem::Datagram { .. } => Some(&self.sent.datagrams),
            _ => None,
        };
        let mut queued = self.tx.try_send((self.clock.now(), record));
        while self.when_full == WhenFull::Wait
            && let Err(mpsc::error::TrySendError::Full(record)) = queued
        {
            std::thread::sleep(FULL_RETRY);
            queued = self.tx.try_send(record);
        }
        match queued {
            Ok(()) => {
                if let Some(c) = counter {
                    c.fetch_add(1, Ordering::Relaxed);
                }
            }
            Err(mpsc::error::TrySendError::Full(_)) => {
                self.sent.dropped.fetch_add(1, Ordering::Relaxed);
                if !self.sent.told_full.swap(true, Ordering::Relaxed) {
                    let _ = self.sent.warnings.send(format!(
                        "recording: the disk is not keeping up ({RECORD_QUEUE} records waiting): dropping records, \
                         counted in the summary; the flight goes on"
                    ));
                }
            }
            // The recorder stopped (its error was told); nothing to do here.
            Err(mpsc::error::TrySendError::Closed(_)) => {}
        }
    }
}

/// Where the recorder thread writes: the flight's MCAP file, or a test's failing one.
pub trait Sink: Send + 'static {
    /// Writes one record (`names` are the drones', in fleet order).
    fn write(
        &mut self,
        names: &[String],
        log: Duration,
        record: RecordItem,
    ) -> Result<(), rpf_record::RecordError>;
    /// Completes the file.
    fn finish(self: Box<Self>) -> Result<(), rpf_record::RecordError>;
}

impl Sink for FlightRecorder {
    fn write(
        &mut self,
        names: &[String],
        log: Duration,
        record: RecordItem,
    ) -> Result<(), rpf_record::RecordError> {
        write(self, names, log, record)
    }

    fn finish(self: Box<Self>) -> Result<(), rpf_record::RecordError> {
        FlightRecorder::finish(*self)
    }
}

/// A running recorder: [`RecorderThread::finish`] waits for everything sent to be written.
pub struct RecorderThread {
    tx: RecordTx,
    warnings: std::sync::mpsc::Receiver<String>,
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
        clock: &StationClock,
        time_limit_s: Option<f64>,
        when_full: WhenFull,
    ) -> Result<Self, RuntimeError> {
        let StationClock { origin: clock_origin, speed: clock_speed, clock } = clock.clone();
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .map_err(|source| RuntimeError::CreateDir { path: dir.to_path_buf(), source })?;
        }
        let mut metadata = BTreeMap::new();
        metadata.insert("rpf_version".to_owned(), env!("CARGO_PKG_VERSION").to_owned());
        let recorder = FlightRecorder::create(
            path,
            fleet_text,
            fleet_origin,
            clock_origin,
            clock_speed,
            time_limit_s,
            &metadata,
        )?;
        Self::on(Box::new(recorder), path, names, clock, when_full)
    }

    /// Starts the thread writing to `sink`, the recording at `path`.
    pub fn on(
        mut sink: Box<dyn Sink>,
        path: &Path,
        names: Vec<String>,
        clock: rpf_mocap::Clock,
        when_full: WhenFull,
    ) -> Result<Self, RuntimeError> {
        let (tx, mut rx) = mpsc::channel::<(Duration, RecordItem)>(RECORD_QUEUE);
        let (warn, warnings) = std::sync::mpsc::channel();
        let sent = Arc::new(Sent {
            ticks: AtomicU64::new(0),
            setpoints: AtomicU64::new(0),
            crtp: AtomicU64::new(0),
            datagrams: AtomicU64::new(0),
            dropped: AtomicU64::new(0),
            told_full: AtomicBool::new(false),
            warnings: warn.clone(),
        });
        let path = path.to_owned();
        let thread = std::thread::Builder::new()
            .name("recorder".into())
            .spawn(move || {
                let mut failed = None;
                while let Some((log, record)) = rx.blocking_recv() {
                    // After a failed write the file is cut short: the rest is not written,
                    // but still taken, so that the station's queue never fills behind it.
                    if failed.is_none()
                        && let Err(e) = sink.write(&names, log, record)
                    {
                        let _ = warn.send(format!(
                            "recording failed: {}; the flight goes on unrecorded (the file is cut short)",
                            crate::error::with_sources(&e)
                        ));
                        failed = Some(e);
                    }
                }
                let finished = sink.finish();
                match failed {
                    Some(e) => Err(e.into()),
                    None => finished.map(|()| path).map_err(RuntimeError::from),
                }
            })
            .map_err(RuntimeError::RecorderThread)?;
        Ok(Self { tx: RecordTx { tx, clock, sent, when_full }, warnings, thread })
    }

    /// The next warning for the operator (a failed write, a full queue), if any.
    pub fn warning(&self) -> Option<String> {
        self.warnings.try_recv().ok()
    }

    /// Records dropped because the queue was full.
    pub fn dropped(&self) -> u64 {
        self.tx.sent.dropped.load(Ordering::Relaxed)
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
    record: RecordItem,
) -> Result<(), rpf_record::RecordError> {
    let name = |i: usize| names.get(i).map_or("?", String::as_str);
    match record {
        RecordItem::Datagram { received, bytes } => r.record_datagram(received, &bytes)?,
        RecordItem::Frame(frame) => r.record_frame(&frame)?,
        RecordItem::Setpoint { t, drone, action } => {
            r.record_setpoint(log, t, drone, name(drone), &action)?
        }
        RecordItem::Crtp { drone, bytes } => r.record_crtp(log, name(drone), &bytes)?,
        RecordItem::Broadcast { radio, bytes } => r.record_broadcast(log, radio, &bytes)?,
        RecordItem::Gains { t, drone, eta, lambda } => {
            r.record_gains(log, t, drone, name(drone), eta, lambda)?
        }
        RecordItem::Phase { t, drone, phase } => {
            r.record_phase(log, t, drone, name(drone), &phase.to_string())?
        }
        RecordItem::Event { t, kind, drone, text } => r.record_event(log, t, kind, drone.map(name), &text)?,
        RecordItem::Tick { t, frames } => r.record_tick(log, t, frames)?,
        RecordItem::Report { t, frames, ticks, drone, report } => {
            r.record_report(log, (t, frames, ticks), drone, name(drone), &report)?
        }
        RecordItem::Command { t, command, client } => r.record_command(log, t, &command, names, &client)?,
        RecordItem::Published(p) => {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A disk that takes `ok` records, then fails every write; or (`gate`) one that waits.
    struct Disk {
        ok: usize,
        gate: Option<std::sync::mpsc::Receiver<()>>,
    }

    impl Sink for Disk {
        fn write(&mut self, _: &[String], _: Duration, _: RecordItem) -> Result<(), rpf_record::RecordError> {
            if let Some(gate) = &self.gate {
                let _ = gate.recv();
            }
            if self.ok == 0 {
                let source = std::io::Error::from_raw_os_error(28); // ENOSPC
                return Err(rpf_record::RecordError::Read { path: "flight.mcap".into(), source });
            }
            self.ok -= 1;
            Ok(())
        }

        fn finish(self: Box<Self>) -> Result<(), rpf_record::RecordError> {
            Ok(())
        }
    }

    fn start(disk: Disk) -> RecorderThread {
        start_with(disk, WhenFull::Drop)
    }

    fn start_with(disk: Disk, when_full: WhenFull) -> RecorderThread {
        let names = vec!["cf1".to_owned()];
        let clock = rpf_mocap::Clock::system();
        RecorderThread::on(Box::new(disk), Path::new("flight.mcap"), names, clock, when_full).unwrap()
    }

    fn wait_warning(r: &RecorderThread) -> String {
        for _ in 0..500 {
            if let Some(w) = r.warning() {
                return w;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        panic!("no warning");
    }

    #[test]
    fn a_failing_write_is_told_at_once_and_the_rest_is_taken_without_writing() {
        let r = start(Disk { ok: 3, gate: None });
        let tx = r.sender();
        for i in 0..10 {
            tx.send(RecordItem::Tick { t: f64::from(i), frames: 0 });
        }
        let warning = wait_warning(&r);
        assert!(warning.contains("recording failed") && warning.contains("No space left"), "{warning}");
        // Told once, and sending goes on without blocking or dropping.
        for i in 0..1000 {
            tx.send(RecordItem::Tick { t: f64::from(i), frames: 0 });
        }
        drop(tx);
        assert_eq!(r.dropped(), 0);
        assert_eq!(r.counts().ticks, 1010);
        assert!(r.warning().is_none());
        let e = r.finish().unwrap_err();
        assert!(e.to_string().contains("No space left"), "{e}");
    }

    #[test]
    fn a_disk_that_does_not_keep_up_drops_and_counts_and_the_sender_never_waits() {
        let (open, gate) = std::sync::mpsc::channel();
        let r = start(Disk { ok: usize::MAX, gate: Some(gate) });
        let tx = r.sender();
        let extra = 100;
        for i in 0..RECORD_QUEUE + extra {
            tx.send(RecordItem::Tick { t: i as f64, frames: 0 });
        }
        // The thread holds one record at most beyond the queue.
        assert!((extra - 1..=extra).contains(&(r.dropped() as usize)), "{}", r.dropped());
        assert!(wait_warning(&r).contains("not keeping up"));
        drop(tx);
        drop(open);
        assert!(r.finish().is_ok());
    }

    #[test]
    fn on_simulated_time_a_full_queue_waits_for_the_disk_and_loses_nothing() {
        let (open, gate) = std::sync::mpsc::channel();
        let r = start_with(Disk { ok: usize::MAX, gate: Some(gate) }, WhenFull::Wait);
        let tx = r.sender();
        let total = RECORD_QUEUE + 100;
        let sender = std::thread::spawn(move || {
            for i in 0..total {
                tx.send(RecordItem::Tick { t: i as f64, frames: 0 });
            }
        });
        // The disk takes one record per opening of the gate, a queue's worth and more.
        for _ in 0..total {
            if open.send(()).is_err() {
                break;
            }
        }
        sender.join().unwrap();
        drop(open);
        assert_eq!(r.dropped(), 0);
        assert_eq!(r.counts().ticks, total as u64);
        assert!(r.finish().is_ok());
    }
}
