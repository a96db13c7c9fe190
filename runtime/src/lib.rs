//! The station loop: one task that owns the [`Flight`] and feeds it, in the order things
//! happen, mocap frames, planner ticks, link reports and the operator's signals; after
//! each it sends the commands, setpoints and poses the flight decided, and logs and records
//! its events. Being one task, it needs no lock, and the order it saw things in is the
//! order a replay sees them in: every frame handled before a tick was received before it.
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

mod broadcast;
pub mod drone;
mod error;
mod finish;
mod link_reports;
mod live;
mod options;
mod outcome;
mod pacing;
mod replay_ticks;
mod spawn;
mod stops;
use spawn::{spawn_drones, spawn_radios};
mod timeline;
use timeline::{Beat, Recorded, Timeline, Wall};
pub mod output;
pub mod record;
pub mod terminal;
pub mod tick_watch;

use std::time::Duration;

use rpf_link::codec::CrtpSetpoint;
use rpf_link::radio::PoseBroadcaster;
use rpf_mocap::PoseFrame;
use rpf_station::summary::FlightLog;
use rpf_station::{Action, BodySample, Fleet, Flight, FlightEvent, Planning};
use tokio::sync::mpsc;

use drone::{Connector, DroneHandle};
use output::Output;
use record::{Record, RecordTx, RecorderThread};

pub use error::RuntimeError;
pub use live::LiveSetup;
pub use options::{Options, Poses, Signal, StopSignal};
pub use outcome::{Outcome, StationHealth};
pub use output::StatusMode;
pub use pacing::Pace;
pub use replay_ticks::{ReplayTicks, SpanError, TICKS_AFTER_LAST_FRAME_S, replay_ticks};

/// The up axis `[mocap]` says Motive streams, in rpf-mocap's terms.
pub fn up_axis(fleet: &Fleet) -> rpf_mocap::UpAxis {
    match fleet.mocap.up_axis {
        rpf_station::UpAxis::Z => rpf_mocap::UpAxis::Z,
        rpf_station::UpAxis::Y => rpf_mocap::UpAxis::Y,
    }
}

/// The transmission `[mocap]` says Motive uses, in rpf-mocap's terms.
pub fn mode(fleet: &Fleet) -> rpf_mocap::Mode {
    match fleet.mocap.transmission {
        rpf_station::Transmission::Multicast => rpf_mocap::Mode::Multicast,
        rpf_station::Transmission::Unicast => rpf_mocap::Mode::Unicast,
    }
}

/// A drone's rigid body as the recording (and a simulated Motive) names it: the fleet
/// file's id, or its place in the file counted from 1, and its name.
pub fn body_of(index: usize, drone: &rpf_station::Drone) -> (i32, String) {
    let fallback = i32::try_from(index + 1).unwrap_or(i32::MAX);
    match &drone.rigid_body {
        rpf_station::RigidBody::Name(name) => (fallback, name.clone()),
        rpf_station::RigidBody::Id(id) => (*id, drone.name.clone()),
    }
}

/// [`body_of`] with a shared name, as each recorded frame holds it.
fn recorded_body(index: usize, d: &rpf_station::Drone) -> (i32, std::sync::Arc<str>) {
    let (id, name) = body_of(index, d);
    (id, name.into())
}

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
    log: FlightLog,
    output: Output,
    time_limit: Option<f64>,
    stops: u32,
    /// The signal that first stopped the flight, which the exit code names.
    stopped_by: Option<StopSignal>,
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
    positions: Vec<Option<rpf_station::Vec3>>,
    phases: Vec<rpf_station::Phase>,
    legs: Vec<usize>,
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
    /// Starts the drone and radio tasks. A replay (`recorded`) starts at its recording's
    /// first frame, skips the pre-flight gates and keeps its setpoints for the comparison.
    fn start(
        options: &Options,
        planning: Planning,
        recorded: Option<&Recorded>,
        connectors: Vec<Option<Connector>>,
        broadcasters: Vec<Option<PoseBroadcaster>>,
        records: Option<RecordTx>,
    ) -> Self {
        let fleet = &options.fleet;
        let names: Vec<String> = fleet.drones.iter().map(|d| d.name.clone()).collect();
        let mut joins = Vec::new();
        let radios = spawn_radios(fleet.radios.len(), broadcasters, records.as_ref(), &mut joins);
        let (reports_tx, reports) = mpsc::unbounded_channel();
        let drones = spawn_drones(options, connectors, &radios, &reports_tx, records.as_ref(), &mut joins);
        let start_t = recorded.map_or(0.0, Recorded::start_t);
        // Only a replay compares its setpoints with the recording's; a flight need not keep
        // them. A replay's Motive is a recording: its drones' pre-flight gates passed in the
        // recorded flight, and here would compare a drone with poses of the past
        // (Mission::skip_preflight).
        let keep_setpoints = recorded.is_some();
        // A replay of a recording with the drones' reports runs the gates again on them.
        let plays_reports = recorded.is_some_and(Recorded::plays_reports);
        let flight = Flight::new(fleet, planning, start_t);
        let flight = if keep_setpoints && !plays_reports { flight.without_preflight() } else { flight };
        let n = fleet.drones.len();
        Station {
            flight,
            names: names.clone(),
            drones,
            radios,
            ids: fleet.drones.iter().map(|d| d.uri.radio_id().unwrap_or(0)).collect(),
            joins,
            reports,
            records,
            log: FlightLog::new(fleet),
            output: Output::new(options.status, names),
            time_limit: options.time_limit,
            stops: 0,
            stopped_by: None,
            recorder: None,
            record_error: None,
            ticks: tick_watch::TickWatch::new(1.0 / fleet.planner.rate_hz),
            stalls: options.stalls.clone(),
            period: 1.0 / fleet.planner.rate_hz,
            speed: options.speed,
            setpoints: Vec::new(),
            events: Vec::new(),
            keep_setpoints,
            positions: vec![None; n],
            phases: vec![rpf_station::Phase::Connecting; n],
            legs: vec![0; n],
            panic_tasks: options.panic_tasks.clone(),
            onboard: fleet.mocap.onboard().then(|| (options.clock.clone(), 0)),
            bodies: fleet.drones.iter().enumerate().map(|(i, d)| recorded_body(i, d)).collect(),
            live: None,
            client: None,
            clock: options.clock.clone(),
            pacer: options.simulated.map(pacing::Pacer::new),
            frames: 0,
            ticks_run: 0,
            plays_reports,
        }
    }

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

    /// Sends what the flight decided and reports what happened.
    fn pump(&mut self) {
        while let Some((i, command)) = self.flight.poll_command() {
            if let Some(Some(d)) = self.drones.get(i) {
                let _ = d.commands.send(command);
            }
        }
        while let Some((t, event)) = self.flight.poll_event() {
            let (kind, drone) = match event {
                FlightEvent::Phase { drone, phase } => {
                    if let Some(r) = &self.records {
                        r.send(Record::Phase { t, drone, phase });
                    }
                    ("phase", Some(drone))
                }
                FlightEvent::Safety(_) => ("safety", None),
                FlightEvent::Stop | FlightEvent::EmergencyStop | FlightEvent::StopTimeout => {
                    ("operator", None)
                }
                FlightEvent::StopWord { drone, .. } | FlightEvent::StopUnanswered { drone } => {
                    ("stop", Some(drone))
                }
                FlightEvent::Command(
                    rpf_station::OperatorCommand::Goal { drone, .. }
                    | rpf_station::OperatorCommand::Land { drone },
                ) => ("operator", Some(drone)),
                FlightEvent::Command(_) => ("operator", None),
                _ => ("fleet", None),
            };
            // The summary's leg is the new goal's (FlightLog::redirected).
            if let FlightEvent::Command(rpf_station::OperatorCommand::Goal { drone, goal, .. }) = event
                && let Some(m) = self.flight.missions().get(drone)
            {
                self.log.redirected(drone, m.leg(), goal);
            }
            let mut text = output::describe(&event, &self.names);
            if let (FlightEvent::Command(_), Some(client)) = (&event, &self.client) {
                text = format!("{text} (from {client})");
            }
            if let Some(r) = &self.records {
                r.send(Record::Event { t, kind, drone, text: text.clone() });
            }
            if self.keep_setpoints {
                let drone = drone.and_then(|d| self.names.get(d).cloned());
                self.events.push(rpf_record::RecordedEvent {
                    t,
                    kind: kind.to_owned(),
                    drone,
                    text: text.clone(),
                });
            }
            self.log.note(&event);
            // Whoever stops the fleet (Ctrl-C, land_all, the time limit, a stalled loop)
            // has told why already: one line per stop.
            if event == FlightEvent::Stop {
                continue;
            }
            let warn = output::warning(&event);
            self.tell(t, if warn { rpf_live::LogLevel::Warning } else { rpf_live::LogLevel::Info }, &text);
        }
    }

    /// Tells the operator: the terminal (or the log) and the live view's `/station/log`.
    fn tell(&mut self, t: f64, level: rpf_live::LogLevel, text: &str) {
        if let Some(live) = &self.live {
            live.view.event(self.clock.now(), level, text);
        }
        self.output.event(t, text, level == rpf_live::LogLevel::Warning);
    }

    fn on_frame(&mut self, t: f64, frame: PoseFrame) {
        self.frames += 1;
        let received = frame.received;
        let drones = &self.drones;
        let radios = &mut self.radios;
        let ids = &self.ids;
        let bodies = frame.bodies.iter().map(|b| BodySample {
            id: b.id,
            name: b.name.as_deref(),
            position: b.position,
            orientation: b.orientation,
            valid: b.valid,
        });
        self.flight.handle_frame(t, bodies, |f| match f.radio.and_then(|r| radios.get_mut(r)) {
            Some(Some(radio)) => radio.push(ids[f.drone], &f),
            _ => {
                if let Some(Some(d)) = drones.get(f.drone) {
                    let (position_m, quat_xyzw) = rpf_station::hops::crtp_pose(&f);
                    d.pose.send_replace(Some((position_m, quat_xyzw, received)));
                }
            }
        });
        for radio in self.radios.iter_mut().flatten() {
            radio.flush();
        }
        if let Some(live) = &self.live {
            live.view.frame(self.clock.now(), &frame);
        }
        if let Some(r) = &self.records {
            r.send(Record::Frame(frame));
        }
    }

    async fn on_tick(&mut self, t: f64) {
        self.watch_tick(t);
        self.inject_stalls(t).await;
        if let Some(limit) = self.time_limit
            && t >= limit
            && !self.flight.stopping()
        {
            self.tell(t, rpf_live::LogLevel::Info, &format!("time limit of {limit} s reached: landing all"));
            self.flight.stop(t);
        }
        self.inject_panics(t);
        self.flight.tick(t);
        if let Some(r) = &self.records {
            r.send(Record::Tick { t, frames: self.frames });
        }
        self.ticks_run += 1;
        for (i, action) in self.flight.actions().iter().enumerate() {
            if let (Some(s), Some(Some(d))) = (action.setpoint(), self.drones.get(i)) {
                let (position_m, yaw_deg) = rpf_station::hops::crtp_setpoint(s);
                d.setpoint.send_replace(Some(CrtpSetpoint::Position { position_m, yaw_deg }));
                if let Some(r) = &self.records {
                    r.send(Record::Setpoint { t, drone: i, action: *action });
                }
                if self.keep_setpoints {
                    self.setpoints.push((t, i, *action));
                }
            }
        }
        if let Some(r) = &self.records {
            for (i, g) in self.flight.gains().iter().enumerate() {
                if let Some((eta, lambda)) = *g {
                    r.send(Record::Gains { t, drone: i, eta, lambda });
                }
            }
        }
        for (i, m) in self.flight.missions().iter().enumerate() {
            self.positions[i] = self.flight.poses().latest(i).map(|p| p.position);
            self.phases[i] = m.phase();
            self.legs[i] = m.leg();
        }
        self.log.observe(t, &self.positions, &self.phases, &self.legs);
        self.output.tick(t, &self.flight);
        if let Some(live) = &mut self.live {
            live.view.tick(self.clock.now(), t, &self.flight);
        }
    }

    /// Fires the injected panics that are due (`rpf sim --panic-task`).
    fn inject_panics(&mut self, t: f64) {
        let drones = &mut self.drones;
        self.panic_tasks.retain(|&(i, at)| {
            if t < at {
                return true;
            }
            if let Some(Some(d)) = drones.get_mut(i)
                && let Some(trigger) = d.inject_panic.take()
            {
                let _ = trigger.send(());
            }
            false
        });
    }
}
