use super::*;
use crate::scenario::suite::SUITES;
use rpf_planner::Obstacle;

fn family(name: &str) -> Family {
    Family::parse(name).unwrap_or_else(|e| panic!("{e}"))
}

fn instance(name: &str, seed: u64) -> Scenario {
    family(name).instance(seed).unwrap_or_else(|e| panic!("{e}"))
}

/// Every family of every suite, and a few more sizes.
fn names() -> Vec<&'static str> {
    let mut v: Vec<&str> =
        SUITES.iter().flat_map(|s| s.members.iter().copied()).filter(|m| Family::looks_like(m)).collect();
    v.extend([
        "circle-2-r0.5",
        "open-1-w2",
        "clutter-32-w12-o30",
        "funnel-2-w0.4",
        "lab-21",
        "labroom-12",
        "grid-9-s0.4",
    ]);
    v.retain(|m| crate::scenario::BUILT_IN.iter().all(|(b, _)| b != m));
    v
}

#[test]
fn names_parse_and_bad_ones_say_why() {
    assert_eq!(family("circle-24-r8").robot_count(), 24);
    assert_eq!(family("door-6-w1.2").kind, Kind::Passage { n: 6, width: 1.2, length: 0.2, one_way: false });
    for (name, says) in [
        ("spiral-4-r1", "no family `spiral`"),
        ("circle-x-r1", "number of robots"),
        ("circle-8", "1 parameter(s) after N, found 0"),
        ("circle-8-w3", "should start with `r`"),
        ("circle-8-rx", "not a number"),
        ("circle-8-rinf", "not a number"),
        ("circle-200-r30", "N must lie in 2..=128"),
        ("open-0-w5", "N must lie in 1..=64"),
        ("clutter-8-w10-o2.5", "o must be a whole number"),
        ("clutter-8-w100-o2", "w must lie in [2, 40]"),
        ("door-5-w1", "N must be a multiple of 2"),
        ("door-6-w0.3", "w must lie in [0.4, 5]"),
        ("cross-8-s3-a90-l1", "s must be 2 or 4"),
        ("cross-6-s4-a90-l1", "N must be a multiple of 4"),
        ("parked-8-g0.1", "g must lie in [0.4, 1]"),
    ] {
        let e = Family::parse(name).unwrap_err();
        assert!(matches!(e, ScenarioError::Family { .. }), "{name}: {e:?}");
        assert!(e.to_string().contains(says) && e.to_string().contains(name), "{name}: {e}");
    }
    assert!(Family::looks_like("door-6-w1.2") && !Family::looks_like("scenarios/x.toml"));
}

#[test]
fn instances_are_deterministic_per_seed_and_random_families_vary() {
    for name in names() {
        let f = family(name);
        assert_eq!(f.instance(3).unwrap(), f.instance(3).unwrap(), "{name}");
        let s = f.instance(3).unwrap();
        assert_eq!(s.robot_count(), f.robot_count(), "{name}");
        assert_eq!(s.layout(7).unwrap(), s.layout(7).unwrap(), "{name}");
    }
    for name in ["open-16-w8", "clutter-10-w10-o10", "labroom-8", "circle-8-r3.5"] {
        let (a, b) = (instance(name, 1), instance(name, 2));
        assert_ne!(legs(&a), legs(&b), "{name}");
    }
    let (a, b) = (instance("clutter-10-w10-o10", 1), instance("clutter-10-w10-o10", 2));
    assert_ne!(a.obstacles, b.obstacles);
}

/// The rules of the module's documentation, checked here from scratch on the perturbed
/// layout rather than by [`check`].
#[test]
fn every_instance_keeps_separation_clearance_and_reachability() {
    for name in names() {
        for seed in 0..3 {
            let s = instance(name, seed);
            let l = s.layout(seed).unwrap();
            let slack = 2.0 * s.start_perturbation + 1e-9;
            for i in 0..l.starts.len() {
                for j in 0..i {
                    assert!(
                        (l.starts[i] - l.starts[j]).norm() >= MIN_SEPARATION - slack,
                        "{name} {seed}: starts {j}, {i}"
                    );
                    assert!(
                        (l.goals[i] - l.goals[j]).norm() >= MIN_SEPARATION - 1e-9,
                        "{name} {seed}: goals {j}, {i}"
                    );
                }
                for p in [l.starts[i], l.goals[i]] {
                    let d = l.obstacles.nearest(&p).map_or(f64::INFINITY, |n| n.distance);
                    assert!(d >= MIN_CLEARANCE - slack, "{name} {seed}: robot {i} {d}");
                }
            }
            assert!(s.max_steps >= 1000);
            let longest = l.starts.iter().zip(&l.goals).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
            assert!(
                s.max_steps as f64 * 0.05 >= 3.0 * longest - 0.05,
                "{name}: {} steps for {longest} m",
                s.max_steps
            );
            if let Some((lo, hi)) = l.arena {
                let grid = Grid::new(lo, hi, &l.obstacles, 0.1);
                for (i, (a, b)) in l.starts.iter().zip(&l.goals).enumerate() {
                    assert!(grid.connected(a, b), "{name} {seed}: robot {i} cannot reach its goal");
                }
            }
        }
    }
}

#[test]
fn random_arenas_keep_every_gap_at_least_4r() {
    for name in ["clutter-10-w10-o10", "clutter-32-w14-o28", "clutter-32-w12-o30", "clutter-4-w5-o4"] {
        for seed in 0..6 {
            let s = instance(name, seed);
            let l = s.layout(seed).unwrap();
            let (lo, hi) = l.arena.unwrap();
            let items: Vec<&Obstacle> =
                l.obstacles.items().iter().filter(|o| !matches!(o, Obstacle::Border { .. })).collect();
            let kinds = |circle: bool| {
                items.iter().filter(|o| matches!(o, Obstacle::Circle { .. }) == circle).count()
            };
            assert_eq!(items.len(), s.obstacles.len());
            if items.len() >= 10 {
                assert!(kinds(true) > 0 && kinds(false) > 0, "{name} {seed}: cylinders and boxes");
            }
            for (i, a) in items.iter().enumerate() {
                assert!(wall_gap(a, lo, hi) >= MIN_GAP - 1e-9, "{name} {seed}: obstacle {i} and the wall");
                for (j, b) in items.iter().enumerate().take(i) {
                    assert!(gap(a, b) >= MIN_GAP - 1e-9, "{name} {seed}: obstacles {j} and {i}");
                }
            }
        }
    }
}

#[test]
fn an_unpassable_request_is_refused_with_a_typed_error() {
    // Forty obstacles with 0.4 m gaps do not fit in a 3 m room.
    let e = family("clutter-8-w3-o40").instance(0).unwrap_err();
    assert!(
        matches!(e, ScenarioError::Unpassable { seed: 0, attempts: random::LAYOUT_ATTEMPTS, .. }),
        "{e:?}"
    );
    assert!(e.to_string().contains("no passable layout"), "{e}");
    // 64 robots 0.5 m apart with 1.2 m of travel do not fit in a 3 m room either.
    assert!(matches!(family("open-64-w3").instance(1), Err(ScenarioError::Unpassable { .. })));
    // Fixed layouts that break a rule are refused by name: robots 0.2 m apart on the
    // circle, a ring too crowded in the lab.
    for name in ["circle-64-r2", "lab-32"] {
        let e = family(name).instance(0).unwrap_err();
        assert!(matches!(&e, ScenarioError::Family { name: n, .. } if n == name), "{e:?}");
        assert!(e.to_string().contains("apart"), "{e}");
    }
}

#[test]
fn circles_swap_to_the_antipode() {
    let s = instance("circle-24-r8", 0);
    for (a, b) in legs(&s) {
        assert!((a.norm() - 8.0).abs() < 1e-9 && (a + b).norm() < 1e-9);
    }
    assert_eq!(s.max_steps, 1000);
    assert_eq!(instance("circle-64-r16", 0).max_steps, 1920);
}

#[test]
fn crossing_streams_meet_in_the_middle_in_lanes() {
    let s = instance("cross-4-s2-a90-l1", 0);
    let l = legs(&s);
    assert_eq!(l.len(), 4);
    // Stream 0 flies +x in lanes y = ±0.5, stream 1 flies +y in lanes x = ±0.5, both 3 m out.
    for (k, (a, b)) in l.iter().enumerate() {
        let d = (b - a).normalize();
        let expected = if k < 2 { Vec2::x() } else { Vec2::y() };
        assert!((d - expected).norm() < 1e-9, "{k}");
        assert!(((a + b) / 2.0).norm() - 0.5 < 1e-9 && (b - a).norm() > 5.9);
    }
    assert!(((l[1].0 - l[0].0).norm() - 1.0).abs() < 1e-9);
    let four = legs(&instance("cross-16-s4-a90-l1", 0));
    let headings: Vec<f64> =
        four.iter().step_by(4).map(|(a, b)| (b - a).y.atan2((b - a).x).to_degrees()).collect();
    for (h, e) in headings.iter().zip([0.0, 90.0, 180.0, -90.0]) {
        assert!((h - e).abs() < 1e-6 || (h.abs() - 180.0).abs() < 1e-6 && e == 180.0, "{headings:?}");
    }
}

#[test]
fn doors_corridors_and_funnels_have_one_opening_of_the_width_asked() {
    for (name, width, length) in
        [("door-6-w1.2", 1.2, 0.2), ("corridor-8-w0.8-l3", 0.8, 3.0), ("funnel-16-w0.8", 0.8, 0.2)]
    {
        let s = instance(name, 0);
        let [ObstacleSpec::Rect { center: a, size: sa, .. }, ObstacleSpec::Rect { center: b, size: sb, .. }] =
            s.obstacles.as_slice()
        else {
            panic!("{name}: two wall pieces")
        };
        assert!(((a[1] - sa[1] / 2.0) - (b[1] + sb[1] / 2.0) - width).abs() < 1e-9, "{name}");
        assert!((sa[0] - length).abs() < 1e-9 && a[0] == 0.0);
        let arena = s.arena.as_ref().unwrap();
        assert!((a[1] + sa[1] / 2.0 - arena.max[1]).abs() < 1e-9, "{name}: the wall meets the border");
        // Everyone crosses the wall.
        assert!(legs(&s).iter().all(|(p, q)| p.x * q.x < 0.0), "{name}");
    }
    let funnel = legs(&instance("funnel-16-w0.8", 0));
    assert!(funnel.iter().all(|(p, _)| p.x < 0.0), "one way");
}

#[test]
fn parked_partners_arrive_first_beside_or_on_the_path_to_a_goal() {
    let l = legs(&instance("parked-8-g0.5", 0));
    for k in 0..4 {
        let ((s, g), (ps, pg)) = (l[2 * k], l[2 * k + 1]);
        assert!(((pg - g).norm() - 0.5).abs() < 1e-9);
        assert!((ps - pg).norm() < (g - s).norm() / 4.0, "the partner arrives first");
        let on_path = ((pg - s).norm() + (g - pg).norm() - (g - s).norm()).abs() < 1e-9;
        assert_eq!(on_path, k % 2 == 1, "lane {k}");
    }
}

#[test]
fn wall_goals_lie_the_gap_from_a_wall() {
    let s = instance("wallgoal-12-g0.25", 0);
    let l = s.layout(0).unwrap();
    for g in &l.goals {
        assert!((l.obstacles.nearest(g).unwrap().distance - 0.25).abs() < 1e-9);
    }
    assert!(legs(&s).iter().all(|(a, b)| (a - b).norm() > 2.0), "goals across the room");
}

#[test]
fn the_lab_family_is_the_default_fleets_room() {
    let lab = crate::scenario::Scenario::load("lab-6").unwrap();
    let family = instance("lab-6", 0);
    assert_eq!(family.obstacles, lab.obstacles);
    assert_eq!(family.arena, lab.arena);
    let built_in = lab.layout(0).unwrap();
    for ((a, b), (c, d)) in legs(&family).iter().zip(built_in.starts.iter().zip(&built_in.goals)) {
        assert!((a - c).norm() < 0.02 && (b - d).norm() < 0.01, "lab-6 rounds the ring to the centimetre");
    }
}

#[test]
fn grids_and_lines_permute_their_own_places() {
    for name in ["grid-16-s1", "grid-9-s0.4", "line-8-s0.6"] {
        let l = legs(&instance(name, 0));
        let mut starts: Vec<(i64, i64)> =
            l.iter().map(|(a, _)| ((a.x * 1e6).round() as i64, (a.y * 1e6).round() as i64)).collect();
        let mut goals: Vec<(i64, i64)> =
            l.iter().map(|(_, b)| ((b.x * 1e6).round() as i64, (b.y * 1e6).round() as i64)).collect();
        starts.sort_unstable();
        goals.sort_unstable();
        assert_eq!(starts, goals, "{name}");
    }
    let g = legs(&instance("grid-16-s1", 0));
    assert!(g.iter().all(|(a, b)| (a + b).norm() < 1e-9), "a full grid turns by 180°");
}

/// Whether the straight way from `a` to `b` runs through an obstacle (sampled every cm).
fn blocked(s: &Scenario, a: Vec2, b: Vec2) -> bool {
    let obstacles = s.obstacles();
    let n = ((b - a).norm() / 0.01).ceil() as usize;
    (0..=n).any(|k| {
        let p = a + (b - a) * (k as f64 / n as f64);
        obstacles
            .items()
            .iter()
            .any(|o| !matches!(o, Obstacle::Border { .. }) && o.surface(&p).distance < 0.0)
    })
}

#[test]
fn the_map_families_lay_out_every_seed_a_suite_runs_and_change_with_it() {
    for name in names()
        .into_iter()
        .filter(|n| ["utrap", "sbend", "rooms", "hall", "pack"].iter().any(|k| n.starts_with(k)))
    {
        let first = instance(name, 0);
        for seed in 0..20 {
            let s = instance(name, seed);
            assert!(check(&s).is_ok(), "{name} {seed}");
            if seed > 0 {
                assert_ne!(legs(&s), legs(&first), "{name}: seed {seed} is seed 0's layout");
            }
        }
    }
}

#[test]
fn traps_s_bends_and_off_centre_doors_block_every_straight_way() {
    for name in [
        "utrap-6-w2.2-d1.6",
        "utrap-4-w2-d1.2",
        "sbend-4-w0.8-l6",
        "rooms-12-w0.7-o1.4",
        "hall-4-w0.44-l4-o1.2",
    ] {
        for seed in 0..5 {
            let s = instance(name, seed);
            for (i, (a, b)) in legs(&s).into_iter().enumerate() {
                assert!(blocked(&s, a, b), "{name} {seed}: robot {i} flies straight to its goal");
            }
        }
    }
    // A U's goals lie behind its bottom: the straight way enters the mouth first.
    let s = instance("utrap-4-w2-d1.2", 3);
    assert!(s.obstacles.len() == 3 && s.arena.is_some());
}

#[test]
fn a_pack_gathers_a_ring_into_a_grid_of_the_spacing_asked() {
    let s = instance("pack-16-s0.5-r4", 7);
    let legs = legs(&s);
    assert_eq!(legs.len(), 16);
    for (start, goal) in &legs {
        assert!((start.norm() - 4.0).abs() < 0.02, "{start}");
        // Cells at ±0.25 and ±0.75 m on both axes.
        for c in [goal.x, goal.y] {
            assert!([0.25, 0.75].iter().any(|v| (c.abs() - v).abs() < 1e-9), "{goal}");
        }
    }
    let least = legs
        .iter()
        .enumerate()
        .flat_map(|(i, a)| legs[..i].iter().map(move |b| (a.1 - b.1).norm()))
        .fold(f64::INFINITY, f64::min);
    assert!((least - 0.5).abs() < 1e-9, "{least}");
    // Which robot takes which cell is drawn per seed.
    assert_ne!(
        super::legs(&instance("pack-16-s0.5-r4", 8)).iter().map(|l| l.1).collect::<Vec<_>>(),
        legs.iter().map(|l| l.1).collect::<Vec<_>>()
    );
}
