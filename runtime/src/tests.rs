//! The station loop in-process, on tokio's paused clock: what the runtime still decides is
//! where each of the flight's outputs goes (a radio's broadcast or a drone's own link, its
//! commands' channel, its setpoint), and that a run ends as the flight ends it (a signal,
//! the time limit), in virtual time.

use std::time::Duration;

use rpf_link::codec::{CrtpSetpoint, PackedPose};
use rpf_mocap::{BodyPose, PoseFrame};
use rpf_station::{Fleet, Flight, LinkCommand, MissionCommand, Planning};
use tokio::sync::{mpsc, oneshot, watch};

use crate::drone::{DroneHandle, PoseOut};
use crate::{Options, Poses, Signal, Station, StatusMode, StopSignal, broadcast, run};

/// The repository's default fleet: seven drones, three on radio 0 and four on radio 1.
fn fleet() -> (Fleet, String) {
    let text = include_str!("../../fleet.toml").to_owned();
    let fleet = rpf_station::check_str(&text, "fleet.toml").fleet.expect("the default fleet is valid");
    (fleet, text)
}

/// The planner tick of `fleet`, its policy loaded as the binary loads it (rpf-policy).
fn planning_of(fleet: &Fleet) -> Planning {
    let policy =
        rpf_policy::policy_for(fleet.planner.method, &fleet.planner.policy).expect("the policy loads");
    Planning::new(fleet, policy).expect("plans")
}

/// A clock on tokio's time, so that a paused test reads virtual time.
fn virtual_clock() -> rpf_mocap::Clock {
    let start = tokio::time::Instant::now();
    rpf_mocap::Clock::from_fn(move || Duration::from_secs(1_000) + start.elapsed())
}

fn options(fleet: Fleet, text: String, time_limit: Option<f64>) -> Options {
    Options {
        fleet,
        fleet_text: text,
        fleet_origin: "fleet.toml".into(),
        record: None,
        status: StatusMode::Quiet,
        bench: false,
        time_limit,
        latency: None,
        speed: 1.0,
        clock: virtual_clock(),
        simulated: None,
        panic_tasks: Vec::new(),
        live: None,
        stalls: Vec::new(),
    }
}

/// The test's ends of one drone's channels.
struct DroneEnds {
    commands: mpsc::UnboundedReceiver<LinkCommand>,
    setpoint: watch::Receiver<Option<CrtpSetpoint>>,
    pose: watch::Receiver<Option<PoseOut>>,
    _panic: oneshot::Receiver<()>,
}

fn drone_channels() -> (DroneHandle, DroneEnds) {
    let (commands, commands_rx) = mpsc::unbounded_channel();
    let (setpoint, setpoint_rx) = watch::channel(None);
    let (pose, pose_rx) = watch::channel(None);
    let (panic, panic_rx) = oneshot::channel();
    let handle = DroneHandle { commands, setpoint, pose, inject_panic: Some(panic) };
    (handle, DroneEnds { commands: commands_rx, setpoint: setpoint_rx, pose: pose_rx, _panic: panic_rx })
}

/// A station whose drones' and radio 0's channels end in the test, radio 0 broadcasting
/// and radio 1 not.
fn station() -> (Station, Vec<DroneEnds>, watch::Receiver<Vec<PackedPose>>) {
    let (fleet, text) = fleet();
    let options = options(fleet.clone(), text, None);
    let planning = planning_of(&fleet);
    let mut station = Station::start(&options, planning, None, vec![], vec![], None);
    station.flight = Flight::new(&fleet, planning_of(&fleet), 0.0).with_broadcasts(|r| r == 0);
    let (tx, radio0) = watch::channel(Vec::new());
    station.radios[0] = Some(broadcast::RadioPoses::new(tx));
    let mut ends = Vec::new();
    for slot in &mut station.drones {
        let (handle, end) = drone_channels();
        *slot = Some(handle);
        ends.push(end);
    }
    (station, ends, radio0)
}

/// A frame with every drone of the default fleet on its start, received at `received`.
fn frame_of_starts(fleet: &Fleet, received: Duration) -> PoseFrame {
    let bodies = fleet
        .drones
        .iter()
        .enumerate()
        .map(|(i, d)| {
            let (id, name) = rpf_station::flight::body_of(i, d);
            BodyPose {
                id,
                name: Some(name.into()),
                position: [d.start.x as f32, d.start.y as f32, 0.03],
                orientation: [0.0, 0.0, 0.0, 1.0],
                valid: true,
                mean_marker_error: 0.0,
            }
        })
        .collect();
    PoseFrame {
        frame_number: 1,
        timestamp: 0.0,
        mid_exposure: None,
        server_latency: None,
        received,
        models_changed: false,
        bodies,
    }
}

#[tokio::test(start_paused = true)]
async fn each_forward_goes_by_the_way_the_flight_chose() {
    let (mut station, ends, radio0) = station();
    let (fleet, _) = fleet();
    let received = Duration::from_millis(1_234);
    station.on_frame(0.0, frame_of_starts(&fleet, received));
    // Radio 0 broadcasts its three drones' poses as one set, by their addresses' last byte.
    let broadcast: Vec<u8> = radio0.borrow().iter().map(|p| p.id).collect();
    assert_eq!(broadcast, [1, 2, 3]);
    for (i, end) in ends.iter().enumerate() {
        let pose = *end.pose.borrow();
        if i < 3 {
            assert!(pose.is_none(), "drone {i} is broadcast to, not sent its pose alone");
        } else {
            let (position, _, stamp) = pose.unwrap_or_else(|| panic!("drone {i} was sent no pose"));
            let start = fleet.drones[i].start;
            assert_eq!(position, [start.x as f32, start.y as f32, 0.03]);
            assert_eq!(stamp, received, "the datagram's arrival, for the latency probe");
        }
    }
}

#[tokio::test(start_paused = true)]
async fn commands_and_setpoints_reach_their_drones() {
    let (mut station, mut ends, _radio0) = station();
    station.pump();
    for (i, end) in ends.iter_mut().enumerate() {
        assert_eq!(end.commands.try_recv().ok(), Some(LinkCommand::Mission(MissionCommand::Connect)), "{i}");
    }
    // No drone is flying: the tick streams nothing.
    station.on_tick(0.1).await;
    assert!(ends.iter().all(|e| e.setpoint.borrow().is_none()));
    // The emergency stop the flight decides on a second signal goes to the connected drones
    // only: here none has connected.
    station.on_signal(0.2, StopSignal::Interrupt);
    station.on_signal(0.3, StopSignal::Interrupt);
    assert!(station.flight.emergency());
    assert!(ends.iter_mut().all(|e| e.commands.try_recv().is_err()), "nothing to stop before a link");
}

#[tokio::test(start_paused = true)]
async fn a_signal_ends_the_run_and_names_itself() {
    let (fleet, text) = fleet();
    let planning = planning_of(&fleet);
    let (tx, signals) = mpsc::unbounded_channel();
    tx.send(Signal::Stop(StopSignal::Terminate)).expect("open");
    let n = fleet.drones.len();
    let options = options(fleet, text, None);
    let outcome = run(options, planning, Poses::Onboard, (0..n).map(|_| None).collect(), vec![], signals)
        .await
        .expect("runs");
    assert_eq!(outcome.signal, Some(StopSignal::Terminate));
    assert!(outcome.stopped && !outcome.emergency && outcome.on_the_ground);
}

#[tokio::test(start_paused = true)]
async fn the_time_limit_ends_the_run_in_virtual_time() {
    let (fleet, text) = fleet();
    let planning = planning_of(&fleet);
    let (_tx, signals) = mpsc::unbounded_channel();
    let n = fleet.drones.len();
    let started = tokio::time::Instant::now();
    let options = options(fleet, text, Some(2.0));
    let outcome = run(options, planning, Poses::Onboard, (0..n).map(|_| None).collect(), vec![], signals)
        .await
        .expect("runs");
    let took = started.elapsed().as_secs_f64();
    assert!((1.9..2.5).contains(&took), "ended after {took} s of virtual time");
    assert_eq!(outcome.signal, None);
    assert!(!outcome.stopped, "a time limit is no operator's stop");
    assert!(outcome.on_the_ground && !outcome.emergency);
    assert!(outcome.summary.duration_s > 1.5, "{}", outcome.summary.duration_s);
}
