use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::net::SocketAddr;
use std::path::Path;
use std::time::Duration;

use rpf_mocap::natnet::Version;
use rpf_mocap::{Event, Mode, NatNetConfig, NatNetSession, PoseFrame, UpAxis};
use rpf_sim::motive::{FixedScene, MotiveConfig, MotiveCore, SceneBody};

use super::*;

/// A fleet file's text, as a recording stores it.
const FLEET: &str = include_str!("../../fleet.toml");
use rpf_station::HoldReason;
use rpf_station::LandReason;
use rpf_station::Setpoint;
use rpf_station::Vec3;

/// Station time 0 of the test flights, since the UNIX epoch.
const ORIGIN: Duration = Duration::from_secs(1_765_616_400);
const NAMES: [&str; 3] = ["cf1", "cf2", "cf3"];

/// What a client receives from a simulated Motive (SERVERINFO, MODELDEF, then `n` frames at
/// 100 Hz from `ORIGIN`), with receive times, and the frames it decodes from them.
fn natnet(n: usize) -> (Vec<(Duration, Vec<u8>)>, Vec<PoseFrame>) {
    let server: SocketAddr = "10.0.0.1:1510".parse().unwrap();
    let client: SocketAddr = "10.0.0.2:5000".parse().unwrap();
    let scene =
        FixedScene(vec![SceneBody::at(1, "cf1", [0.5, 0.0, 1.0]), SceneBody::at(2, "cf2", [1.0, 1.0, 0.5])]);
    let config = MotiveConfig::new(Version::V4_1, 100.0, Mode::Unicast);
    let mut motive = MotiveCore::new(config, Box::new(scene)).unwrap();
    let mut session = NatNetSession::new(NatNetConfig::new(server, Mode::Unicast));
    let (mut datagrams, mut frames) = (Vec::new(), Vec::new());
    session.handle_timeout(ORIGIN);
    for _ in 0..2 {
        // NAT_CONNECT → SERVERINFO, then NAT_REQUEST_MODELDEF → MODELDEF.
        while let Some(t) = session.poll_transmit() {
            motive.handle_datagram(ORIGIN, client, &t.payload).unwrap();
        }
        while let Some(reply) = motive.poll_reply() {
            session.handle_datagram(ORIGIN, server, &reply.payload).unwrap();
            datagrams.push((ORIGIN, reply.payload));
        }
    }
    for i in 0..n {
        let exposure = Duration::from_millis(10 * i as u64);
        motive.handle_tick(exposure).unwrap();
        let (frame, _) = motive.poll_frame(exposure + Duration::from_secs(1)).unwrap();
        let received = ORIGIN + exposure + Duration::from_millis(3);
        session.handle_datagram(received, server, &frame).unwrap();
        datagrams.push((received, frame));
        frames.extend(std::iter::from_fn(|| session.poll_event()).filter_map(|e| match e {
            Event::Frame(f) => Some(f),
            _ => None,
        }));
    }
    assert_eq!(frames.len(), n, "every frame decodes");
    (datagrams, frames)
}

/// Writes a flight of `ticks` ticks at 10 Hz with every kind of record to `path` and returns
/// what [`FlightRecord::read`] should give back, and the mocap frames recorded.
fn fly(path: &Path, ticks: usize, flush: Duration) -> (FlightRecord, Vec<PoseFrame>) {
    let (datagrams, frames) = natnet(ticks * 10);
    let mocap_metadata = BTreeMap::from([("mode".to_owned(), "unicast".to_owned())]);
    let fleet = FLEET;
    let mut rec =
        FlightRecorder::create(path, fleet, "lab/fleet.toml", ORIGIN, 1.0, Some(60.0), &mocap_metadata)
            .unwrap();
    rec.set_flush_interval(flush);
    let mut expected = FlightRecord {
        fleet_text: Some(fleet.to_owned()),
        fleet_origin: Some("lab/fleet.toml".to_owned()),
        clock_origin: Some(ORIGIN),
        clock_speed: Some(1.0),
        time_limit_s: Some(60.0),
        ..FlightRecord::default()
    };
    let event = |rec: &mut FlightRecorder, t: f64, kind: &str, drone: Option<&str>, text: &str| {
        rec.record_event(ORIGIN + Duration::from_secs_f64(t), t, kind, drone, text).unwrap();
        let (kind, drone, text) = (kind.to_owned(), drone.map(str::to_owned), text.to_owned());
        RecordedEvent { t, kind, drone, text }
    };
    expected.events.push(event(&mut rec, 0.0, "start", None, "rpf sim: 3 drones"));
    let mut datagrams = datagrams.into_iter().peekable();
    let mut unrecorded = frames.iter().peekable();
    for k in 0..ticks {
        let t = k as f64 * 0.1;
        let log = ORIGIN + Duration::from_secs_f64(t);
        while let Some((received, d)) = datagrams.next_if(|(r, _)| *r <= log) {
            rec.record_datagram(received, &d).unwrap();
        }
        while let Some(f) = unrecorded.next_if(|f| f.received <= log) {
            rec.record_frame(f).unwrap();
        }
        rec.record_tick(log, t, k as u64 * 12).unwrap();
        expected.ticks.push(RecordedTick { t, frames_before: Some(k as u64 * 12) });
        for (i, name) in NAMES.into_iter().enumerate() {
            let s = Setpoint { position: Vec3::new(t, i as f64, 1.0 + 0.01 * k as f64), yaw: 0.1 * i as f64 };
            let action = match (k + i) % 5 {
                3 => Action::Hold(s, HoldReason::Separation),
                4 if i == 2 => Action::Idle,
                4 if i == 1 => Action::Land(LandReason::PoseLost),
                _ => Action::Fly(s),
            };
            rec.record_setpoint(log, t, i, name, &action).unwrap();
            expected.setpoints.extend(RecordedSetpoint::from_action(t, i, name, &action));
            // A position setpoint's header (port 7, channel 0) and a few payload bytes.
            rec.record_crtp(log, name, &[0x70, 0x07, k as u8, i as u8]).unwrap();
            *expected.crtp_packets.entry(name.to_owned()).or_default() += 1;
            let (eta, lambda) = (1.0 + t, 0.5 * i as f64);
            rec.record_gains(log, t, i, name, eta, lambda).unwrap();
            expected.gains.push(RecordedGains { t, drone: i, name: name.to_owned(), eta, lambda });
        }
        if k % 7 == 0 {
            let phase = if k == 0 { "taking_off" } else { "flying" };
            rec.record_phase(log, t, 1, "cf2", phase).unwrap();
            let name = "cf2".to_owned();
            expected.phases.push(RecordedPhase { t, drone: 1, name, phase: phase.to_owned() });
        }
    }
    for (received, d) in datagrams {
        rec.record_datagram(received, &d).unwrap();
    }
    for f in unrecorded {
        rec.record_frame(f).unwrap();
    }
    let t = ticks as f64 * 0.1;
    expected.events.push(event(&mut rec, t, "battery_low", Some("cf3"), "3.45 V"));
    // An operator's commands, and a message of the live view on a channel of its own.
    let names: Vec<String> = NAMES.map(str::to_owned).to_vec();
    let log = ORIGIN + Duration::from_secs_f64(t);
    let commands = [
        (
            t,
            rpf_station::OperatorCommand::Goal {
                drone: 1,
                goal: rpf_planner::Vec2::new(0.5, -0.25),
                z: None,
            },
        ),
        (t + 0.05, rpf_station::OperatorCommand::LandAll),
    ];
    for (t, command) in commands {
        rec.record_command(log, t, &command, &names, "client 1 on 127.0.0.1:8765").unwrap();
        expected.commands.push(RecordedCommand { t, command, client: "client 1 on 127.0.0.1:8765".into() });
    }
    // The drones' link reports, each at its place among the frames and ticks.
    let reports = [
        (1, rpf_station::LinkReport::Input(rpf_station::MissionInput::Connected)),
        (2, rpf_station::LinkReport::Quality(0.5)),
        (0, rpf_station::LinkReport::Pose(rpf_station::OnboardPose { position: [0.5, 0.25, 1.0], yaw: 0.5 })),
    ];
    for (k, (drone, report)) in reports.into_iter().enumerate() {
        let at = (t, 200, ticks as u64 + k as u64);
        rec.record_report(log, at, drone, NAMES[drone], &report).unwrap();
        let (t, frames_before, ticks_before) = at;
        expected.reports.push(RecordedReport { t, frames_before, ticks_before, drone, report });
    }
    let schema = ("foxglove.SceneUpdate", "protobuf", &b"descriptor"[..]);
    rec.record_published(log, "/scene", "protobuf", Some(schema), &[0x12, 0x00]).unwrap();
    rec.record_published(log, "/scene", "protobuf", Some(schema), &[0x12, 0x01]).unwrap();
    rec.finish().unwrap();
    (expected, frames)
}

#[test]
fn a_flight_reads_back_and_its_poses_still_replay() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("flight.mcap");
    let (expected, frames) = fly(&path, 20, Duration::from_secs(1));
    let got = FlightRecord::read(&path).unwrap();
    assert_eq!(got, expected);
    assert_eq!(got.setpoints.len(), 20 * 3 - 8, "Land and Idle record no setpoint");
    let times: Vec<f64> = got.ticks.iter().map(|k| k.t).collect();
    assert_eq!(times, (0..20).map(|k| k as f64 * 0.1).collect::<Vec<_>>());
    assert_eq!(got.setpoints.iter().filter(|s| s.hold).count(), 12);
    assert_eq!(got.crtp_packets, BTreeMap::from(NAMES.map(|n| (n.to_owned(), 20))));

    // The mocap side of the same file replays through rpf-mocap's session, frame for frame.
    let replayed: Vec<PoseFrame> = read_mocap(&path, UpAxis::Z).unwrap().collect();
    assert_eq!(replayed.len(), 200);
    assert_eq!(replayed, frames);

    // A standard, indexed MCAP: every channel in the summary, the fleet in a metadata record.
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
    let mut topics: Vec<_> = summary.channels.values().map(|c| c.topic.as_str()).collect();
    topics.sort();
    let station =
        ["/crtp/cf1", "/crtp/cf2", "/crtp/cf3", "/mocap/poses", "/mocap/tf", "/natnet/datagram", "/scene"];
    let json = [
        "/station/commands",
        "/station/events",
        "/station/gains",
        "/station/phases",
        "/station/reports",
        "/station/setpoints",
        "/station/ticks",
    ];
    assert_eq!(topics, [&station[..], &json[..]].concat());
    // The file's channels are exactly those of `channels::ALL` (beside the one the live view
    // handed over), each as its definition says.
    let mut defined = std::collections::BTreeSet::new();
    for c in summary.channels.values() {
        let Some(def) = channels::find(&c.topic) else {
            assert_eq!(c.topic, "/scene", "a channel no definition has");
            continue;
        };
        defined.insert(def.topic);
        assert_eq!(c.message_encoding, def.message_encoding(), "{}", c.topic);
        let schema = c.schema.as_ref().map(|s| (s.name.as_str(), s.encoding.as_str()));
        assert_eq!(schema, def.schema_name(), "{}", c.topic);
        if let Encoding::Json { schema, .. } = def.encoding {
            assert_eq!(c.schema.as_ref().map(|s| &s.data[..]), Some(schema.as_bytes()), "{}", c.topic);
        }
    }
    assert_eq!(defined, channels::ALL.iter().map(|d| d.topic).collect(), "every defined channel is written");
    for c in summary.channels.values().filter(|c| c.topic.starts_with("/station/")) {
        let schema = c.schema.as_ref().expect("a schema");
        assert_eq!((c.message_encoding.as_str(), schema.encoding.as_str()), ("json", "jsonschema"));
        serde_json::from_slice::<serde_json::Value>(&schema.data).expect("the schema is JSON");
    }
    let scene = summary.channels.values().find(|c| c.topic == "/scene").unwrap();
    let schema = scene.schema.as_ref().unwrap();
    assert_eq!((scene.message_encoding.as_str(), schema.name.as_str()), ("protobuf", "foxglove.SceneUpdate"));
    assert_eq!(
        summary.stats.as_ref().map(|s| s.channel_message_counts[&scene.id]),
        Some(2),
        "one channel, both messages"
    );
    assert_eq!(summary.metadata_indexes.iter().map(|m| m.name.as_str()).collect::<Vec<_>>(), [METADATA_NAME]);

    // The setpoint messages are the documented JSON.
    let messages: Vec<_> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == channels::SETPOINTS.topic)
        .map(|m| serde_json::from_slice::<serde_json::Value>(&m.data).unwrap())
        .collect();
    assert_eq!(
        messages[0],
        serde_json::json!({"t": 0.0, "drone": 0, "name": "cf1", "kind": "fly", "x": 0.0, "y": 0.0, "z": 1.0, "yaw": 0.0})
    );
    let hold = messages.iter().find(|m| m["kind"] == "hold").unwrap();
    assert_eq!(hold["reason"], "separation");
}

#[test]
fn a_motion_capture_only_recording_has_no_station_side() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mocap.mcap");
    let mut rec = Recorder::create(&path, &BTreeMap::new()).unwrap();
    let (datagrams, frames) = natnet(5);
    for (received, d) in &datagrams {
        rec.record_datagram(*received, d).unwrap();
    }
    for f in &frames {
        rec.record_frame(f).unwrap();
    }
    rec.finish().unwrap();
    assert_eq!(FlightRecord::read(&path).unwrap(), FlightRecord::default());
}

#[test]
fn a_cut_off_flight_reads_up_to_its_last_complete_chunk() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("flight.mcap");
    // A chunk every 50 ms of log time: about one per tick.
    let (full, _) = fly(&path, 60, Duration::from_millis(50));
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let got = FlightRecord::read(&cut).unwrap();
    let why = got.truncated.as_deref().expect("the cut is reported");
    assert!(why.contains("cut.mcap"), "{why}");
    assert_eq!(got.fleet_text, full.fleet_text, "the metadata precedes every message");
    assert_eq!(got.clock_origin, Some(ORIGIN));
    let n = got.setpoints.len();
    assert!(n > 10 && n < full.setpoints.len(), "{n} of {}", full.setpoints.len());
    assert_eq!(got.setpoints[..], full.setpoints[..n]);
    assert_eq!(got.gains[..], full.gains[..got.gains.len()]);

    // Every cut reads a prefix or fails with an error, never a panic.
    let mut previous = 0;
    for at in (0..bytes.len()).step_by(bytes.len() / 150) {
        match FlightRecord::from_bytes(&bytes[..at], &cut) {
            // A cut in the summary, after the data end record, loses nothing.
            Ok(r) if r.truncated.is_none() => assert_eq!(r, full, "cut at {at}"),
            Ok(r) => {
                assert!(r.setpoints.len() >= previous, "more file, no fewer setpoints: cut at {at}");
                assert_eq!(r.setpoints[..], full.setpoints[..r.setpoints.len()]);
                previous = r.setpoints.len();
            }
            Err(e) => assert!(matches!(e, RecordError::Mcap { .. }), "cut at {at}: {e}"),
        }
    }
}

#[test]
fn a_message_that_is_not_its_topics_json_is_an_error_naming_topic_and_index() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.mcap");
    let write = |messages: &[&str]| {
        let mut rec = Recorder::create(&path, &BTreeMap::new()).unwrap();
        let channel = rec.add_channel(channels::SETPOINTS.topic, "json", None, &BTreeMap::new()).unwrap();
        for (i, m) in messages.iter().enumerate() {
            rec.write(channel, ORIGIN + Duration::from_millis(i as u64), m.as_bytes()).unwrap();
        }
        rec.finish().unwrap();
    };
    let good = r#"{"t": 0.1, "drone": 0, "name": "cf1", "kind": "fly", "x": 0, "y": 0, "z": 1, "yaw": null}"#;
    write(&[good]);
    let read = FlightRecord::read(&path).unwrap();
    assert!(read.setpoints[0].yaw.is_nan(), "a NaN is written as null and read back");
    for bad in
        [r#"{"t": 0.1, "drone": "one"}"#, &good.replace("fly", "land"), &good[..good.len() - 1], "\u{0}\u{1}"]
    {
        write(&[good, bad]);
        let e = FlightRecord::read(&path).unwrap_err();
        assert!(
            matches!(&e, RecordError::Message { topic, index: 1, .. } if topic == channels::SETPOINTS.topic),
            "{e:?}"
        );
        let text = e.to_string();
        assert!(text.contains("bad.mcap: message 1 on /station/setpoints: "), "{text}");
    }
}

#[test]
fn files_that_are_not_recordings_are_errors_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("absent.mcap");
    let e = FlightRecord::read(&missing).unwrap_err();
    assert!(matches!(e, RecordError::Read { .. }) && e.to_string().contains("absent.mcap"), "{e}");

    let text = dir.path().join("fleet.mcap");
    std::fs::write(&text, FLEET).unwrap();
    let e = FlightRecord::read(&text).unwrap_err();
    assert!(matches!(e, RecordError::Mcap { .. }) && e.to_string().contains("fleet.mcap"), "{e}");

    let path = dir.path().join("clock.mcap");
    let mut rec = Recorder::create(&path, &BTreeMap::new()).unwrap();
    let metadata = BTreeMap::from([(CLOCK_ORIGIN_KEY.to_owned(), "soon".to_owned())]);
    rec.write_metadata(METADATA_NAME, &metadata).unwrap();
    rec.finish().unwrap();
    let e = FlightRecord::read(&path).unwrap_err();
    assert!(e.to_string().contains("clock.mcap: metadata clock_origin_ns = \"soon\""), "{e}");
}

#[test]
fn regression_16_a_tick_at_1e300_or_a_short_attachment_is_an_error_not_a_wait_or_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ticks.mcap");
    let write = |ticks: &[&str]| {
        let mut rec = Recorder::create(&path, &BTreeMap::new()).unwrap();
        let channel = rec.add_channel(channels::TICKS.topic, "json", None, &BTreeMap::new()).unwrap();
        for (i, t) in ticks.iter().enumerate() {
            rec.write(
                channel,
                ORIGIN + Duration::from_millis(i as u64),
                format!("{{\"t\": {t}}}").as_bytes(),
            )
            .unwrap();
        }
        rec.finish().unwrap();
    };
    write(&["0.1", "0.2", "86400"]);
    // A recording made before ticks counted their frames reads without the count.
    let old = |t| RecordedTick { t, frames_before: None };
    assert_eq!(FlightRecord::read(&path).unwrap().ticks, [old(0.1), old(0.2), old(86_400.0)]);
    // The replay slept until t = 1e300 (bounded at a day); now the file is refused.
    for (ticks, bad) in [(&["0.1", "1e300"], "1e300"), (&["0.1", "-1"], "-1.0"), (&["0.2", "0.1"], "0.1")] {
        write(ticks);
        let e = FlightRecord::read(&path).unwrap_err();
        assert!(matches!(&e, RecordError::Value { index: 1, field: "t", .. }), "{e:?}");
        let text = e.to_string();
        assert!(
            text.contains(&format!("ticks.mcap: message 1 on /station/ticks: t = {bad} is not")),
            "{text}"
        );
    }
    // An attachment 3 bytes short of its CRC panicked inside mcap 0.26 (docs/recording.md).
    write(&["0.1"]);
    let good = std::fs::read(&path).unwrap();
    let at = 8 + 9 + u64::from_le_bytes(good[9..17].try_into().unwrap()) as usize;
    let body = [0u8; 33];
    let mut bad = good[..at].to_vec();
    bad.push(0x09);
    bad.extend_from_slice(&(body.len() as u64).to_le_bytes());
    bad.extend_from_slice(&body);
    bad.extend_from_slice(&good[at..]);
    let e = FlightRecord::from_bytes(&bad, &path).unwrap_err();
    assert!(matches!(e, RecordError::Mcap { .. }), "{e:?}");
    assert!(e.to_string().contains(&format!("record at byte {at}: attachment of 33 bytes")), "{e}");
}

fn setpoints(names: &[&str], ticks: usize) -> Vec<RecordedSetpoint> {
    let mut v = Vec::new();
    for k in 0..ticks {
        for (i, name) in names.iter().enumerate() {
            let t = k as f64 * 0.1;
            let (position, yaw) = ([t, i as f64, 1.0], 0.1 * i as f64);
            v.push(RecordedSetpoint { t, drone: i, name: (*name).to_owned(), hold: false, position, yaw });
        }
    }
    v
}

#[test]
fn identical_setpoints_compare_equal() {
    let a = setpoints(&NAMES, 50);
    let c = compare_setpoints(&a, &a, 0.05);
    assert_eq!((c.compared, c.only_recorded, c.only_replayed, c.hold_differs), (150, 0, 0, 0));
    assert_eq!((c.max_position_diff_m, c.max_yaw_diff_rad), (0.0, 0.0));
    assert_eq!(
        c.to_string(),
        "150 setpoints compared, largest difference 0.0000 m (cf1 at t = 0.00 s), yaw 0.0000 rad; \
         0 only recorded, 0 only replayed"
    );
    let none = compare_setpoints(&[], &[], 0.05);
    assert_eq!(none.to_string(), "0 setpoints compared; 0 only recorded, 0 only replayed");
}

#[test]
fn shifted_setpoints_pair_within_the_tolerance_and_report_the_worst() {
    let a = setpoints(&NAMES, 50);
    let mut b = a.clone();
    for s in &mut b {
        s.t += 0.02; // a replayed tick a little late
    }
    b[100].position[0] += 0.003;
    b[100].position[1] -= 0.004;
    b[7].yaw = -PI + 0.01;
    let mut a = a;
    a[7].yaw = PI - 0.01; // across ±π: 0.02 rad apart
    b[9].hold = true;
    let c = compare_setpoints(&a, &b, 0.05);
    assert_eq!((c.compared, c.only_recorded, c.only_replayed, c.hold_differs), (150, 0, 0, 1));
    assert!((c.max_position_diff_m - 0.005).abs() < 1e-12, "{c}");
    assert!((c.max_yaw_diff_rad - 0.02).abs() < 1e-9, "{c}");
    assert_eq!(c.worst, Some((b[100].name.clone(), a[100].t)));
    assert!(c.to_string().contains("largest difference 0.0050 m (cf2 at t = 3.30 s)"), "{c}");
    assert!(c.to_string().ends_with("; 1 hold where the other flies"), "{c}");

    // A replay a whole tick late pairs each setpoint with the next tick's: the comparison
    // shows one planner step (here 0.1 m in x), and one setpoint per drone left on each side.
    for s in &mut b {
        s.t += 0.08;
    }
    let c = compare_setpoints(&a, &b, 0.05);
    assert_eq!((c.compared, c.only_recorded, c.only_replayed), (147, 3, 3));
    assert!((c.max_position_diff_m - 0.1).abs() < 0.01, "{c}");

    let mut nan = a.clone();
    nan[4].position[2] = f64::NAN;
    assert_eq!(compare_setpoints(&a, &nan, 0.05).max_position_diff_m, f64::INFINITY);
}

#[test]
fn missing_setpoints_are_counted_on_their_side() {
    let a = setpoints(&NAMES, 30);
    // The replay lost cf3 entirely, ended cf1 early and has a drone the recording lacks.
    let mut b: Vec<_> =
        a.iter().filter(|s| s.name != "cf3" && !(s.name == "cf1" && s.t > 2.45)).cloned().collect();
    b.extend(setpoints(&["cf9"], 2));
    let c = compare_setpoints(&a, &b, 0.05);
    assert_eq!((c.compared, c.only_recorded, c.only_replayed), (25 + 30, 30 + 5, 2));
    assert_eq!(c.max_position_diff_m, 0.0);
}
