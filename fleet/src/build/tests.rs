use crate::fleet::defaults as d;
use crate::testkit::{BASE, edit, errors, one_error};
use crate::{Datarate, RigidBody, Transmission, UpAxis, check_str};

#[test]
fn defaults_fill_every_key_left_out() {
    let f = check_str(BASE, "t.toml").fleet.unwrap();
    assert_eq!(f.mocap.transmission, Transmission::Multicast);
    assert_eq!(f.mocap.up_axis, UpAxis::Z);
    assert_eq!((f.mocap.command_port, f.mocap.data_port), (1510, 1511));
    assert_eq!(f.mocap.multicast_group.octets(), d::MULTICAST_GROUP);
    let r = &f.radios[0];
    assert_eq!((r.datarate, r.pose_broadcast, r.pose_orientation), (Datarate::M2, true, false));
    assert_eq!((r.pose_rate_hz, r.budget), (d::MOCAP_RATE_HZ, d::RADIO_BUDGET));
    assert_eq!(f.planner.rate_hz, 10.0);
    assert_eq!(f.planner.policy, rpf_planner::PolicySource::Shipped(d::policy(f.planner.method)));
    assert_eq!(f.planner.apf_gains, d::APF_GAINS);
    assert_eq!(f.planner.gains, crate::Gains::Sampled { correlation_s: d::CORRELATION_S, seed: 0 });
    assert_eq!(f.safety.min_separation, 2.0 * f.planner.params.safety_radius);
    let cf1 = &f.drones[0];
    assert_eq!(cf1.rigid_body, RigidBody::Name("cf1".into()));
    assert_eq!((cf1.takeoff_height, cf1.start_tolerance), (d::FLIGHT_ALTITUDE, d::START_TOLERANCE));
    assert!(cf1.enabled);
    assert_eq!((f.drones[1].radio, f.drones[2].radio), (Some(0), Some(1)));
}

#[test]
fn a_drone_overrides_the_defaults_section() {
    let text = format!("{BASE}\n[defaults]\ntakeoff_height = 0.8\nlog_rate_hz = 5\n").replacen(
        "name = \"cf2\"",
        "name = \"cf2\"\ntakeoff_height = 1.2",
        1,
    );
    let f = check_str(&text, "t.toml").fleet.unwrap();
    let h: Vec<_> = f.drones.iter().map(|d| (d.takeoff_height, d.log_rate_hz)).collect();
    assert_eq!(h, [(0.8, 5.0), (1.2, 5.0), (0.8, 5.0)]);
}

#[test]
fn out_of_range_values_name_their_key() {
    let cases = [
        (edit("method = \"apf\"", "method = \"apf\"\nrate_hz = 0"), 20, "`rate_hz` must lie in [4, 100]"),
        (edit("method = \"apf\"", "method = \"apf\"\nspeed = -0.5"), 20, "`speed` must be a positive number"),
        (edit("method = \"apf\"", "method = \"astar\""), 19, "unknown method `astar`"),
        (edit("ceiling = 2.0", "ceiling = 0.0"), 15, "`ceiling` must be a positive number"),
        (edit("max = [2.0, 2.0]", "max = [-3.0, 2.0]"), 14, "must lie above and right of"),
        (edit("radius = 0.3", "radius = -0.3"), 16, "`radius` must be a positive number"),
        (edit("radius = 0.3", "radius = 0.3, size = [1.0, 1.0]"), 16, "a circle has no `size`"),
        (edit("shape = \"circle\"", "shape = \"cylinder\""), 16, "unknown obstacle shape `cylinder`"),
        (edit(", radius = 0.3", ""), 16, "a circle needs a `radius`"),
        (edit("server = \"192.168.1.10\"", "server = \"motive.lab\""), 2, "`server` must be an IP address"),
        (
            edit("server = \"192.168.1.10\"", "server = \"192.168.1.10\"\nrate_hz = 5000"),
            3,
            "`rate_hz` must lie in [1, 1000]",
        ),
        (edit("channel = 76", "channel = 76\ndatarate = \"1M\""), 11, "crazyflie-link talks 2M only"),
        (edit("channel = 76", "channel = 76\npose_rate_hz = 200"), 11, "`pose_rate_hz` must lie in [1, 120]"),
        (edit("name = \"cf1\"", "name = \"cf 1\""), 22, "must be letters, digits"),
        (
            edit("name = \"cf1\"", "name = \"cf1\"\nstart_tolerance = 0"),
            23,
            "`start_tolerance` must be a positive",
        ),
        (edit("name = \"cf1\"", "name = \"cf1\"\nrigid_body = -4"), 23, "rigid body id -4 is negative"),
        (format!("{BASE}[safety]\nbattery_critical_v = 3700\n"), 39, "from 3.0 to 4.3 V, is 3700"),
        (format!("{BASE}[safety]\nbattery_warn_v = 3.6\n"), 38, "must be below `battery_warn_v`"),
        (
            format!("{BASE}[safety]\npose_stale_s = 0.5\npose_lost_s = 0.2\n"),
            40,
            "must be longer than `pose_stale_s`",
        ),
        (format!("{BASE}[safety]\nmin_separation = 0.1\n"), 39, "is below 2r = 0.2 m"),
        (format!("{BASE}[safety]\ngeofence_margin = 2.5\n"), 39, "`geofence_margin` must be at least 0"),
        (format!("{BASE}[mocap2]\n"), 38, "unknown section"),
        (
            edit("server = \"192.168.1.10\"", "server = \"192.168.1.10\"\ntransmission = \"broadcast\""),
            3,
            "unknown variant `broadcast`",
        ),
        (
            edit("server = \"192.168.1.10\"", "server = \"192.168.1.10\"\nmulticast_group = \"10.0.0.1\""),
            3,
            "is not an IPv4 multicast address",
        ),
        (
            edit("server = \"192.168.1.10\"", "server = \"192.168.1.10\"\ncommand_port = 1511"),
            3,
            "two different non-zero ports",
        ),
        (edit("method = \"apf\"", "method = \"apf\"\neta = -1"), 20, "`eta` must be zero or positive"),
        (
            edit("method = \"apf\"", "method = \"apf\"\nwall_threshold = nan"),
            20,
            "`wall_threshold` must be zero or positive",
        ),
        (
            format!("{BASE}[safety]\nlink_lost_s = 0\n"),
            39,
            "`link_lost_s` must be a positive number of seconds",
        ),
        (
            edit("name = \"cf1\"", "name = \"cf1\"\nstatus_rate_hz = 0"),
            23,
            "`status_rate_hz` must lie in [0.4, 100] Hz",
        ),
        (edit("start = [-1.0, -1.0]", "start = [nan, -1.0]"), 24, "`start` must be finite"),
        (edit("name = \"cf1\"", "name = \"cf1\"\nrigid_body = \"\""), 23, "`rigid_body` is empty"),
        (
            edit(
                "radius = 0.3 }]",
                "radius = 0.3 }, { shape = \"rect\", center = [1.5, 0.0], size = [0.0, 1.0] }]",
            ),
            16,
            "`size` must be two positive lengths",
        ),
    ];
    for (text, line, fragment) in cases {
        let (l, msg) = one_error(&text);
        assert!(msg.contains(fragment), "expected `{fragment}`, got `{msg}`");
        assert_eq!(l, line, "{msg}");
    }
}

/// Every number has an upper bound as well as a lower one (issue 16): no value that
/// passes the check overflows a conversion at run time.
#[test]
fn every_number_is_bounded_above() {
    let planner = |kv: &str| edit("method = \"apf\"", &format!("method = \"apf\"\n{kv}"));
    let safety = |kv: &str| format!("{BASE}[safety]\n{kv}\n");
    let drone = |kv: &str| edit("name = \"cf1\"", &format!("name = \"cf1\"\n{kv}"));
    let cases = [
        (planner("rate_hz = 1e-300"), 20, "`rate_hz` must lie in [4, 100] Hz"),
        (planner("rate_hz = 150"), 20, "`rate_hz` must lie in [4, 100] Hz"),
        (planner("speed = 3"), 20, "`speed` must be at most 1 m/s"),
        (planner("safety_radius = 5"), 20, "`safety_radius` must be at most 2 metres"),
        (planner("detection_range = 1e9"), 20, "`detection_range` must be at most 300 metres"),
        (planner("influence_range = inf"), 20, "`influence_range` must be at most 300 metres"),
        (planner("goal_range = 1e300"), 20, "`goal_range` must be at most 300 metres"),
        (planner("wall_threshold = 1e6"), 20, "`wall_threshold` must be at most 1000 ("),
        (planner("eta = 1e6"), 20, "`eta` must be at most 1000"),
        (planner("lambda = 1e6"), 20, "`lambda` must be at most 1000"),
        (planner("lookahead_s = 60"), 20, "`lookahead_s` must be at most 5 s"),
        (planner("correlation_s = 1e300"), 20, "`correlation_s` must be at most 3600 seconds"),
        (safety("pose_stale_s = 3"), 39, "`pose_stale_s` must be at most 1 seconds"),
        (safety("pose_lost_s = 60"), 39, "must be longer than `pose_stale_s` (0.1 s) and at most 5 s"),
        (safety("link_lost_s = 1e300"), 39, "`link_lost_s` must be at most 2 seconds"),
        (safety("connect_timeout_s = 1e300"), 39, "`connect_timeout_s` must be at most 300 seconds"),
        (safety("takeoff_timeout_s = 1e300"), 39, "`takeoff_timeout_s` must be at most 60 seconds"),
        (safety("land_timeout_s = 1e300"), 39, "`land_timeout_s` must lie in [2, 120] seconds"),
        (safety("land_timeout_s = 1"), 39, "`land_timeout_s` must lie in [2, 120] seconds"),
        (safety("stall_after_s = 1"), 39, "`stall_after_s` must lie in [5, 600] seconds"),
        (safety("stall_after_s = 1e300"), 39, "`stall_after_s` must lie in [5, 600] seconds"),
        (safety("min_separation = 50"), 39, "must be at most 10 m"),
        (drone("takeoff_height = 1e25"), 23, "`takeoff_height` must lie in [0.2, 20] metres"),
        (drone("takeoff_height = 0.05"), 23, "`takeoff_height` must lie in [0.2, 20] metres"),
        (drone("start_tolerance = 5"), 23, "`start_tolerance` must be at most 1 metres"),
        (drone("log_rate_hz = 150"), 23, "`log_rate_hz` must lie in [0.4, 100] Hz (crazyflie-lib's"),
        (drone("log_rate_hz = 0.1"), 23, "`log_rate_hz` must lie in [0.4, 100] Hz"),
        (drone("status_rate_hz = 1000"), 23, "`status_rate_hz` must lie in [0.4, 100] Hz"),
        (edit("ceiling = 2.0", "ceiling = 1e300"), 15, "`ceiling` must be at most 20 metres"),
        (
            edit("ceiling = 2.0", "ceiling = 2.0\nflight_altitude = 1e300"),
            16,
            "`flight_altitude` must lie in [0.2, 20] metres",
        ),
        (
            edit("max = [2.0, 2.0]", "max = [2000.0, 2000.0]"),
            14,
            "arena `max` [2000.0, 2000.0] must lie within ±100 m",
        ),
        (edit("min = [-2.0, -2.0]", "min = [-2e300, -2.0]"), 13, "must lie within ±100 m"),
        (edit("radius = 0.3", "radius = 1e300"), 16, "must be a positive number of metres up to 300"),
        (
            edit("center = [0.0, 0.0]", "center = [1e300, 0.0]"),
            16,
            "obstacle `center` must be finite and within ±100 m",
        ),
        (
            edit(
                "radius = 0.3 }]",
                "radius = 0.3 }, { shape = \"rect\", center = [1.5, 0.0], size = [1e9, 1.0] }]",
            ),
            16,
            "`size` must be two positive lengths up to 300 m",
        ),
        (
            edit(
                "radius = 0.3 }]",
                "radius = 0.3 }, { shape = \"rect\", center = [1.5, 0.0], size = [0.1, 0.1], yaw_deg = 1e300 }]",
            ),
            16,
            "`yaw_deg` must lie in [-360, 360] degrees",
        ),
        (
            edit("channel = 76", "channel = 76\nbudget = 1e300"),
            11,
            "`budget` must be at most 2000 packets per second",
        ),
        (
            edit("channel = 76", "channel = 76\npose_rate_hz = 0.001"),
            11,
            "`pose_rate_hz` must lie in [1, 120]",
        ),
        (
            edit("server = \"192.168.1.10\"", "server = \"192.168.1.10\"\nrate_hz = 0.5"),
            3,
            "`rate_hz` must lie in [1, 1000] Hz",
        ),
    ];
    for (text, line, fragment) in cases {
        let (l, msg) = one_error(&text);
        assert!(msg.contains(fragment), "expected `{fragment}`, got `{msg}`");
        assert_eq!(l, line, "{msg}");
    }
    // The bounds themselves pass.
    let edges = [
        planner("rate_hz = 4\nspeed = 1\nlookahead_s = 5\ncorrelation_s = 3600"),
        safety(
            "pose_stale_s = 1\npose_lost_s = 5\nlink_lost_s = 2\nland_timeout_s = 120\ntakeoff_timeout_s = 60",
        ),
        // The least landing time a flight can have: a 0.2 m descent and the firmware's 3 s to report it.
        format!("{BASE}[defaults]\ntakeoff_height = 0.2\n[safety]\nland_timeout_s = 3.7\n"),
        drone("log_rate_hz = 0.4\nstatus_rate_hz = 100\ntakeoff_height = 0.2\nstart_tolerance = 1"),
    ];
    for text in edges {
        assert_eq!(errors(&text), [], "{text}");
    }
}

#[test]
fn how_rpf_reads_its_gains() {
    let planner = |extra: &str| {
        let c = check_str(&edit("method = \"apf\"", &format!("method = \"rpf\"\n{extra}")), "t.toml");
        (c.fleet.map(|f| f.planner.gains), c.diagnostics.items)
    };
    let (g, d) = planner("correlation_s = 2.5\nseed = 7");
    assert_eq!(g, Some(crate::Gains::Sampled { correlation_s: 2.5, seed: 7 }));
    assert!(d.is_empty(), "{d:?}");
    let (g, d) = planner("gains = \"mean\"");
    assert_eq!((g, d.len()), (Some(crate::Gains::Mean), 0));
    // Keys that only sampled gains read are a warning with the mean, not silently ignored.
    let (g, d) = planner("gains = \"mean\"\nseed = 3");
    assert_eq!(g, Some(crate::Gains::Mean));
    assert!(d.len() == 1 && d[0].severity == crate::Severity::Warning, "{d:?}");
    assert!(d[0].message.contains("`seed` only matters with gains = \"sampled\""), "{d:?}");
    let (l, m) = one_error(&edit("method = \"apf\"", "method = \"rpf\"\ngains = \"random\""));
    assert!(l == 20 && m.contains("unknown `gains` = \"random\""), "{l} {m}");
    let (l, m) = one_error(&edit("method = \"apf\"", "method = \"rpf\"\ncorrelation_s = 0"));
    assert!(l == 20 && m.contains("`correlation_s` must be a positive number of seconds"), "{l} {m}");
    let (l, m) = one_error(&edit("method = \"apf\"", "method = \"rpf\"\nseed = -1"));
    assert_eq!(l, 20, "{m}");
}

#[test]
fn channels_outside_the_band_warn() {
    let c =
        check_str(&edit("channel = 76", "channel = 90").replace("radio://1/76", "radio://1/90"), "t.toml");
    assert!(c.fleet.is_some());
    let w = &c.diagnostics.items[0];
    assert_eq!(w.severity, crate::Severity::Warning);
    assert!(w.message.contains("channel 90 (2490 MHz) is outside the 2400–2483.5 MHz band"), "{w:?}");
    assert!(check_str(BASE, "t.toml").diagnostics.items.is_empty());
}

#[test]
fn channels_above_125_are_refused() {
    let e = errors(&edit("channel = 76", "channel = 126"));
    assert!(e.contains(&(10, "channel 126 is above 125".to_owned())), "{e:#?}");
}

#[test]
fn a_bad_default_is_reported_once() {
    let (l, m) = one_error(&format!("{BASE}[defaults]\nstart_tolerance = -1\n"));
    assert!(l == 39 && m.contains("`start_tolerance` must be a positive"), "{l} {m}");
}

#[test]
fn one_bad_altitude_is_one_error_naming_every_drone() {
    let (l, m) = one_error(&edit("ceiling = 2.0", "ceiling = 2.0\nflight_altitude = 1.9"));
    assert_eq!(l, 16);
    assert!(m.starts_with("drones \"cf1\", \"cf2\", \"cf3\" would fly at 1.9 m"), "{m}");
    let (l, m) = one_error(&format!("{BASE}[defaults]\ntakeoff_height = 1.85\n"));
    assert!(l == 39 && m.contains("would fly at 1.85 m"), "{l} {m}");
}

#[test]
fn uris_must_parse_and_name_a_radio() {
    let (l, m) = one_error(&edit("E7E7E7E701", "E7E7E7E7E701"));
    assert!(l == 23 && m.contains("bad URI: address"), "{l} {m}");
    let (l, m) = one_error(&edit("radio://0/80/2M/E7E7E7E702", "radio://2/80/2M/E7E7E7E702"));
    assert!(l == 29 && m == "no [[radio]] has dongle 2 on channel 80", "{l} {m}");
    let c = check_str(&edit("radio://0/80/2M/E7E7E7E702", "radio://0/84/2M/E7E7E7E702"), "t.toml");
    let d = &c.diagnostics.items[0];
    assert!(d.help.as_deref().unwrap_or("").contains("dongle 0 is on channel 80"), "{d:?}");
    let (l, m) = one_error(&edit("radio://0/80/2M/E7E7E7E702", "radio://0/80/1M/E7E7E7E702"));
    assert!(l == 29 && m.contains("datarate 1M differs"), "{l} {m}");
}

#[test]
fn a_fleet_over_udp_needs_no_radio_and_mixes_with_radio_drones() {
    let udp = BASE
        .replace("[[radio]]\ndongle = 0\nchannel = 80\n", "")
        .replace("[[radio]]\ndongle = 1\nchannel = 76\n", "")
        .replace("radio://0/80/2M/E7E7E7E701", "udp://127.0.0.1:19850")
        .replace("radio://0/80/2M/E7E7E7E702", "udp://127.0.0.1:19851")
        .replace("radio://1/76/2M/E7E7E7E703", "udp://[::1]:19852");
    let c = crate::check_str(&udp, "t.toml");
    let f = c.fleet.unwrap_or_else(|| panic!("{:?}", c.diagnostics.items));
    assert!(f.radios.is_empty() && f.drones.iter().all(|d| d.radio.is_none()));
    assert_eq!(f.drones[2].uri.to_string(), "udp://[::1]:19852");
    // Mixed: the radio drones keep their radio and its budget, the UDP one has neither.
    let mixed = edit("radio://1/76/2M/E7E7E7E703", "udp://127.0.0.1:19850");
    let f = crate::check_str(&mixed, "t.toml").fleet.unwrap();
    assert_eq!(f.drones.iter().map(|d| d.radio).collect::<Vec<_>>(), [Some(0), Some(0), None]);
    assert_eq!(crate::budget::load(&f, 1).drones, 0);
    // A radio drone still needs its [[radio]]: the error is at its URI.
    let (l, m) = one_error(&udp.replacen("udp://127.0.0.1:19851", "radio://0/80/2M/E7E7E7E702", 1));
    assert!(l == 23 && m.contains("drone \"cf2\" flies through a Crazyradio"), "{l} {m}");
}

#[test]
fn missing_sections_are_named_together() {
    let text = "[planner]\nmethod = \"apf\"\n";
    let e = errors(text);
    let msgs: Vec<_> = e.iter().map(|(_, m)| m.as_str()).collect();
    assert_eq!(
        msgs,
        [
            "the fleet file has no [[drone]]",
            "the fleet file has no [[radio]]",
            "the fleet file has no [arena] section",
            "the fleet file has no [mocap] section",
        ]
    );
}
