use super::*;

const SERVERINFO: &[u8] = include_bytes!("../../tests/fixtures/natnet-motive21/serverinfo_packet_v3.bin");
const MODELDEF: &[u8] = include_bytes!("../../tests/fixtures/natnet-motive21/modeldef_packet_v3.bin");
const FRAME: &[u8] = include_bytes!("../../tests/fixtures/natnet-motive21/mocapframe_packet_v3.bin");

fn server() -> SocketAddr {
    "10.0.0.1:1510".parse().unwrap()
}

fn data_port() -> SocketAddr {
    "10.0.0.1:1511".parse().unwrap()
}

fn ms(n: u64) -> Duration {
    Duration::from_millis(n)
}

/// The real Motive frame with its number (the i32 after the header) set to `n`.
fn frame(n: i32) -> Vec<u8> {
    let mut f = FRAME.to_vec();
    f[4..8].copy_from_slice(&n.to_le_bytes());
    f
}

fn connected(mode: Mode) -> NatNetSession {
    let mut s = NatNetSession::new(NatNetConfig::new(server(), mode));
    s.handle_timeout(Duration::ZERO);
    assert_eq!(
        s.handle_datagram_on(ms(0), Inbound::Command, server(), SERVERINFO).unwrap(),
        DatagramVerdict::Accepted
    );
    assert!(matches!(s.poll_event(), Some(Event::Connected(_))));
    s
}

fn frames(s: &mut NatNetSession) -> Vec<i32> {
    std::iter::from_fn(|| s.poll_event())
        .filter_map(|e| match e {
            Event::Frame(f) => Some(f.frame_number),
            _ => None,
        })
        .collect()
}

#[test]
fn serverinfo_only_from_the_command_port_on_the_command_socket() {
    let mut s = NatNetSession::new(NatNetConfig::new(server(), Mode::Multicast));
    let untrusted = DatagramVerdict::Dropped(DropReason::Untrusted);
    // Motive's address, its data port: not a command response.
    assert_eq!(s.handle_datagram_on(ms(0), Inbound::Command, data_port(), SERVERINFO).unwrap(), untrusted);
    // The right address, but on the multicast data socket.
    assert_eq!(s.handle_datagram_on(ms(0), Inbound::Data, server(), SERVERINFO).unwrap(), untrusted);
    // The path-blind entry point still checks the port.
    s.handle_datagram(ms(0), "10.0.0.1:40000".parse().unwrap(), SERVERINFO).unwrap();
    assert!(s.server_info().is_none() && s.poll_event().is_none());
    assert_eq!((s.counters().untrusted, s.counters().foreign), (3, 0));
    // Another host altogether is foreign.
    let other = "10.0.0.2:1510".parse().unwrap();
    let foreign = DatagramVerdict::Dropped(DropReason::Foreign);
    assert_eq!(s.handle_datagram_on(ms(0), Inbound::Command, other, SERVERINFO).unwrap(), foreign);
    assert_eq!(s.counters().foreign, 1);
    // Frames before any SERVERINFO are early, whatever the path.
    assert_eq!(
        s.handle_datagram_on(ms(0), Inbound::Data, data_port(), &frame(1)).unwrap(),
        DatagramVerdict::Dropped(DropReason::Early)
    );
    assert_eq!(
        s.handle_datagram_on(ms(1), Inbound::Command, server(), SERVERINFO).unwrap(),
        DatagramVerdict::Accepted
    );
    assert!(s.server_info().is_some());
    // MODELDEF (a response) is held to the same rule.
    assert_eq!(s.handle_datagram_on(ms(2), Inbound::Command, data_port(), MODELDEF).unwrap(), untrusted);
    assert!(s.names().is_empty());
    s.handle_datagram_on(ms(2), Inbound::Command, server(), MODELDEF).unwrap();
    assert_eq!(s.names().len(), 1);
}

#[test]
fn frames_only_on_the_configured_data_path() {
    let untrusted = DatagramVerdict::Dropped(DropReason::Untrusted);
    let mut s = connected(Mode::Multicast);
    assert_eq!(s.handle_datagram_on(ms(1), Inbound::Command, data_port(), &frame(1)).unwrap(), untrusted);
    assert_eq!(
        s.handle_datagram_on(ms(1), Inbound::Data, data_port(), &frame(1)).unwrap(),
        DatagramVerdict::Accepted
    );
    assert_eq!(frames(&mut s), [1]);

    let mut s = connected(Mode::Unicast);
    assert_eq!(s.handle_datagram_on(ms(1), Inbound::Data, data_port(), &frame(1)).unwrap(), untrusted);
    assert_eq!(
        s.handle_datagram_on(ms(1), Inbound::Command, data_port(), &frame(1)).unwrap(),
        DatagramVerdict::Accepted
    );
    assert_eq!(s.counters().untrusted, 1);

    let mut config = NatNetConfig::new(server(), Mode::Unicast);
    config.frame_port = Some(1511);
    let mut s = NatNetSession::new(config);
    s.handle_datagram_on(ms(0), Inbound::Command, server(), SERVERINFO).unwrap();
    let elsewhere = "10.0.0.1:50000".parse().unwrap();
    assert_eq!(s.handle_datagram_on(ms(1), Inbound::Command, elsewhere, &frame(1)).unwrap(), untrusted);
    assert_eq!(
        s.handle_datagram_on(ms(1), Inbound::Command, data_port(), &frame(1)).unwrap(),
        DatagramVerdict::Accepted
    );
}

#[test]
fn a_duplicate_frame_is_dropped_and_counted() {
    let mut s = connected(Mode::Multicast);
    for (t, n) in [(10, 100), (10, 100), (18, 101), (19, 101), (19, 101), (26, 102)] {
        s.handle_datagram_on(ms(t), Inbound::Data, data_port(), &frame(n)).unwrap();
    }
    assert_eq!(frames(&mut s), [100, 101, 102]);
    let c = s.counters();
    assert_eq!((c.frames, c.duplicates, c.older, c.resyncs), (3, 3, 0, 0));
    assert_eq!((s.stats().frames, s.stats().out_of_order), (3, 0));
    // The rate is the stream's, not doubled by the copies: 2 intervals over 16 ms.
    assert!((s.stats().receive_rate().unwrap() - 125.0).abs() < 1e-6);
}

#[test]
fn an_older_frame_is_dropped_and_counted() {
    let mut s = connected(Mode::Multicast);
    for (t, n) in [(10, 100), (11, 102), (12, 101), (13, 50), (14, 103)] {
        s.handle_datagram_on(ms(t), Inbound::Data, data_port(), &frame(n)).unwrap();
    }
    assert_eq!(frames(&mut s), [100, 102, 103]);
    let c = s.counters();
    assert_eq!((c.duplicates, c.older, c.resyncs), (0, 2, 0));
    assert_eq!(s.stats().gap_frames, 1, "101 counts as missing: it was not passed on");
}

#[test]
fn a_restart_of_motive_resyncs() {
    // After a second without a frame passed on, a lower number is a new numbering.
    let mut s = connected(Mode::Multicast);
    let v = |s: &mut NatNetSession, t, n| {
        s.handle_datagram_on(ms(t), Inbound::Data, data_port(), &frame(n)).unwrap()
    };
    assert_eq!(v(&mut s, 10, 500), DatagramVerdict::Accepted);
    assert_eq!(v(&mut s, 500, 3), DatagramVerdict::Dropped(DropReason::Older));
    assert_eq!(v(&mut s, 1010, 4), DatagramVerdict::Resynced);
    assert_eq!(v(&mut s, 1018, 5), DatagramVerdict::Accepted);
    assert_eq!(frames(&mut s), [500, 4, 5]);
    assert_eq!(s.counters().resyncs, 1);

    // A new SERVERINFO (Motive restarted and answered again) starts afresh at once.
    let mut s = connected(Mode::Multicast);
    assert_eq!(v(&mut s, 10, 5000), DatagramVerdict::Accepted);
    s.handle_datagram_on(ms(20), Inbound::Command, server(), SERVERINFO).unwrap();
    assert_eq!(v(&mut s, 30, 1), DatagramVerdict::Accepted);
    assert_eq!(s.counters().resyncs, 0);

    // Far below the last number (a restart without a pause, or a wrapped counter):
    // resynced at once.
    let mut s = connected(Mode::Multicast);
    assert_eq!(v(&mut s, 10, i32::MAX), DatagramVerdict::Accepted);
    assert_eq!(v(&mut s, 18, i32::MIN), DatagramVerdict::Resynced);
    assert_eq!(v(&mut s, 26, i32::MIN + 1), DatagramVerdict::Accepted);

    // A stray number far ahead does not shut out the real stream that follows.
    let mut s = connected(Mode::Multicast);
    assert_eq!(v(&mut s, 10, 100), DatagramVerdict::Accepted);
    assert_eq!(v(&mut s, 11, 2_000_000), DatagramVerdict::Accepted);
    assert_eq!(v(&mut s, 18, 101), DatagramVerdict::Resynced);
    assert_eq!(v(&mut s, 26, 102), DatagramVerdict::Accepted);
    assert_eq!(frames(&mut s), [100, 2_000_000, 101, 102]);
}

/// Fuzz regression (tests/fuzz_session.rs, `session_never_panics`): a datagram or a timer
/// at a time near `Duration::MAX` overflowed `now + interval` and panicked.
#[test]
fn fuzz_timers_saturate_at_the_end_of_time() {
    let end = Duration::MAX;
    let mut s = NatNetSession::new(NatNetConfig::new(server(), Mode::Unicast));
    s.handle_timeout(end);
    s.handle_timeout(end);
    s.handle_datagram_on(end, Inbound::Command, server(), SERVERINFO).unwrap();
    assert_eq!(s.poll_timeout(), Some(end));
    // An unknown id re-requests MODELDEF (at the end of time the rate limit's next slot
    // saturates to now), and the keepalive falls due.
    s.handle_datagram_on(end, Inbound::Command, data_port(), &frame(1)).unwrap();
    s.handle_timeout(end);
    assert_eq!((s.counters().modeldef_requests, s.counters().keepalives_sent), (2, 1));
    assert_eq!(s.counters().frames, 1);
}

#[test]
fn a_passive_session_passes_each_frame_once_too() {
    let mut s = NatNetSession::passive(UpAxis::Y, None).unwrap();
    let anywhere = "192.168.0.106:1511".parse().unwrap();
    s.handle_datagram(ms(0), server(), SERVERINFO).unwrap();
    for n in [7, 7, 8, 6, 9] {
        s.handle_datagram(ms(1), anywhere, &frame(n)).unwrap();
    }
    assert_eq!(frames(&mut s), [7, 8, 9]);
    assert_eq!((s.counters().duplicates, s.counters().older), (1, 1));
}
