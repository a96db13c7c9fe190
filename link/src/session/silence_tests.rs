//! A silent link, in virtual time: when the firmware can no longer be caught, and the
//! landing sent again when the drone is heard (docs/failsafes.md, "Link silent in flight").

use super::tests::{drain, ms, sample};
use super::*;

const FLYING: u16 = supervisor_bits::IS_FLYING;
const LOCKED: u16 = supervisor_bits::IS_LOCKED;
const HOLD: CrtpSetpoint = CrtpSetpoint::Position { position_m: [0.0, 0.0, 1.0], yaw_deg: 0.0 };
const LAND: DroneCommand = DroneCommand::Land { height_m: 0.0, duration: Duration::from_secs(2) };

#[test]
fn a_silent_drone_is_unreachable_two_seconds_after_the_last_setpoint_that_could_reach_it() {
    let config = LinkConfig { lost_after: ms(500), ..LinkConfig::default() };
    let mut s = LinkSession::new(config, ms(0));
    s.handle_telemetry(ms(1000), &sample(4.0, FLYING));
    s.handle_command(ms(1050), DroneCommand::Setpoint(HOLD));
    s.handle_command(ms(1150), DroneCommand::Setpoint(HOLD));
    assert_eq!(s.reachable_until(), None, "heard: no window yet");
    s.handle_timeout(ms(1501));
    assert_eq!(s.poll_event(), Some(SessionEvent::Lost { last_heard: ms(1000) }));
    assert!(s.silent());
    // Sent after the silence was declared: no evidence it reaches the drone.
    s.handle_command(ms(1550), DroneCommand::Setpoint(HOLD));
    assert_eq!(s.reachable_until(), Some(ms(3150)), "the watchdog from the last setpoint before");
    assert_eq!(s.poll_timeout(), Some(ms(3151)));
    s.handle_timeout(ms(3150));
    assert_eq!(s.poll_event(), None, "exactly at the watchdog it may still be caught");
    s.handle_timeout(ms(3151));
    assert_eq!(s.poll_event(), Some(SessionEvent::Unreachable { last_heard: ms(1000) }));
    s.handle_timeout(ms(9000));
    assert_eq!(s.poll_event(), None, "raised once");
    assert_eq!(s.poll_timeout(), None);
    // Heard again, even this late: found, and the next silence has its own window.
    s.handle_telemetry(ms(9000), &sample(4.0, LOCKED));
    assert_eq!(s.poll_event(), Some(SessionEvent::Found));
    assert_eq!(s.poll_event(), Some(SessionEvent::Locked));
    assert!(!s.silent());
}

#[test]
fn a_drone_never_streamed_has_the_watchdog_from_its_last_sample() {
    let config = LinkConfig { lost_after: ms(500), ..LinkConfig::default() };
    let mut s = LinkSession::new(config, ms(0));
    s.handle_command(ms(0), DroneCommand::TakeOff { height_m: 1.0, duration: Duration::from_secs(2) });
    s.handle_telemetry(ms(800), &sample(4.0, FLYING | supervisor_bits::HL_CONTROL_ACTIVE));
    s.handle_timeout(ms(1400));
    assert_eq!(s.poll_event(), Some(SessionEvent::Lost { last_heard: ms(800) }));
    assert_eq!(s.reachable_until(), Some(ms(2800)));
    // A link that dies declares the silence at once, with the same window.
    let mut s = LinkSession::new(config, ms(0));
    s.handle_telemetry(ms(800), &sample(4.0, FLYING));
    s.link_down();
    assert_eq!(s.poll_event(), Some(SessionEvent::Lost { last_heard: ms(800) }));
    assert_eq!(s.reachable_until(), Some(ms(2800)));
    s.link_down();
    assert_eq!(s.poll_event(), None, "once");
}

#[test]
fn a_landing_lost_in_the_silence_is_sent_again_when_the_drone_is_heard_unless_it_flies_it() {
    let config = LinkConfig { lost_after: ms(500), ..LinkConfig::default() };
    let mut s = LinkSession::new(config, ms(0));
    s.handle_command(ms(0), DroneCommand::Setpoint(HOLD));
    s.handle_telemetry(ms(0), &sample(4.0, FLYING));
    s.handle_timeout(ms(501));
    assert!(matches!(s.poll_event(), Some(SessionEvent::Lost { .. })));
    s.handle_command(ms(510), LAND);
    let sent = drain(&mut s);
    assert_eq!(sent[1..], [SessionAction::NotifySetpointStop, SessionAction::Command(LAND)]);
    // Back, still on the streamed commander (levelled out): the landing never arrived.
    s.handle_telemetry(ms(1200), &sample(4.0, FLYING));
    assert_eq!(drain(&mut s), [SessionAction::NotifySetpointStop, SessionAction::Command(LAND)]);
    assert_eq!(s.poll_event(), Some(SessionEvent::Found));
    // Later samples send nothing more.
    s.handle_telemetry(ms(1300), &sample(4.0, FLYING));
    assert!(drain(&mut s).is_empty());
    // A second silence, after which the high-level commander flies it: nothing to send.
    s.handle_timeout(ms(1801));
    s.handle_telemetry(ms(2500), &sample(4.0, FLYING | supervisor_bits::HL_CONTROL_ACTIVE));
    assert!(drain(&mut s).is_empty(), "the landing got through");
    // Nor to a drone that is down.
    s.handle_timeout(ms(3001));
    s.handle_telemetry(ms(3500), &sample(4.0, 0));
    assert!(drain(&mut s).is_empty());
    // A new link: the landing goes out again at once.
    s.reconnected();
    assert_eq!(drain(&mut s), [SessionAction::NotifySetpointStop, SessionAction::Command(LAND)]);
    // A take-off clears it.
    s.handle_command(ms(4000), DroneCommand::TakeOff { height_m: 1.0, duration: Duration::from_secs(2) });
    drain(&mut s);
    s.reconnected();
    assert!(drain(&mut s).is_empty());
}

#[test]
fn every_deadline_the_session_gives_is_one_its_timeout_handling_moves_on() {
    // Woken at each deadline it names, the session must act on it: a deadline that
    // `handle_timeout` leaves where it was wakes its task again at once, which on a paused
    // (simulated) clock is a task that never lets time pass.
    let config = LinkConfig { lost_after: ms(500), keepalive: Some(ms(300)), ..LinkConfig::default() };
    let mut s = LinkSession::new(config, ms(0));
    s.handle_telemetry(ms(1000), &sample(4.0, FLYING));
    s.handle_command(ms(1050), DroneCommand::Setpoint(HOLD));
    let mut woke = Vec::new();
    while let Some(due) = s.poll_timeout() {
        assert!(woke.len() < 100, "still waking at {woke:?}");
        s.handle_timeout(due);
        drain(&mut s);
        while s.poll_event().is_some() {}
        if s.poll_timeout() == Some(due) {
            panic!("the deadline {due:?} did not move on after handle_timeout({due:?})");
        }
        woke.push(due);
        if due > ms(5000) {
            break;
        }
    }
    assert!(s.silent(), "the silence was judged on the way: {woke:?}");
}
