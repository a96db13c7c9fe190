//! The UDP link's state, driven by hand: time passed in, datagrams as bytes.

use super::*;

fn ms(n: u64) -> Duration {
    Duration::from_millis(n)
}

/// Everything the state has queued of its own at `now`.
fn drain(s: &mut UdpLinkState, now: Duration) -> Vec<Vec<u8>> {
    std::iter::from_fn(|| s.poll_transmit(now)).map(|d| d.to_vec()).collect()
}

/// Runs the state's timers from `from` to `to` in 1 ms steps, collecting what it sends.
fn run(s: &mut UdpLinkState, from: u64, to: u64) -> Vec<(u64, Vec<u8>)> {
    let mut out = Vec::new();
    for t in from..=to {
        if s.poll_timeout().is_some_and(|due| due <= ms(t)) {
            s.handle_timeout(ms(t));
        }
        out.extend(drain(s, ms(t)).into_iter().map(|d| (t, d)));
    }
    out
}

/// A link whose probe was answered at 1 ms.
fn open_link() -> UdpLinkState {
    let mut s = UdpLinkState::new(ms(0));
    s.handle_timeout(ms(0));
    drain(&mut s, ms(0));
    let answer = s.handle_datagram(ms(1), &source_answer());
    assert_eq!(answer, None, "the probe's answer is the link's own");
    s
}

fn source_answer() -> Vec<u8> {
    let mut a = vec![0xF1];
    a.extend_from_slice(b"Bitcraze Crazyflie");
    a.resize(31, 0);
    a
}

const PROTOCOL: [u8; 2] = [0xD1, 0x00];
const PROTOCOL_ANSWER: [u8; 3] = [0xD1, 0x00, 12];

#[test]
fn the_probe_is_a_request_the_firmware_answers_with_crazysims_connect_byte_and_a_null() {
    let mut s = UdpLinkState::new(ms(0));
    assert_eq!(s.poll_timeout(), Some(ms(0)));
    s.handle_timeout(ms(0));
    assert_eq!(drain(&mut s, ms(0)), vec![vec![0xF3], vec![0xFD, 0x00], vec![0xFF]]);
    assert_eq!(s.poll_timeout(), Some(ms(100)));
    // Repeated every 100 ms; no loss is declared before the first answer.
    let sent = run(&mut s, 1, 5000);
    assert_eq!(sent.iter().filter(|(_, d)| d == &[0xFD, 0x00]).count(), 50);
    assert!(sent.iter().all(|(t, _)| t % 100 == 0), "{sent:?}");
    assert_eq!(s.lost(), None);
    assert!(!s.answered());
    assert_eq!(s.counters().probes, 51);
}

#[test]
fn any_datagram_answers_the_probe_and_only_the_probes_answers_are_swallowed() {
    let mut s = UdpLinkState::new(ms(0));
    run(&mut s, 0, 250);
    // A drone already logging: its log data is the answer, and is delivered.
    let log = [0x52, 1, 0, 0, 0, 9];
    assert_eq!(s.handle_datagram(ms(251), &log).as_deref(), Some(&log[..]));
    assert!(s.answered());
    // The three probes' answers, late, are the link's own.
    for t in 252..255 {
        assert_eq!(s.handle_datagram(ms(t), &source_answer()), None);
    }
    // A fourth source answer is someone else's (crazyflie-lib's bandwidth test).
    assert!(s.handle_datagram(ms(256), &source_answer()).is_some());
    assert!(run(&mut s, 256, 300).iter().all(|(_, d)| d != &[0xFD, 0x00]), "no probe once answered");
}

#[test]
fn nulls_are_never_delivered_and_never_needed() {
    let mut s = open_link();
    assert_eq!(s.handle_datagram(ms(2), &[0xFF]), None);
    assert_eq!(s.handle_datagram(ms(2), &[0xF3, 1, 2]), None);
    assert_eq!(s.handle_datagram(ms(2), &[]), None);
    assert_eq!(s.handle_datagram(ms(2), &[0x50; 40]), None);
    assert_eq!(s.counters().too_long, 1);
    // A peer that answers only requests (never a null) keeps the link up.
    for t in 3..6000 {
        for (at, d) in run(&mut s, t, t) {
            if d.first() == Some(&0xFC) {
                assert_eq!(d[1..], KEEPALIVE_MARKER);
                assert_eq!(s.handle_datagram(ms(at), &d), None, "the keep-alive echo is the link's own");
            }
        }
    }
    assert_eq!(s.lost(), None);
    assert!(s.counters().keepalives >= 20);
}

#[test]
fn an_idle_live_link_sends_keepalives_after_250_ms_of_silence_and_a_dead_one_is_lost_at_1_s() {
    let mut s = open_link();
    // Heard at 1 ms; silence from then on.
    assert_eq!(s.poll_timeout(), Some(ms(251)));
    let sent = run(&mut s, 2, 1100);
    let echoes: Vec<u64> = sent.iter().filter(|(_, d)| d.first() == Some(&0xFC)).map(|(t, _)| *t).collect();
    assert_eq!(echoes, vec![251, 501, 751]);
    assert_eq!(sent.iter().filter(|(_, d)| d == &[0xFF]).count(), 3, "a null with each");
    let lost = s.lost().expect("lost");
    assert!(lost.contains("no datagram for 1000 ms"), "{lost}");
    assert_eq!(s.poll_timeout(), None);
    // A peer heard often enough never gets a keep-alive.
    let mut s = open_link();
    for t in (100..3000).step_by(100) {
        s.handle_datagram(ms(t), &[0x52, 1, 0, 0, 0]);
        assert!(run(&mut s, t, t + 99).is_empty());
    }
}

#[test]
fn a_loss_names_a_refused_port() {
    let mut s = open_link();
    s.on_refused("the port refuses datagrams: connection refused".into());
    run(&mut s, 2, 1001);
    let lost = s.lost().expect("lost");
    assert!(lost.contains("1000 ms") && lost.contains("connection refused"), "{lost}");
}

#[test]
fn an_unanswered_request_is_sent_again_every_150_ms_five_times_then_given_up() {
    let mut s = open_link();
    s.handle_outgoing(ms(10), &PROTOCOL);
    // Keep the link alive with unrelated traffic so only the request is unanswered.
    let mut copies = Vec::new();
    for t in 11..=1000 {
        if t % 50 == 0 {
            s.handle_datagram(ms(t), &[0x52, 1, 0, 0, 0]);
        }
        copies.extend(run(&mut s, t, t).into_iter().filter(|(_, d)| d == &PROTOCOL).map(|(t, _)| t));
    }
    assert_eq!(copies, vec![160, 310, 460, 610, 760]);
    let c = s.counters();
    assert_eq!((c.retransmitted, c.gave_up), (5, 1));
    assert_eq!(s.lost(), None);
}

#[test]
fn an_answered_request_is_not_sent_again() {
    let mut s = open_link();
    s.handle_outgoing(ms(10), &PROTOCOL);
    assert_eq!(s.handle_datagram(ms(12), &PROTOCOL_ANSWER).as_deref(), Some(&PROTOCOL_ANSWER[..]));
    assert!(run(&mut s, 12, 240).is_empty());
    assert_eq!(s.counters().retransmitted, 0);
}

#[test]
fn what_has_no_answer_is_never_sent_again() {
    let mut s = open_link();
    for packet in [&[0x7C, 0x07, 0, 0, 0, 0][..], &[0x6D, 0x08, 0, 0], &[0x9D, 0x03], &[0x7D, 0, 0, 0, 0, 0]]
    {
        s.handle_outgoing(ms(10), packet);
    }
    assert_eq!(run(&mut s, 10, 240), vec![]);
    assert_eq!(s.counters().retransmitted, 0);
}

#[test]
fn a_late_first_answer_makes_the_copys_answer_a_duplicate_that_is_dropped() {
    let mut s = open_link();
    let item = [0x5C, 0x02, 0x00, 0x00];
    let answer = [0x5C, 0x02, 0x00, 0x00, 0x08, b'p', b'm', 0, b'v', 0];
    s.handle_outgoing(ms(10), &item);
    assert!(run(&mut s, 11, 160).iter().any(|(_, d)| d == &item), "a copy at 160 ms");
    // The first answer, late, is delivered; the copy's answer is not: crazyflie-lib takes
    // the next TOC item answer for its next item, whatever its id.
    assert!(s.handle_datagram(ms(170), &answer).is_some());
    let next = [0x5C, 0x02, 0x01, 0x00];
    s.handle_outgoing(ms(171), &next);
    assert_eq!(s.handle_datagram(ms(172), &answer), None);
    assert_eq!(s.counters().duplicates, 1);
    let next_answer = [0x5C, 0x02, 0x01, 0x00, 0x08, b'p', b'm', 0, b's', 0];
    assert!(s.handle_datagram(ms(173), &next_answer).is_some());
}

#[test]
fn a_late_duplicate_after_the_same_request_again_leaves_one_answer_per_request() {
    let mut s = open_link();
    let read = [0x2D, 0x07, 0x00];
    let answer = [0x2D, 0x07, 0x00, 0x00, 0x01];
    s.handle_outgoing(ms(10), &read);
    run(&mut s, 11, 160);
    assert!(s.handle_datagram(ms(170), &answer).is_some(), "first answer, late");
    s.handle_outgoing(ms(171), &read);
    // Two answers arrive (the copy's, late, and the new request's): one is delivered.
    assert!(s.handle_datagram(ms(172), &answer).is_some());
    assert_eq!(s.handle_datagram(ms(173), &answer), None);
    // A third read answered once is delivered once.
    s.handle_outgoing(ms(200), &read);
    assert!(s.handle_datagram(ms(201), &answer).is_some());
}

#[test]
fn a_copy_of_a_log_block_creation_that_finds_the_block_made_reports_success() {
    let mut s = open_link();
    let create = [0x5D, 0x06, 0x03];
    s.handle_outgoing(ms(10), &create);
    run(&mut s, 11, 160);
    // The first creation's answer was lost; the copy's says EEXIST.
    let answer = s.handle_datagram(ms(162), &[0x5D, 0x06, 0x03, 17]).expect("delivered");
    assert_eq!(answer[..], [0x5D, 0x06, 0x03, 0]);
    // A creation answered EEXIST at once is a real EEXIST.
    s.handle_outgoing(ms(200), &create);
    let answer = s.handle_datagram(ms(201), &[0x5D, 0x06, 0x03, 17]).expect("delivered");
    assert_eq!(answer[3], 17);
}

#[test]
fn copies_of_several_requests_are_spaced() {
    let mut s = open_link();
    for id in 0..4u8 {
        s.handle_outgoing(ms(10), &[0x5C, 0x02, id, 0x00]);
    }
    let copies: Vec<u64> =
        run(&mut s, 11, 200).iter().filter(|(_, d)| d[0] == 0x5C).map(|(t, _)| *t).collect();
    assert_eq!(copies, vec![160, 165, 170, 175]);
}

#[test]
fn a_later_flight_command_replaces_an_unanswered_take_off() {
    let mut s = open_link();
    let takeoff = [0x8C, 7, 0, 0, 0, 0x80, 0x3F, 0, 0, 0, 0, 1, 0, 0, 0, 0x40];
    let land = [0x8C, 8, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0x40];
    s.handle_outgoing(ms(10), &takeoff);
    s.handle_outgoing(ms(20), &land);
    let sent = run(&mut s, 21, 175);
    assert!(
        sent.iter().all(|(_, d)| d.get(..2) != Some(&takeoff[..2])),
        "the take-off is never repeated: {sent:?}"
    );
    assert!(sent.iter().any(|(t, d)| *t == 170 && d.get(..2) == Some(&land[..2])), "the land is: {sent:?}");
    // A setpoint replaces the land too.
    s.handle_outgoing(ms(176), &[0x7C, 0x07, 0, 0, 0, 0]);
    assert!(run(&mut s, 177, 400).iter().all(|(_, d)| d[0] != 0x8C));
    // A keepalive of the emergency-stop watchdog does not.
    s.handle_outgoing(ms(401), &land);
    s.handle_outgoing(ms(402), &[0x9D, 0x04]);
    assert!(run(&mut s, 403, 551).iter().any(|(_, d)| d.get(..2) == Some(&land[..2])));
}

#[test]
fn a_relative_go_to_is_never_repeated_but_its_answer_still_matches() {
    let mut s = open_link();
    let mut goto = [0u8; 25];
    goto[..4].copy_from_slice(&[0x8C, 12, 0, 1]);
    s.handle_outgoing(ms(10), &goto);
    assert!(run(&mut s, 11, 400).iter().all(|(_, d)| d[0] != 0x8C));
    assert!(s.handle_datagram(ms(401), &[0x8C, 12, 0, 0, 0]).is_some());
    assert_eq!(s.counters().retransmitted, 0);
}

#[test]
fn statistics_count_the_last_second_and_copies_as_retries() {
    let mut s = UdpLinkState::new(ms(0));
    for t in (0..2000).step_by(100) {
        s.handle_outgoing(ms(t), &[0x7C, 0x07]);
        if t < 1500 {
            s.handle_datagram(ms(t + 1), &[0x52, 1, 0, 0, 0]);
        }
    }
    let st = s.statistics(ms(1999));
    assert_eq!(st.uplink_rate, 10.0);
    // Heard in windows 10..=14 of 10..=19.
    assert!((st.link_quality - 0.5).abs() < 1e-6, "{st:?}");
    assert_eq!(st.downlink_rate, 5.0);
    assert_eq!(st.avg_retries, 0.0);
    let young = UdpLinkState::new(ms(0)).statistics(ms(0));
    assert_eq!(young.link_quality, 0.0);

    let mut s = open_link();
    s.handle_outgoing(ms(10), &PROTOCOL);
    s.handle_outgoing(ms(10), &[0x7C, 0x07]);
    run(&mut s, 11, 160);
    let st = s.statistics(ms(161));
    assert_eq!(st.counters.retransmitted, 1);
    assert!((st.avg_retries - 0.5).abs() < 1e-6, "one copy for two packets: {st:?}");
}

proptest::proptest! {
    #[test]
    fn any_sequence_of_events_is_handled_without_panicking(
        events in proptest::collection::vec(
            (0u8..5, 0u64..3_000_000_000, proptest::collection::vec(proptest::num::u8::ANY, 0..40)),
            0..80,
        )
    ) {
        let mut s = UdpLinkState::new(Duration::ZERO);
        let mut now = Duration::ZERO;
        for (kind, dt, bytes) in events {
            now = now.saturating_add(Duration::from_nanos(dt));
            match kind {
                0 => s.handle_outgoing(now, &bytes),
                1 => { let _ = s.handle_datagram(now, &bytes); }
                2 => s.on_refused("refused".into()),
                3 => { let _ = s.poll_transmit(now); }
                _ => s.handle_timeout(now),
            }
            if let Some(d) = s.handle_datagram(now, &bytes) {
                proptest::prop_assert!(!d.is_empty() && !crate::codec::is_null(d[0]));
            }
            let st = s.statistics(now);
            proptest::prop_assert!((0.0..=1.0).contains(&st.link_quality));
            proptest::prop_assert!(st.avg_retries.is_finite() && st.avg_retries >= 0.0);
            if let Some(due) = s.poll_timeout() {
                // Time never needs to go back for the state to make progress.
                proptest::prop_assert!(due >= Duration::ZERO);
            }
        }
    }
}
