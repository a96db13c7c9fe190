use crate::testkit::{BASE, edit, errors, one_error};
use crate::{budget, check_str};

#[test]
fn each_drone_too_close_is_reported_once_against_the_first() {
    // cf2 and cf3 start 0.1 m from cf1 and from each other: cf2 names cf1, cf3 names cf1.
    let text = edit("start = [1.0, -1.0]", "start = [-1.0, -0.9]").replacen(
        "start = [0.0, -1.5]",
        "start = [-0.95, -0.95]",
        1,
    );
    let e = errors(&text);
    assert_eq!(e.len(), 2, "{e:#?}");
    assert!(e[0].1.starts_with("drone \"cf2\"'s start is 0.100 m from drone \"cf1\"'s"), "{e:#?}");
    assert!(e[1].1.starts_with("drone \"cf3\"'s start is 0.071 m from drone \"cf1\"'s"), "{e:#?}");
    // Drones stacked on one spot: one report each, not one per pair.
    let mut text = BASE.split("[[drone]]").next().unwrap_or("").to_owned();
    for i in 0..300 {
        text.push_str(&format!(
            "[[drone]]\nname = \"d{i}\"\nuri = \"radio://0/80/2M/E7E7E7E7{:02X}\"\nstart = [1.0, -1.0]\ngoal = [-1.0, {:.2}]\n",
            i % 256,
            -1.5 + f64::from(i) * 0.01
        ));
    }
    let c = check_str(&text, "t.toml");
    let count = |needle: &str| c.diagnostics.items.iter().filter(|d| d.message.contains(needle)).count();
    assert_eq!(count("'s start is 0.000 m from drone \"d0\"'s"), 299);
    assert_eq!(count("'s goal is"), 299);
    assert_eq!(count("/2M/E7E7E7E700 is also drone \"d0\"'s"), 1);
    assert_eq!(count("is also drone"), 300 - 256);
}

#[test]
fn takeoffs_and_landings_fit_their_timeouts() {
    // 1.5 m at 0.4 m/s is 3.75 s: within 5 s, not within 3 s.
    let high = |extra: &str| {
        format!("{BASE}[safety]\n{extra}\n").replacen(
            "ceiling = 2.0",
            "ceiling = 2.0\nflight_altitude = 1.5",
            1,
        )
    };
    assert_eq!(errors(&high("")), []);
    let (l, m) = one_error(&high("takeoff_timeout_s = 3"));
    assert!(l == 40 && m.contains("needs 3.8 s to climb to 1.5 m at 0.4 m/s"), "{l} {m}");
    // 1.5 m at 0.3 m/s is 5 s, and 3 s for the firmware to report it down.
    let (l, m) = one_error(&high("land_timeout_s = 7.5"));
    assert!(l == 40 && m.contains("needs 5.0 s to land from 1.5 m"), "{l} {m}");
    assert_eq!(errors(&high("land_timeout_s = 8")), []);
    // With the timeout left at its default, the report points at the height.
    let text = edit("name = \"cf2\"", "name = \"cf2\"\ntakeoff_height = 1.8").replacen(
        "ceiling = 2.0",
        "ceiling = 2.5",
        1,
    );
    assert_eq!(errors(&text), []);
    let (l, m) = one_error(&text.replace("takeoff_height = 1.8", "takeoff_height = 2.1"));
    assert!(l == 29 && m.contains("drone \"cf2\" needs 5.2 s to climb to 2.1 m"), "{l} {m}");
}

#[test]
fn duplicate_names_uris_ids_and_bodies() {
    let (l, m) = one_error(&edit("name = \"cf2\"", "name = \"cf1\""));
    assert_eq!((l, m.as_str()), (28, "drone name \"cf1\" is used twice"));
    let (l, m) = one_error(&edit("E7E7E7E702", "E7E7E7E701"));
    assert_eq!((l, m.as_str()), (29, "URI radio://0/80/2M/E7E7E7E701 is also drone \"cf1\"'s"));
    let (l, m) = one_error(&edit("E7E7E7E702", "E7E7E7E801"));
    assert!(l == 29 && m.contains("address ends in 01 like drone \"cf1\"'s"), "{m}");
    let (l, m) = one_error(&edit("name = \"cf2\"", "name = \"cf2\"\nrigid_body = \"cf1\""));
    assert!(l == 29 && m == "rigid body \"cf1\" is also drone \"cf1\"'s", "{l} {m}");
    let text = edit("name = \"cf1\"", "name = \"cf1\"\nrigid_body = 3").replacen(
        "name = \"cf3\"",
        "name = \"cf3\"\nrigid_body = 3",
        1,
    );
    let (l, m) = one_error(&text);
    assert!(l == 36 && m == "rigid body id 3 is also drone \"cf1\"'s", "{l} {m}");
}

#[test]
fn the_last_byte_may_repeat_without_pose_broadcasts() {
    let text =
        edit("channel = 80", "channel = 80\npose_broadcast = false").replacen("E7E7E7E702", "E7E7E7E801", 1);
    assert!(errors(&text).is_empty());
}

#[test]
fn a_disabled_spare_may_share_the_uri_but_not_the_name() {
    let spare = "\n[[drone]]\nname = \"spare\"\nuri = \"radio://0/80/2M/E7E7E7E701\"\nstart = [-1.0, 1.5]\ngoal = [1.0, -1.5]\nenabled = false\n";
    assert!(errors(&format!("{BASE}{spare}")).is_empty());
    let (_, m) = one_error(&format!("{BASE}{}", spare.replace("\"spare\"", "\"cf3\"")));
    assert_eq!(m, "drone name \"cf3\" is used twice");
}

#[test]
fn the_same_address_through_two_dongles_is_one_drone() {
    let text = edit("channel = 76", "channel = 80").replacen(
        "radio://1/76/2M/E7E7E7E703",
        "radio://1/80/2M/E7E7E7E701",
        1,
    );
    let e = errors(&text);
    assert!(
        e.iter()
            .any(|(l, m)| *l == 35 && m.contains("address E7E7E7E701 on channel 80 is also drone \"cf1\"'s")),
        "{e:#?}"
    );
    assert!(
        e.iter().any(|(l, m)| *l == 10 && m.contains("channel 80 is within 1 MHz of dongle 0's channel 80")),
        "{e:#?}"
    );
}

#[test]
fn radios_need_two_channels_between_them_at_2m() {
    let (l, m) = one_error(&edit("channel = 76", "channel = 81").replace("radio://1/76", "radio://1/81"));
    assert_eq!(
        (l, m.as_str()),
        (10, "channel 81 is within 1 MHz of dongle 0's channel 80; at 2M the radios interfere")
    );
    let text = edit("channel = 76", "channel = 82").replace("radio://1/76", "radio://1/82");
    assert!(errors(&text).is_empty());
    let (l, m) = one_error(&edit("dongle = 1", "dongle = 0").replace("radio://1/76", "radio://0/76"));
    assert!(l == 9 && m == "dongle 0 is listed twice", "{l} {m}");
}

#[test]
fn starts_and_goals_stay_in_the_geofence_and_clear_of_obstacles() {
    let (l, m) = one_error(&edit("goal = [1.0, 1.0]", "goal = [1.9, 1.0]"));
    assert!(l == 25 && m.contains("goal [1.9, 1] is outside the geofence"), "{l} {m}");
    let (l, m) = one_error(&edit("start = [0.0, -1.5]", "start = [0.1, 0.1]"));
    assert!(l == 36 && m.contains("start is inside obstacle 1"), "{l} {m}");
    let (l, m) = one_error(&edit("start = [0.0, -1.5]", "start = [0.0, -0.35]"));
    assert!(l == 36 && m.contains("start is too close to obstacle 1"), "{l} {m}");
    let (l, m) = one_error(&edit("start = [0.0, -1.5]", "start = [-0.9, -1.1]"));
    assert!(l == 36 && m.contains("start is 0.141 m from drone \"cf1\"'s"), "{l} {m}");
    let (l, m) = one_error(&edit("goal = [-1.0, 1.0]", "goal = [1.1, 1.0]"));
    assert!(l == 31 && m.contains("goal is 0.100 m from drone \"cf1\"'s"), "{l} {m}");
    let (l, m) = one_error(&edit("name = \"cf2\"", "name = \"cf2\"\ntakeoff_height = 1.9"));
    assert!(l == 29 && m.contains("would fly at 1.9 m"), "{l} {m}");
}

#[test]
fn nothing_enabled_is_an_error() {
    let text = BASE
        .replace("goal = [1.0, 1.0]", "goal = [1.0, 1.0]\nenabled = false")
        .replace("goal = [-1.0, 1.0]", "goal = [-1.0, 1.0]\nenabled = false")
        .replace("goal = [0.0, 1.5]", "goal = [0.0, 1.5]\nenabled = false");
    let e = errors(&text);
    assert!(e.iter().any(|(_, m)| m == "no drone is enabled"), "{e:#?}");
}

#[test]
fn the_budget_counts_poses_setpoints_and_logs() {
    let f = check_str(BASE, "t.toml").fleet.unwrap();
    let l = budget::load(&f, 0);
    // 2 drones: one packed packet at 120 Hz, 2 × 10 setpoints, 2 × (10 + 1) log fetches.
    assert_eq!((l.drones, l.poses, l.setpoints, l.logs), (2, 120.0, 20.0, 22.0));
    let text = edit("channel = 80", "channel = 80\npose_orientation = true\npose_rate_hz = 100");
    let l = budget::load(&check_str(&text, "t.toml").fleet.unwrap(), 0);
    assert_eq!(l.poses, 100.0);
    let text = edit("channel = 80", "channel = 80\npose_broadcast = false");
    let f = check_str(&text, "t.toml").fleet.unwrap();
    assert_eq!(budget::load(&f, 0).poses, 240.0);
    // Unicast at 120 Hz: each drone costs 120 + 10 + 11 = 141 packets/s, so 7 fit in 1000.
    assert_eq!(budget::drones_that_fit(&f, 0), 7);
}

#[test]
fn an_overloaded_radio_says_what_to_change() {
    let mut text = edit("channel = 80", "channel = 80\npose_broadcast = false");
    for k in 4..=9 {
        text.push_str(&format!(
            "\n[[drone]]\nname = \"cf{k}\"\nuri = \"radio://0/80/2M/E7E7E7E70{k}\"\nstart = [{x}, 1.7]\ngoal = [{x}, -1.7]\n",
            x = -1.75 + 0.5 * (k - 4) as f64
        ));
    }
    let c = check_str(&text, "t.toml");
    let e: Vec<_> = c.diagnostics.items.iter().filter(|d| d.severity == crate::Severity::Error).collect();
    assert_eq!(e.len(), 1, "{}", c.diagnostics);
    let e = e.iter().find(|d| d.message.contains("packets/s")).unwrap();
    assert_eq!(c.diagnostics.position(e).line, 4);
    assert!(
        e.message.contains("needs 1128 packets/s for 8 drones, over its budget of 1000"),
        "{}",
        e.message
    );
    let help = e.help.as_deref().unwrap_or("");
    assert!(help.contains("move 1 drones") && help.contains("pose_broadcast = true"), "{help}");
}

#[test]
fn a_goal_on_another_drones_pad_is_a_warning_at_the_goal() {
    // cf3 flies to 0.05 m from cf1's start: fine while cf1 takes off, blocked if it does not.
    let text = BASE.replacen("goal = [0.0, 1.5]", "goal = [-1.0, -0.95]", 1);
    let c = check_str(&text, "t.toml");
    assert!(c.fleet.is_some(), "a warning, not an error: {}", c.diagnostics);
    let w: Vec<_> = c.diagnostics.items.iter().filter(|d| d.severity == crate::Severity::Warning).collect();
    assert_eq!(w.len(), 1, "{}", c.diagnostics);
    assert!(
        w[0].message.starts_with(
            "drone \"cf3\"'s goal is 0.050 m from drone \"cf1\"'s start, within min_separation 0.2 m"
        ),
        "{}",
        w[0].message
    );
    assert!(w[0].help.as_deref().is_some_and(|h| h.contains("stall_after_s = 20 s")), "{:?}", w[0].help);
    let line = text.lines().position(|l| l == "goal = [-1.0, -0.95]").unwrap() + 1;
    assert_eq!(c.diagnostics.position(w[0]).line, line);
    assert!(c.diagnostics.to_string().contains(&format!("t.toml:{line}:8")), "{}", c.diagnostics);
    // A drone flying back to its own start is no warning; nor is a goal 0.25 m off the pad.
    let home = BASE.replacen("goal = [0.0, 1.5]", "goals = [[0.0, 1.5], [0.0, -1.5]]", 1);
    assert!(check_str(&home, "t.toml").diagnostics.items.is_empty());
    let clear = BASE.replacen("goal = [0.0, 1.5]", "goal = [-1.0, -0.75]", 1);
    assert!(check_str(&clear, "t.toml").diagnostics.items.is_empty());
}
