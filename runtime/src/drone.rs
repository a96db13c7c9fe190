//! One task per drone: it owns the drone's `DroneLink` and carries out, in order, the
//! link commands the flight issues, streams the latest setpoint and external pose (latest
//! value wins: a watch channel holds one value, so a slow radio skips stale ones instead of
//! queueing them), and reports link results, battery samples and a lost link.
//!
//! A silent link is a recovery, not a goodbye ([`recover`]): the flight is told it is
//! silent (and lands the drone), the landing goes out again when the drone is heard, a link
//! that died is opened again, and only once the firmware's setpoint watchdog is past is
//! the drone reported lost.
//!
//! A task that panics (a bug here or in crazyflie-lib) is caught by the supervisor
//! [`spawn`] wraps it in: the panic is logged as that drone's fault, with its message, and
//! reported to the flight as a lost link (docs/failsafes.md, "drone task panics").

use std::future::Future;
use std::pin::Pin;
use std::time::Duration;

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use rpf_link::client::{PoseStream, TelemetryStream};
use rpf_link::codec::{CrtpSetpoint, Uplink};
use rpf_link::session::{DroneCommand, LinkConfig, LinkSession};
use rpf_link::stop::StopMeans;
use rpf_link::{ConnectError, DroneLink, LinkError};
use rpf_station::{LinkCommand, LinkReport, MissionCommand, MissionInput, OnboardPose};
use tokio::sync::{mpsc, oneshot, watch};
use tokio::time::Instant;

use super::record::{RecordItem, RecordTx};

/// Bound on one link command (a param write, an arming request) that waits for an answer;
/// the mission's own timeouts decide what a failure means.
const COMMAND_TIMEOUT: Duration = Duration::from_secs(5);

mod recover;
mod supervise;
mod wire;
use supervise::supervise;
use wire::{status, uplink_of};

/// Opens a drone's link: when its mission says so, and again if the link dies while the
/// drone can still be caught. A connector that cannot open a second link returns an error.
pub type Connector =
    Box<dyn FnMut() -> Pin<Box<dyn Future<Output = Result<DroneLink, ConnectError>> + Send>> + Send>;

/// A pose for the drone's estimator as CRTP carries it (metres and `[x, y, z, w]`, `f32`:
/// `rpf_station::pose_conversions::crtp_pose`), with the receive time (UNIX epoch) of the NatNet
/// datagram it came in, for the latency probe.
pub type PoseOut = ([f32; 3], [f32; 4], Duration);

/// Datagram-to-CRTP latencies: for each external pose sent, the time from its NatNet
/// datagram's arrival to crazyflie-lib taking the packet (`rpf sim --bench`).
pub type LatencyProbe = std::sync::Arc<std::sync::Mutex<Vec<Duration>>>;

/// The station's ends of one drone's channels.
pub struct DroneHandle {
    /// Link commands, in order.
    pub commands: mpsc::UnboundedSender<LinkCommand>,
    /// The setpoint to stream; `None` streams nothing.
    pub setpoint: watch::Sender<Option<CrtpSetpoint>>,
    /// The external pose to send (unicast); unused for drones on a broadcasting radio.
    pub pose: watch::Sender<Option<PoseOut>>,
    /// Makes the task panic when sent (`rpf sim --panic-task`, the injected fault that
    /// tests the supervisor); dropped unused otherwise.
    pub inject_panic: Option<oneshot::Sender<()>>,
}

/// What a drone task needs besides its channels.
pub struct DroneConfig {
    /// Index in `fleet.drones`.
    pub index: usize,
    /// Opens the link.
    pub connect: Connector,
    /// Telemetry period (the fleet's `log_rate_hz`).
    pub telemetry: Duration,
    /// Silence after which the link counts as lost (`link_lost_s`, at least three
    /// telemetry periods).
    pub link_lost: Duration,
    /// Bench mode (`rpf replay --radio real`): never arm, take off or land; setpoints and
    /// poses still go out, which a disarmed Crazyflie ignores.
    pub bench: bool,
    /// Send external poses on this link (false when the radio broadcasts them).
    pub unicast_poses: bool,
    /// The pose log block's period when the drone positions itself (`[mocap] source =
    /// "onboard"`): its estimates are the flight's poses. `None` with Motive.
    pub pose_log: Option<Duration>,
    /// Where to note each pose's latency, if anywhere.
    pub probe: Option<LatencyProbe>,
    /// The drone's name, for the log line of a panic.
    pub name: String,
    /// How many times faster than real time the station's clock runs (a sped-up dry run;
    /// 1 otherwise): the link's timers (silence, the firmware's watchdog) count in its
    /// time, as the simulated firmware does.
    pub speed: f64,
}

/// The message of the injected panic (`rpf sim --panic-task`).
pub const INJECTED_PANIC: &str = "injected fault: the drone task panics (rpf sim --panic-task)";

/// What a drone task tells the station.
#[derive(Clone, Debug, PartialEq)]
pub enum Report {
    /// A link result, a battery sample, the link quality, for the flight.
    Link(LinkReport),
    /// The task panicked, with the panic's message: the drone's fault, which the station
    /// reports and then takes as a lost link.
    Panicked(String),
    /// Something the operator should know about the drone's link (a silence, what the
    /// drone says when it is heard again), already naming the drone; `warning` for the
    /// ones that need attention.
    Note {
        /// Shown as a warning.
        warning: bool,
        /// The line, naming the drone.
        text: String,
    },
}

/// Starts drone `config.index`'s task; reports go to `reports` tagged with its index.
pub fn spawn(
    config: DroneConfig,
    reports: mpsc::UnboundedSender<(usize, Report)>,
    records: Option<RecordTx>,
) -> (DroneHandle, tokio::task::JoinHandle<()>) {
    let (commands, commands_rx) = mpsc::unbounded_channel();
    let (setpoint, setpoint_rx) = watch::channel(None);
    let (pose, pose_rx) = watch::channel(None);
    let (inject_panic, panic_rx) = oneshot::channel();
    let DroneConfig {
        index,
        connect,
        telemetry,
        link_lost,
        bench,
        unicast_poses,
        pose_log,
        probe,
        name,
        speed,
    } = config;
    let speed = if speed.is_finite() && speed > 0.0 { speed } else { 1.0 };
    let settings = Settings {
        index,
        name: name.clone(),
        telemetry,
        link_lost,
        bench,
        unicast_poses,
        pose_log,
        probe,
        speed,
    };
    let supervisor = reports.clone();
    let task = Task {
        config: settings,
        commands: commands_rx,
        setpoint: setpoint_rx,
        pose: pose_rx,
        inject_panic: Some(panic_rx),
        reports,
        records,
        silence: recover::Silence::default(),
    };
    let inner = tokio::spawn(task.run(connect));
    let join = tokio::spawn(supervise(index, name, inner, supervisor));
    (DroneHandle { commands, setpoint, pose, inject_panic: Some(inject_panic) }, join)
}

/// [`DroneConfig`] without the connector, which is used once, first.
struct Settings {
    index: usize,
    name: String,
    telemetry: Duration,
    link_lost: Duration,
    bench: bool,
    unicast_poses: bool,
    pose_log: Option<Duration>,
    probe: Option<LatencyProbe>,
    speed: f64,
}

struct Task {
    config: Settings,
    commands: mpsc::UnboundedReceiver<LinkCommand>,
    setpoint: watch::Receiver<Option<CrtpSetpoint>>,
    pose: watch::Receiver<Option<PoseOut>>,
    inject_panic: Option<oneshot::Receiver<()>>,
    reports: mpsc::UnboundedSender<(usize, Report)>,
    records: Option<RecordTx>,
    silence: recover::Silence,
}

/// How serving one link ended.
enum End {
    /// The station closed the channels.
    Station,
    /// The link object died (crazyflie-link's timeout, a USB error), for this reason.
    Died(String),
}

impl Task {
    fn report(&self, report: LinkReport) {
        // The station has ended if nobody listens.
        let _ = self.reports.send((self.config.index, Report::Link(report)));
    }

    /// The session's clock: time since `start` on the station's clock (sped up with it).
    fn clock(&self, start: Instant) -> Duration {
        session_time(start, self.config.speed)
    }

    /// The tokio instant at which the session's clock reads `at`.
    fn instant(&self, start: Instant, at: Duration) -> Instant {
        if self.config.speed == 1.0 { start + at } else { start + at.div_f64(self.config.speed) }
    }

    /// Tells the operator, naming the drone: the station shows and records it.
    fn note(&self, warning: bool, text: String) {
        let text = format!("{}: {text}", self.config.name);
        tracing::debug!("{text}");
        let _ = self.reports.send((self.config.index, Report::Note { warning, text }));
    }

    fn record(&self, packet: &Uplink) {
        if let Some(tx) = &self.records {
            let mut bytes = Vec::with_capacity(32);
            packet.encode(&mut bytes);
            tx.send(RecordItem::Crtp { drone: self.config.index, bytes });
        }
    }

    async fn run(mut self, mut connect: Connector) {
        // The first command is always Connect; anything else before it means the mission
        // was cancelled.
        match self.commands.recv().await {
            Some(LinkCommand::Mission(MissionCommand::Connect)) => {}
            _ => return,
        }
        let mut link = match connect().await {
            Ok(link) => link,
            Err(e) => {
                tracing::warn!("{e}");
                self.report(LinkReport::Input(MissionInput::LinkLost));
                return;
            }
        };
        // Told through the station (quiet hides it; the recording keeps the release).
        self.note(false, format!("connected: {}", link.firmware()));
        let start = Instant::now();
        let config =
            LinkConfig { keepalive: None, lost_after: self.config.link_lost, ..LinkConfig::default() };
        let mut session = LinkSession::new(config, self.clock(start));
        session.set_stop_means(StopMeans::of(link.firmware()));
        let mut pending = Vec::new();
        let mut first = true;
        loop {
            let end = match self.start_logs(&link).await {
                Some((telemetry, poses)) => {
                    if first {
                        self.report(LinkReport::Input(MissionInput::Connected));
                    }
                    self.fly(&link, &telemetry, poses.as_ref(), &mut session, start, &mut pending).await
                }
                None if first => {
                    self.report(LinkReport::Input(MissionInput::NoTelemetry));
                    End::Station
                }
                None => End::Died("its logs did not start again".to_owned()),
            };
            first = false;
            let End::Died(reason) = end else { break };
            tracing::warn!("{}: link died: {reason}", link.uri());
            link.disconnect().await;
            match self.reopen(&mut connect, &mut session, start, &mut pending).await {
                Some(again) => link = again,
                None => return,
            }
        }
        link.disconnect().await;
    }

    /// Starts telemetry and, for a drone that positions itself, its pose log; `None` (after
    /// logging why) if either fails: without battery and supervisor samples and the silence
    /// timer they feed, or without its poses, the drone would fly blind. Refused before
    /// arming.
    async fn start_logs<'l>(
        &self,
        link: &'l DroneLink,
    ) -> Option<(TelemetryStream<'l>, Option<PoseStream<'l>>)> {
        let name = &self.config.name;
        let telemetry = match link.start_telemetry(self.config.telemetry).await {
            Ok(t) => t,
            Err(e) => {
                tracing::error!(
                    "{name}: {e}: telemetry did not start (no battery readings, no link-silence timer): never armed"
                );
                return None;
            }
        };
        if !telemetry.has_battery() {
            tracing::warn!(
                "{name}: its firmware logs no battery (no pm.vbat, pm.state: a simulator without a battery \
                 model): flying it with the battery gate and the battery failsafes off"
            );
            self.report(LinkReport::Input(MissionInput::NoBatteryLog));
        }
        let Some(period) = self.config.pose_log else { return Some((telemetry, None)) };
        match link.start_pose_log(period).await {
            Ok(poses) => Some((telemetry, Some(poses))),
            Err(e) => {
                tracing::error!(
                    "{name}: {e}: the pose log did not start (no on-board position to fly on): never armed"
                );
                None
            }
        }
    }

    /// Serves the connected link until the station ends (`None`) or the link is lost: a thin
    /// driver around rpf-link's [`LinkSession`], which owns the firmware's rules (the hand-over
    /// before a high-level command, no setpoint after it, the link-silence timer). Events
    /// in (commands, setpoints, samples, the session's deadline), the session's actions out.
    async fn fly(
        &mut self,
        link: &DroneLink,
        telemetry: &TelemetryStream<'_>,
        poses: Option<&PoseStream<'_>>,
        session: &mut LinkSession,
        start: Instant,
        pending: &mut Vec<LinkCommand>,
    ) -> End {
        let mut inject_panic = self.inject_panic.take();
        let speed = self.config.speed;
        let now = move || session_time(start, speed);
        // What the session queued while no link was open (the landing after a reconnect)
        // goes first, then the commands that waited for a link.
        self.send_logged(link, session).await;
        for c in std::mem::take(pending) {
            self.run_command(link, session, now(), c).await;
        }
        let mut quality_at = Instant::now();
        // When the drone was last heard. A pose the link does not carry now would only
        // queue (crazyflie-link resends until acked and keeps the rest behind) and, stale
        // by then, delay the landing that catches a drone after a stall.
        let mut heard = now();
        let overdue = self.config.telemetry * 3;
        // A log stream the library closed (the link is going down) answers at once, every
        // time: polled on, it would spin this task, and freeze a dry run's simulated clock
        // at that instant. It is not polled again on this link (a new link starts anew).
        let (mut telemetry_open, mut poses_open) = (true, poses.is_some());
        fn closed<T>(r: &Result<T, LinkError>) -> bool {
            r.as_ref().err().is_some_and(LinkError::is_disconnected)
        }
        loop {
            let wake = session.poll_timeout().map(|d| self.instant(start, d));
            tokio::select! {
                biased;
                reason = link.disconnected() => return End::Died(reason),
                command = self.commands.recv() => match command {
                    None => return End::Station,
                    Some(c) => self.run_command(link, session, now(), c).await,
                },
                changed = self.setpoint.changed(), if !session.handed_over() => {
                    if changed.is_err() { return End::Station; }
                    let setpoint = *self.setpoint.borrow_and_update();
                    if let Some(s) = setpoint {
                        session.handle_command(now(), DroneCommand::Setpoint(s));
                        self.send_logged(link, session).await;
                    }
                },
                changed = self.pose.changed(), if self.config.unicast_poses => {
                    if changed.is_err() { return End::Station; }
                    let pose = *self.pose.borrow_and_update();
                    if let Some(pose) = pose && now().saturating_sub(heard) <= overdue {
                        self.forward_pose(link, pose).await;
                    }
                },
                sample = telemetry.next(), if telemetry_open => {
                    telemetry_open = !closed(&sample);
                    if self.on_sample(link, session, now(), sample).await {
                        heard = now();
                    }
                    if quality_at.elapsed() >= Duration::from_millis(500) {
                        quality_at = Instant::now();
                        if let Some(q) = link.link_statistics().await.link_quality {
                            self.report(LinkReport::Quality(f64::from(q)));
                        }
                    }
                },
                Some(pose) = async { Some(poses?.next().await) }, if poses_open => match pose {
                    Ok(p) => {
                        heard = now();
                        session.heard(now());
                        self.session_events(session, now());
                        let pose = OnboardPose { position: p.position_m, yaw: p.yaw_rad };
                        self.report(LinkReport::Pose(pose));
                    }
                    // A malformed or missing sample is no pose: the stored one ages into the
                    // stale and lost failsafes.
                    Err(e @ LinkError::Malformed { .. }) => tracing::warn!("{e}"),
                    Err(e) => poses_open = !closed::<()>(&Err(e)),
                },
                () = sleep_until(wake) => {
                    session.handle_timeout(now());
                    self.session_events(session, now());
                    self.send_logged(link, session).await;
                }
                sent = async { inject_panic.as_mut()?.await.ok() }, if inject_panic.is_some() => {
                    if sent.is_some() {
                        panic!("{INJECTED_PANIC}");
                    }
                    // The station dropped the trigger: no panic will be asked for.
                    inject_panic = None;
                }
            }
        }
    }

    /// A telemetry sample, or why none came; returns whether the drone was heard. The
    /// first sample after a silence may send the landing again (the session decides).
    async fn on_sample(
        &mut self,
        link: &DroneLink,
        session: &mut LinkSession,
        now: Duration,
        sample: Result<rpf_link::Telemetry, LinkError>,
    ) -> bool {
        match sample {
            Ok(s) => {
                session.handle_telemetry(now, &s);
                self.heard_again(now, &s);
                self.session_events(session, now);
                self.report(LinkReport::Status(status(&s)));
                self.send_logged(link, session).await;
                true
            }
            // A malformed sample is dropped like a missing one: it does not restart the
            // silence timer.
            Err(e @ LinkError::Malformed { .. }) => {
                tracing::warn!("{e}");
                false
            }
            Err(_) => false,
        }
    }

    /// [`Task::send`], its failure logged: a send that fails is a lost packet, which the
    /// silence timer and the mission's timeouts judge.
    async fn send_logged(&self, link: &DroneLink, session: &mut LinkSession) {
        if let Err(e) = self.send(link, session).await {
            tracing::debug!("{e}");
        }
    }

    /// Sends an external pose (unicast) and notes its latency for the probe.
    async fn forward_pose(&self, link: &DroneLink, (position_m, quat_xyzw, received): PoseOut) {
        self.record(&Uplink::ExternalPose { position_m, quat_xyzw });
        let [x, y, z, w] = quat_xyzw;
        // Unit already (the flight's quaternion, cast): renormalising would change its bits.
        let q = UnitQuaternion::new_unchecked(Quaternion::new(w, x, y, z));
        if let Err(e) = link.send_external_pose(Vector3::from(position_m), q).await {
            tracing::debug!("{e}");
        } else if let Some(probe) = &self.config.probe {
            let latency = rpf_mocap::now().saturating_sub(received);
            probe.lock().unwrap_or_else(|p| p.into_inner()).push(latency);
        }
    }

    /// Sends what the session decided, in order, recording each packet; every action is
    /// tried, and the first failure is returned.
    async fn send(&self, link: &DroneLink, session: &mut LinkSession) -> Result<(), LinkError> {
        let mut first = Ok(());
        while let Some(action) = session.poll_action() {
            self.record(&uplink_of(&action));
            if let Err(e) = link.apply(action).await
                && first.is_ok()
            {
                first = Err(e);
            }
        }
        first
    }

    /// Carries out one command, bounded by [`COMMAND_TIMEOUT`]; a failure is logged (the
    /// mission's timeouts decide what it means).
    async fn run_command(&self, link: &DroneLink, session: &mut LinkSession, now: Duration, c: LinkCommand) {
        let run = self.command(link, session, now, c);
        match tokio::time::timeout(COMMAND_TIMEOUT, run).await {
            Ok(Ok(())) => {}
            Ok(Err(e)) => tracing::warn!("{e}"),
            Err(_) => tracing::warn!("{}: {c:?}: no answer within {COMMAND_TIMEOUT:?}", link.uri()),
        }
    }

    async fn command(
        &self,
        link: &DroneLink,
        session: &mut LinkSession,
        now: Duration,
        command: LinkCommand,
    ) -> Result<(), LinkError> {
        let bench = self.config.bench;
        // In bench mode the drone is never armed, taken off or landed: it reports as if.
        let mut drive = async |command: DroneCommand| -> Result<(), LinkError> {
            if bench {
                return Ok(());
            }
            session.handle_command(now, command);
            self.send(link, session).await
        };
        match command {
            LinkCommand::Mission(MissionCommand::Connect) => {}
            LinkCommand::Mission(MissionCommand::Configure) => {
                // The Kalman filter (2) fuses the external poses; the high-level commander
                // flies takeoffs and landings; the reset starts the filter at the mocap pose.
                link.set_param("stabilizer.estimator", 2u8).await?;
                link.set_param("commander.enHighLevel", 1u8).await?;
                link.set_param("kalman.resetEstimation", 1u8).await?;
                tokio::time::sleep(Duration::from_millis(100)).await;
                link.set_param("kalman.resetEstimation", 0u8).await?;
                self.report(LinkReport::Input(MissionInput::Configured));
            }
            LinkCommand::Mission(MissionCommand::Arm) => {
                drive(DroneCommand::Arm(true)).await?;
                self.report(LinkReport::Input(MissionInput::Armed));
            }
            LinkCommand::Mission(MissionCommand::Takeoff { height, duration }) => {
                drive(DroneCommand::TakeOff { height_m: height as f32, duration }).await?;
            }
            LinkCommand::Mission(MissionCommand::Land { .. }) if bench => {
                // No landing on the bench, but the setpoints end as in flight.
                session.hand_over();
                self.send(link, session).await?;
            }
            LinkCommand::Mission(MissionCommand::Land { duration }) => {
                drive(DroneCommand::Land { height_m: 0.0, duration }).await?;
            }
            LinkCommand::Mission(MissionCommand::Disarm) => {
                drive(DroneCommand::Arm(false)).await?;
                self.report(LinkReport::Input(MissionInput::Disarmed));
            }
            LinkCommand::EmergencyStop => {
                session.handle_command(now, DroneCommand::EmergencyStop);
                self.send(link, session).await?;
            }
        }
        Ok(())
    }
}

/// Time since `start`, `speed` times as fast. Exact at 1 (a float round trip can come out a
/// nanosecond short): on a dry run's simulated clock, a timer that woke at its deadline must
/// find the session's clock at it, or the session's timer is never due and the task spins at
/// that instant, which a paused clock never leaves.
fn session_time(start: Instant, speed: f64) -> Duration {
    if speed == 1.0 { start.elapsed() } else { start.elapsed().mul_f64(speed) }
}

async fn sleep_until(at: Option<Instant>) {
    match at {
        Some(at) => tokio::time::sleep_until(at).await,
        None => std::future::pending().await,
    }
}
