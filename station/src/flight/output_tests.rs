//! The flight's one output call, and the decisions that used to sit in the runtime: the
//! time limit, the operator's signals, which way a pose goes, the flight's own log.

use super::tests::{Ideal, lanes};
use super::*;
use crate::mission::MissionCommand;

fn flying(f: &mut Ideal) {
    while f.phases() != vec![Phase::Flying; 3] {
        f.step();
        assert!(f.now < 30.0, "never flying: {:?}", f.phases());
    }
    f.events();
}

/// The unit tests' fleet flown by the flight `build` makes of it.
fn built(build: impl FnOnce(Flight) -> Flight) -> Ideal {
    let mut f = Ideal::new(&lanes());
    let mut fleet = crate::check_str(&lanes(), "t.toml").fleet.expect("valid");
    fleet.planner.lookahead_s = 0.0;
    f.flight = build(Flight::new(&fleet, Planning::new(&fleet, None).expect("apf"), 0.0));
    f
}

fn bodies(f: &Ideal) -> Vec<BodySample<'static>> {
    const NAMES: [&str; 3] = ["cf1", "cf2", "cf3"];
    f.at.iter()
        .enumerate()
        .map(|(i, p)| BodySample {
            id: i as i32 + 1,
            name: Some(NAMES[i]),
            position: [p.x as f32, p.y as f32, p.z as f32],
            orientation: [0.0, 0.0, 0.0, 1.0],
            valid: true,
        })
        .collect()
}

/// The place of an output in the fixed order of one input's outputs.
fn rank(o: &FlightOutput) -> u8 {
    match o {
        FlightOutput::Forward(_) => 0,
        FlightOutput::Setpoint { .. } => 1,
        FlightOutput::Gains { .. } => 2,
        FlightOutput::Command { .. } => 3,
        FlightOutput::Event { .. } => 4,
    }
}

#[test]
fn one_call_yields_forwards_then_setpoints_then_commands_then_events() {
    let mut f = Ideal::new(&lanes());
    flying(&mut f);
    let t = f.now + 0.1;
    f.flight.command(t, OperatorCommand::Land { drone: 0 }).expect("taken");
    f.flight.tick(t);
    let frame = bodies(&f);
    f.flight.handle_frame(t, frame);
    let out: Vec<FlightOutput> = std::iter::from_fn(|| f.flight.poll_output()).collect();
    assert!(out.windows(2).all(|w| rank(&w[0]) <= rank(&w[1])), "{out:#?}");
    let forwarded: Vec<usize> = out
        .iter()
        .filter_map(|o| if let FlightOutput::Forward(f) = o { Some(f.drone) } else { None })
        .collect();
    assert_eq!(forwarded, [0, 1, 2]);
    let streamed: Vec<usize> = out
        .iter()
        .filter_map(|o| {
            if let FlightOutput::Setpoint { drone, time, .. } = o { Some((*drone, *time)) } else { None }
        })
        .inspect(|(_, time)| assert_eq!(*time, t))
        .map(|(d, _)| d)
        .collect();
    assert_eq!(streamed, [1, 2], "the landing drone streams no setpoint");
    assert!(out.contains(&FlightOutput::Command {
        drone: 0,
        command: LinkCommand::Mission(MissionCommand::Land { duration: land_duration(&out) })
    }));
    assert!(out.contains(&FlightOutput::Event {
        time: t,
        event: FlightEvent::Command(OperatorCommand::Land { drone: 0 })
    }));
    assert!(f.flight.poll_output().is_none(), "drained");
    assert!(!f.flight.stopped_by_operator(), "landing one drone is no stop");
}

fn land_duration(out: &[FlightOutput]) -> std::time::Duration {
    out.iter()
        .find_map(|o| match o {
            FlightOutput::Command {
                command: LinkCommand::Mission(MissionCommand::Land { duration }),
                ..
            } => Some(*duration),
            _ => None,
        })
        .expect("a land command")
}

#[test]
fn the_time_limit_lands_every_drone_once_at_the_first_tick_past_it() {
    let mut f = built(|flight| flight.with_time_limit(Some(6.0)));
    let mut log = vec![];
    while !f.flight.finished() {
        f.step();
        log.extend(std::iter::from_fn(|| f.flight.poll_event()));
        assert!(f.now < 30.0, "never ends: {:?}", f.phases());
    }
    let at: Vec<usize> = log
        .iter()
        .enumerate()
        .filter(|(_, (_, e))| matches!(e, FlightEvent::TimeLimit { .. }))
        .map(|(k, _)| k)
        .collect();
    assert_eq!(at.len(), 1, "{log:?}");
    let (t, limit) = log[at[0]];
    assert_eq!(limit, FlightEvent::TimeLimit { limit_s: 6.0 });
    assert!((6.0..6.1 + 1e-9).contains(&t), "at {t}");
    assert_eq!(log[at[0] + 1], (t, FlightEvent::Stop), "the stop follows its reason");
    assert!(f.flight.stopping() && !f.flight.emergency() && !f.flight.stopped_by_operator());
    // Told, not logged; the stop is logged, not told (its reason was).
    assert!(limit.told() && !limit.logged() && !FlightEvent::Stop.told() && FlightEvent::Stop.logged());
    assert_eq!(limit.text(&[]), "time limit of 6 s reached: landing all");
}

#[test]
fn the_first_signal_lands_every_drone_and_the_next_is_the_emergency_stop() {
    let mut f = Ideal::new(&lanes());
    flying(&mut f);
    let t = f.now;
    f.flight.handle_signal(t, StopSignal::Terminate);
    assert_eq!(f.flight.stopped_by(), Some(StopSignal::Terminate));
    assert!(f.flight.stopping() && !f.flight.emergency() && f.flight.stopped_by_operator());
    let events = f.events();
    assert_eq!(
        events[..2],
        [FlightEvent::Signal { signal: StopSignal::Terminate, emergency: false }, FlightEvent::Stop]
    );
    assert!(
        events[0].text(&[]).starts_with("stop: landing every drone (SIGTERM;"),
        "{}",
        events[0].text(&[])
    );
    while f.flight.poll_command().is_some() {}
    f.flight.handle_signal(t + 0.1, StopSignal::Interrupt);
    assert_eq!(f.flight.stopped_by(), Some(StopSignal::Terminate), "the first names the stop");
    let out: Vec<FlightOutput> = std::iter::from_fn(|| f.flight.poll_output()).collect();
    let stops =
        out.iter().filter(|o| matches!(o, FlightOutput::Command { command: LinkCommand::EmergencyStop, .. }));
    assert_eq!(stops.count(), 3);
    let events: Vec<FlightEvent> = out
        .iter()
        .filter_map(|o| if let FlightOutput::Event { event, .. } = o { Some(*event) } else { None })
        .collect();
    let second = FlightEvent::Signal { signal: StopSignal::Interrupt, emergency: true };
    assert_eq!(events, [second, FlightEvent::EmergencyStop]);
    assert!(second.warning() && second.told() && !second.logged());
    // Nothing streams after an emergency stop.
    f.flight.tick(t + 0.2);
    assert!(
        std::iter::from_fn(|| f.flight.poll_output()).all(|o| !matches!(o, FlightOutput::Setpoint { .. })),
        "a setpoint after the emergency stop"
    );
}

#[test]
fn a_pose_goes_by_its_radios_broadcast_or_on_the_drones_own_link() {
    // cf1 and cf2 fly on radio 0, cf3 on radio 1; only radio 0 broadcasts.
    let f = built(|flight| flight.with_broadcasts(|r| r == 0));
    let via: Vec<_> = (0..3).map(|i| f.flight.forwards_via(i)).collect();
    assert_eq!(
        via,
        [Some(Via::Broadcast { radio: 0 }), Some(Via::Broadcast { radio: 0 }), Some(Via::Unicast)]
    );
    let unicast = built(|flight| flight);
    assert!(
        (0..3).all(|i| unicast.flight.forwards_via(i) == Some(Via::Unicast)),
        "no broadcaster: one by one"
    );
    let onboard = lanes().replace("[mocap]\n", "[mocap]\nsource = \"onboard\"\n");
    let onboard = onboard.lines().filter(|l| !l.starts_with("server")).collect::<Vec<_>>().join("\n");
    let f = Ideal::new(&onboard);
    assert!(
        (0..3).all(|i| f.flight.forwards_via(i).is_none()),
        "a fleet positioned on board is sent no pose"
    );
}

#[test]
fn a_drones_body_is_found_by_the_name_or_id_it_is_recorded_under() {
    let text = lanes().replacen("name = \"cf2\"", "name = \"cf2\"\nrigid_body = 7", 1);
    let fleet = crate::check_str(&text, "t.toml").fleet.expect("valid");
    let flight = Flight::new(&fleet, Planning::new(&fleet, None).expect("apf"), 0.0);
    for (i, d) in fleet.drones.iter().enumerate() {
        let (id, name) = body_of(i, d);
        assert_eq!(flight.drone_of(id, Some(&name)), Some(i), "{id} {name}");
    }
    assert_eq!(body_of(1, &fleet.drones[1]), (7, "cf2".to_owned()));
}

#[test]
fn the_flight_keeps_its_own_log_and_summary() {
    let mut f = Ideal::new(&lanes());
    flying(&mut f);
    for _ in 0..10 {
        f.step();
    }
    f.flight.command(f.now, OperatorCommand::LandAll).expect("taken");
    while !f.flight.finished() {
        f.step();
        f.events();
        assert!(f.now < 60.0, "never ends: {:?}", f.phases());
    }
    assert!(f.flight.stopped_by_operator(), "landing all is the operator's stop");
    let summary = f.flight.summary();
    assert_eq!(summary.landed, 3, "{summary:?}");
    assert!(
        summary.duration_s > 5.0 && summary.mean_flying_distance_m.is_some_and(|d| d > 0.1),
        "{summary:?}"
    );
    assert!(f.flight.log().trajectory(0).len() > 10);
}
