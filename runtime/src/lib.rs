//! The station loop: one task that owns the [`Flight`] and feeds it, in the order things
//! happen, mocap frames, planner ticks, link reports and the operator's signals; after
//! each it carries out what the flight's one output call asks (`outputs.rs`: forward poses,
//! stream setpoints, send commands, record and tell events). The flight decides; the loop
//! moves bytes and time. Being one task, it needs no lock, and the order it saw things in
//! is the order a replay sees them in: every frame handled before a tick was received
//! before it.
//!
//! Around it: one task per drone link ([`drone`]), the recorder thread ([`record`]) and the
//! live status ([`output`]). The loop waits on nothing but flight: the terminal
//! ([`terminal`]), the recorder and the live view are queues that drop and count when full,
//! and the loop watches its own ticks ([`tick_watch`]) against the firmware's watchdog. The binary chooses the sources (a NatNet client, the drones'
//! pose logs, a recording), the connectors (radio, UDP, or the dry run's loopback links)
//! and the clock, and calls [`run`].
//!
//! This crate is to rpf-station what quinn is to quinn-proto: the pure flight there, the
//! tasks, channels and clocks here; it may not depend on rpf-sim (the dry run's wiring is
//! the binary's).
#![forbid(unsafe_code)]

mod beats;
mod broadcast;
pub mod doctor;
pub mod drone;
mod error;
mod finish;
mod link_reports;
mod live;
mod options;
mod outcome;
mod outputs;
mod pacing;
mod replay_ticks;
mod signals;
mod spawn;
mod start;
mod stops;
mod summary_file;
mod timeline;
use timeline::{Beat, Recorded, Timeline, Wall};
pub mod output;
pub mod record;
pub mod terminal;
pub mod tick_watch;

use std::time::Duration;

use rpf_link::radio::PoseBroadcaster;
use rpf_station::{Action, Flight, Planning};
use tokio::sync::mpsc;

use drone::{Connector, DroneHandle};
use output::Output;
use record::{RecordTx, RecorderThread};

pub use error::RuntimeError;
pub use live::LiveSetup;
pub use options::{Options, Poses, Signal, StopSignal, mode, natnet_client_config, up_axis};
pub use outcome::{Outcome, StationHealth};
pub use output::StatusMode;
pub use pacing::DryRunSpeed;
pub use replay_ticks::{ReplayTicks, SpanError, TICKS_AFTER_LAST_FRAME_S, replay_ticks};
/// A drone's rigid body as the recording and a simulated Motive name it (the station's rule).
pub use rpf_station::flight::body_of;
pub use signals::stop_signals;

/// How long the summary waits for the recorder to write what is queued and finish the
/// file: the queue holds seconds of records, so a disk that takes longer is not answering,
/// and the summary is not held hostage by it.
const RECORDER_FINISH: Duration = Duration::from_secs(10);

/// One input of the station loop.
enum Input {
    Beat(Beat),
    Request(rpf_live::LiveRequest),
    Report(usize, drone::Report),
    Stop(StopSignal),
}

struct Station {
    flight: Flight,
    names: Vec<String>,
    drones: Vec<Option<DroneHandle>>,
    radios: Vec<Option<broadcast::RadioPoses>>,
    ids: Vec<u8>,
    joins: Vec<tokio::task::JoinHandle<()>>,
    reports: mpsc::UnboundedReceiver<(usize, drone::Report)>,
    records: Option<RecordTx>,
    output: Output,
    /// The recorder thread, whose warnings the loop tells as they come.
    recorder: Option<RecorderThread>,
    /// Why the recording could not start, if it could not.
    record_error: Option<String>,
    ticks: tick_watch::TickWatch,
    /// Injected stalls of the loop: (station time, seconds) (`rpf sim --stall-loop`).
    stalls: Vec<(f64, f64)>,
    /// The planner's period, s.
    period: f64,
    /// Station seconds per real second.
    speed: f64,
    setpoints: Vec<(f64, usize, Action)>,
    /// A replay's events, kept like its setpoints for the comparison.
    events: Vec<rpf_record::RecordedEvent>,
    keep_setpoints: bool,
    panic_tasks: Vec<(usize, f64)>,
    /// With `source = "onboard"`: the clock that stamps the drones' pose samples as frames
    /// of the recording (`/mocap/poses`, `/mocap/tf`), and the frames' count so far.
    onboard: Option<(rpf_mocap::Clock, i32)>,
    bodies: Vec<(i32, std::sync::Arc<str>)>,
    /// The live view, served or only recorded; `None` when neither.
    live: Option<live::LiveLink>,
    /// Who sent the command being taken, named in its event.
    client: Option<String>,
    clock: rpf_mocap::Clock,
    /// A dry run's pacing of simulated time against the wall clock; `None` on real time.
    pacer: Option<pacing::Pacer>,
    /// Mocap frames handled so far: each recorded tick says how many came before it.
    frames: u64,
    /// When the frame being handled was received (each unicast pose carries it, for the
    /// latency probe).
    received: Duration,
    /// Planner ticks run so far: each recorded link report says how many came before it.
    ticks_run: u64,
    /// A replay that plays the recording's link reports: the replay's own drones' reports
    /// are told, not taken (the flight hears what the recorded flight heard).
    plays_reports: bool,
}

/// Runs the station until every mission has finished (or an emergency stop).
///
/// `broadcasters[r]`, when present, sends the external poses of radio `r`'s drones as
/// packed broadcasts (`pose_broadcast = true` on a real Crazyradio); the drones of other
/// radios get theirs on their own links.
pub async fn run(
    options: Options,
    planning: Planning,
    poses: Poses,
    connectors: Vec<Option<Connector>>,
    broadcasters: Vec<Option<PoseBroadcaster>>,
    mut signals: mpsc::UnboundedReceiver<Signal>,
) -> Result<Outcome, RuntimeError> {
    let fleet = &options.fleet;
    let period = 1.0 / fleet.planner.rate_hz;
    // A replay's timeline is its recording; a flight's, the clock and Motive if it has one.
    let timeline = match poses {
        Poses::Replay { frames, origin, ticks, speed, recorded_speed, commands, reports } => {
            let recorded =
                Recorded::with_reports(frames, origin, recorded_speed, ticks, reports, period, speed);
            Ok(recorded.with_commands(commands))
        }
        Poses::Live(client) => Err(Some(*client)),
        Poses::Onboard => Err(None),
    };
    let origin = timeline.as_ref().map_or_else(|_| options.clock.now(), Recorded::origin);
    let names: Vec<String> = fleet.drones.iter().map(|d| d.name.clone()).collect();
    // A recording that cannot start (a full disk takes the file's first bytes) is a warning:
    // the flight flies, and the summary says the recording is missing.
    let mut record_error = None;
    let recorder = options.record.as_ref().and_then(|path| {
        let started = RecorderThread::start(
            path,
            &options.fleet_text,
            &options.fleet_origin,
            names,
            &record::StationClock { origin, speed: options.speed, clock: options.clock.clone() },
            options.time_limit,
            if options.simulated.is_some() { record::WhenFull::Wait } else { record::WhenFull::Drop },
        );
        started
            .map_err(|e| {
                let e = error::with_sources(&e);
                crate::errln!("warning: recording failed: {e}; the flight goes on unrecorded");
                record_error = Some(e);
            })
            .ok()
    });
    let records = recorder.as_ref().map(RecorderThread::sender);
    let live = live::start(options.live, fleet, records.as_ref()).await;
    let mut station =
        Station::start(&options, planning, timeline.as_ref().ok(), connectors, broadcasters, records);
    station.live = live;
    station.recorder = recorder;
    station.record_error = record_error;
    match timeline {
        Ok(recorded) => station.fly(recorded, &mut signals).await,
        Err(client) => {
            let wall = Wall::new(
                options.clock.clone(),
                origin,
                options.speed,
                client,
                period,
                station.records.clone(),
            );
            station.fly(wall, &mut signals).await;
        }
    }
    station.finish(fleet).await
}

impl Station {
    /// The station loop, the same for a flight and a replay: the timeline's frames and
    /// ticks, the drones' reports and the operator's signals, one at a time, each followed
    /// by sending what the flight decided.
    async fn fly<T: Timeline>(&mut self, mut timeline: T, signals: &mut mpsc::UnboundedReceiver<Signal>) {
        loop {
            while let Some(warning) = self.recorder.as_ref().and_then(RecorderThread::warning) {
                self.tell(timeline.now(), rpf_live::LogLevel::Warning, &warning);
            }
            self.pump();
            if self.flight.finished() {
                return;
            }
            let input = if T::FIRST {
                tokio::select! {
                    biased;
                    beat = timeline.next() => Input::Beat(beat),
                    Some((i, report)) = self.reports.recv() => Input::Report(i, report),
                    Some(Signal::Stop(s)) = signals.recv() => Input::Stop(s),
                    request = live::next(&mut self.live) => Input::Request(request),
                }
            } else {
                tokio::select! {
                    beat = timeline.next() => Input::Beat(beat),
                    Some((i, report)) = self.reports.recv() => Input::Report(i, report),
                    Some(Signal::Stop(s)) = signals.recv() => Input::Stop(s),
                    request = live::next(&mut self.live) => Input::Request(request),
                }
            };
            if let (Some(pacer), Input::Beat(Beat::Frame(t, _) | Beat::Tick(t))) = (&mut self.pacer, &input) {
                pacer.hold(*t);
            }
            match input {
                Input::Beat(Beat::Frame(t, frame)) => self.on_frame(t, frame),
                Input::Beat(Beat::Tick(t)) => self.on_tick(t).await,
                Input::Beat(Beat::Note(t, text)) => self.tell(t, rpf_live::LogLevel::Info, &text),
                Input::Beat(Beat::End(t)) => {
                    self.tell(
                        timeline.now(),
                        rpf_live::LogLevel::Info,
                        "end of the recording: landing every drone",
                    );
                    self.flight.stop(t);
                }
                Input::Beat(Beat::Report(t, drone, report)) => self.take_report(t, drone, report),
                Input::Beat(Beat::Command(t, command)) => {
                    // A refusal was logged; a replay goes on as the recorded flight did.
                    let _ = self.on_command(t, command, None);
                }
                Input::Beat(Beat::Idle) => {}
                Input::Request(request) => self.on_request(timeline.now(), request),
                Input::Report(i, report) => self.on_report(timeline.now(), i, report),
                Input::Stop(s) => self.on_signal(timeline.now(), s),
            }
        }
    }

    /// Tells the operator: the terminal (or the log) and the live view's `/station/log`.
    fn tell(&mut self, t: f64, level: rpf_live::LogLevel, text: &str) {
        if let Some(live) = &self.live {
            live.view.event(self.clock.now(), level, text);
        }
        self.output.event(t, text, level == rpf_live::LogLevel::Warning);
    }
}

#[cfg(test)]
mod tests;
