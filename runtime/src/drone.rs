//! One task per drone: it owns the drone's `DroneLink` and carries out, in order, the
//! link commands the flight issues, streams the latest setpoint and external pose (latest
//! value wins: a watch channel holds one value, so a slow radio skips stale ones instead of
//! queueing them), and reports link results, battery samples and a lost link.
//!
//! A task that panics (a bug here or in crazyflie-lib) is caught by the supervisor
//! [`spawn`] wraps it in: the panic is logged as that drone's fault, with its message, and
//! reported to the flight as a lost link (docs/failsafes.md, "drone task panics").

use std::future::Future;
use std::pin::Pin;
use std::time::Duration;

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use rpf_link::client::{PoseStream, TelemetryStream};
use rpf_link::codec::{CrtpSetpoint, HighLevel, SupervisorCommand, Uplink};
use rpf_link::session::{DroneCommand, Session, SessionAction, SessionConfig, SessionEvent};
use rpf_link::{ConnectError, DroneLink, LinkError};
use rpf_station::{
    DroneStatus, LinkCommand, LinkReport, MissionCommand, MissionInput, OnboardPose, SupervisorState, Vec3,
};
use tokio::sync::{mpsc, oneshot, watch};
use tokio::time::Instant;

use super::record::{Record, RecordTx};

/// Bound on one link command (a param write, an arming request) that waits for an answer;
/// the mission's own timeouts decide what a failure means.
const COMMAND_TIMEOUT: Duration = Duration::from_secs(5);

/// Opens a drone's link when its mission says so.
pub type Connector =
    Box<dyn FnOnce() -> Pin<Box<dyn Future<Output = Result<DroneLink, ConnectError>> + Send>> + Send>;

/// A pose for the drone's estimator as CRTP carries it (metres and `[x, y, z, w]`, `f32`:
/// `rpf_station::hops::crtp_pose`), with the receive time (UNIX epoch) of the NatNet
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
    let DroneConfig { index, connect, telemetry, link_lost, bench, unicast_poses, pose_log, probe, name } =
        config;
    let settings =
        Settings { index, name: name.clone(), telemetry, link_lost, bench, unicast_poses, pose_log, probe };
    let supervisor = reports.clone();
    let task = Task {
        config: settings,
        commands: commands_rx,
        setpoint: setpoint_rx,
        pose: pose_rx,
        inject_panic: Some(panic_rx),
        reports,
        records,
    };
    let inner = tokio::spawn(task.run(connect));
    let join = tokio::spawn(supervise(index, name, inner, supervisor));
    (DroneHandle { commands, setpoint, pose, inject_panic: Some(inject_panic) }, join)
}

/// Waits for drone `index`'s task; if it panicked, logs the panic as that drone's fault and
/// reports it ([`Report::Panicked`]); the station takes that as a lost link (in the air:
/// `LinkLost`, the others fly on; on the ground: refused). The task's link was dropped
/// with it, so the drone hears no more setpoints: its firmware's watchdog takes over, as
/// for any lost link (docs/failsafes.md).
async fn supervise(
    index: usize,
    name: String,
    task: tokio::task::JoinHandle<()>,
    reports: mpsc::UnboundedSender<(usize, Report)>,
) {
    let Err(error) = task.await else { return };
    if !error.is_panic() {
        // Cancelled: the runtime is shutting down.
        return;
    }
    let panic = error.into_panic();
    let message = panic
        .downcast_ref::<String>()
        .map(String::as_str)
        .or_else(|| panic.downcast_ref::<&str>().copied())
        .unwrap_or("(no message)");
    tracing::error!("{name}: drone task panicked: {message}; its link counts as lost");
    let _ = reports.send((index, Report::Panicked(message.to_owned())));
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
}

struct Task {
    config: Settings,
    commands: mpsc::UnboundedReceiver<LinkCommand>,
    setpoint: watch::Receiver<Option<CrtpSetpoint>>,
    pose: watch::Receiver<Option<PoseOut>>,
    inject_panic: Option<oneshot::Receiver<()>>,
    reports: mpsc::UnboundedSender<(usize, Report)>,
    records: Option<RecordTx>,
}

impl Task {
    fn report(&self, report: LinkReport) {
        // The station has ended if nobody listens.
        let _ = self.reports.send((self.config.index, Report::Link(report)));
    }

    fn record(&self, packet: &Uplink) {
        if let Some(tx) = &self.records {
            let mut bytes = Vec::with_capacity(32);
            packet.encode(&mut bytes);
            tx.send(Record::Crtp { drone: self.config.index, bytes });
        }
    }

    async fn run(mut self, connect: Connector) {
        // The first command is always Connect; anything else before it means the mission
        // was cancelled.
        match self.commands.recv().await {
            Some(LinkCommand::Mission(MissionCommand::Connect)) => {}
            _ => return,
        }
        let link = match connect().await {
            Ok(link) => link,
            Err(e) => {
                tracing::warn!("{e}");
                self.report(LinkReport::Input(MissionInput::LinkLost));
                return;
            }
        };
        let reason = match self.start_logs(&link).await {
            Some((telemetry, poses)) => {
                self.report(LinkReport::Input(MissionInput::Connected));
                self.fly(&link, &telemetry, poses.as_ref()).await
            }
            None => {
                self.report(LinkReport::Input(MissionInput::NoTelemetry));
                None
            }
        };
        if let Some(reason) = reason {
            tracing::warn!("{}: link lost: {reason}", link.uri());
            self.report(LinkReport::Input(MissionInput::LinkLost));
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
    /// driver around rpf-link's [`Session`], which owns the firmware's rules (the hand-over
    /// before a high-level command, no setpoint after it, the link-silence timer). Events
    /// in (commands, setpoints, samples, the session's deadline), the session's actions out.
    async fn fly(
        &mut self,
        link: &DroneLink,
        telemetry: &TelemetryStream<'_>,
        poses: Option<&PoseStream<'_>>,
    ) -> Option<String> {
        let mut inject_panic = self.inject_panic.take();
        let start = Instant::now();
        let now = move || start.elapsed();
        let config =
            SessionConfig { keepalive: None, lost_after: self.config.link_lost, ..SessionConfig::default() };
        let mut session = Session::new(config, now());
        let mut quality_at = Instant::now();
        loop {
            let wake = session.poll_timeout().map(|d| start + d);
            tokio::select! {
                biased;
                reason = link.disconnected() => return Some(reason),
                command = self.commands.recv() => match command {
                    None => return None,
                    Some(c) => {
                        let run = self.command(link, &mut session, now(), c);
                        match tokio::time::timeout(COMMAND_TIMEOUT, run).await {
                            Ok(Ok(())) => {}
                            Ok(Err(e)) => tracing::warn!("{e}"),
                            Err(_) => tracing::warn!("{}: {c:?}: no answer within {COMMAND_TIMEOUT:?}", link.uri()),
                        }
                    }
                },
                changed = self.setpoint.changed(), if !session.handed_over() => {
                    if changed.is_err() { return None; }
                    let setpoint = *self.setpoint.borrow_and_update();
                    if let Some(s) = setpoint {
                        session.handle_command(now(), DroneCommand::Setpoint(s));
                        if let Err(e) = self.send(link, &mut session).await {
                            tracing::debug!("{e}");
                        }
                    }
                },
                changed = self.pose.changed(), if self.config.unicast_poses => {
                    if changed.is_err() { return None; }
                    let pose = *self.pose.borrow_and_update();
                    if let Some(pose) = pose {
                        self.forward_pose(link, pose).await;
                    }
                },
                sample = telemetry.next() => {
                    match sample {
                        Ok(s) => {
                            session.handle_telemetry(now(), &s);
                            self.report(LinkReport::Status(status(&s)));
                        }
                        // A malformed sample is dropped like a missing one: it does not
                        // restart the silence timer.
                        Err(e @ LinkError::Malformed { .. }) => tracing::warn!("{e}"),
                        Err(_) => {}
                    }
                    // Battery and lock are the flight's to judge (from the status above).
                    while session.poll_event().is_some() {}
                    if quality_at.elapsed() >= Duration::from_millis(500) {
                        quality_at = Instant::now();
                        if let Some(q) = link.link_statistics().await.link_quality {
                            self.report(LinkReport::Quality(f64::from(q)));
                        }
                    }
                },
                Some(pose) = async { Some(poses?.next().await) }, if poses.is_some() => match pose {
                    Ok(p) => {
                        session.heard(now());
                        let pose = OnboardPose { position: p.position_m, yaw: p.yaw_rad };
                        self.report(LinkReport::Pose(pose));
                    }
                    // A malformed or missing sample is no pose: the stored one ages into the
                    // stale and lost failsafes.
                    Err(e @ LinkError::Malformed { .. }) => tracing::warn!("{e}"),
                    Err(_) => {}
                },
                () = sleep_until(wake) => {
                    session.handle_timeout(now());
                    while let Some(event) = session.poll_event() {
                        if matches!(event, SessionEvent::Lost { .. }) {
                            return Some(format!("no telemetry for {:?}", self.config.link_lost));
                        }
                    }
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
    async fn send(&self, link: &DroneLink, session: &mut Session) -> Result<(), LinkError> {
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

    async fn command(
        &self,
        link: &DroneLink,
        session: &mut Session,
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

/// The packet a session action sends, as the recording keeps it (the bytes crazyflie-lib
/// puts on the link for the same call).
fn uplink_of(action: &SessionAction) -> Uplink {
    match *action {
        SessionAction::NotifySetpointStop => Uplink::NotifySetpointsStop { remain_valid_ms: 0 },
        SessionAction::Keepalive => Uplink::Supervisor(SupervisorCommand::EmergencyStopWatchdog),
        SessionAction::Command(command) => match command {
            DroneCommand::Setpoint(s) => Uplink::Setpoint(s),
            DroneCommand::TakeOff { height_m, duration } => Uplink::HighLevel(HighLevel::Takeoff {
                group_mask: 0,
                height_m,
                yaw_rad: 0.0,
                use_current_yaw: true,
                duration_s: duration.as_secs_f32(),
            }),
            DroneCommand::Land { height_m, duration } => Uplink::HighLevel(HighLevel::Land {
                group_mask: 0,
                height_m,
                yaw_rad: 0.0,
                use_current_yaw: true,
                duration_s: duration.as_secs_f32(),
            }),
            DroneCommand::GoTo { position_m, yaw_rad, duration } => Uplink::HighLevel(HighLevel::GoTo {
                group_mask: 0,
                relative: false,
                linear: false,
                position_m,
                yaw_rad,
                duration_s: duration.as_secs_f32(),
            }),
            DroneCommand::Arm(arm) => Uplink::Supervisor(SupervisorCommand::Arm { arm }),
            DroneCommand::EmergencyStop => Uplink::Supervisor(SupervisorCommand::EmergencyStop),
        },
    }
}

async fn sleep_until(at: Option<Instant>) {
    match at {
        Some(at) => tokio::time::sleep_until(at).await,
        None => std::future::pending().await,
    }
}

/// A link telemetry sample as the station reads it.
fn status(s: &rpf_link::Telemetry) -> DroneStatus {
    let supervisor = s.supervisor();
    let [x, y, z] = s.estimate_m.map(f64::from);
    DroneStatus {
        battery_v: f64::from(s.battery_v),
        estimate: Vec3::new(x, y, z),
        position_variance_m2: s.position_variance_m2.map(f64::from),
        supervisor: SupervisorState {
            can_be_armed: supervisor.can_be_armed,
            tumbled: supervisor.tumbled,
            locked: supervisor.locked,
            crashed: supervisor.crashed,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn a_panicking_task_is_reported_as_a_lost_link() {
        let (tx, mut rx) = mpsc::unbounded_channel();
        let task = tokio::spawn(async { panic!("{INJECTED_PANIC}") });
        supervise(3, "cf4".into(), task, tx.clone()).await;
        assert_eq!(rx.try_recv(), Ok((3, Report::Panicked(INJECTED_PANIC.to_owned()))));
        // A panic without a message is caught too.
        let task = tokio::spawn(async { std::panic::panic_any(7_u32) });
        supervise(1, "cf2".into(), task, tx.clone()).await;
        assert_eq!(rx.try_recv(), Ok((1, Report::Panicked("(no message)".to_owned()))));
        // A task that ends, or is cancelled at shutdown, reports nothing.
        supervise(3, "cf4".into(), tokio::spawn(async {}), tx.clone()).await;
        let pending = tokio::spawn(std::future::pending::<()>());
        pending.abort();
        supervise(3, "cf4".into(), pending, tx).await;
        assert!(rx.try_recv().is_err());
    }
}
