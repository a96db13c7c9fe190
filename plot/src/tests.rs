use super::*;

fn layout(title: Title) -> Layout {
    Layout { size_px: (400, 420), title, margin_px: 12, x_labels_px: 32, y_labels_px: 40 }
}

fn hex(c: Rgb) -> String {
    format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
}

#[test]
fn a_plot_draws_its_backdrop_and_each_track_in_its_colour() {
    let circle = Obstacle::Circle { center: Vec2::new(0.5, 0.5), radius: 0.2 };
    let border = Obstacle::Border { min: Vec2::new(-1.0, -1.0), max: Vec2::new(2.0, 2.0) };
    let a = [Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(1.0, 1.0)];
    let b = [Vec2::new(1.0, 1.0)];
    let goals = [Vec2::new(1.0, 1.0), Vec2::new(0.0, 1.0)];
    let plot = Plot {
        title: "two robots",
        layout: layout(Title::Band { height_px: 30 }),
        view: (Vec2::new(-1.5, -1.5), Vec2::new(2.5, 2.5)),
        backdrop: vec![
            Backdrop::Obstacle(&border),
            Backdrop::Fence { min: Vec2::new(-0.8, -0.8), max: Vec2::new(1.8, 1.8) },
            Backdrop::Obstacle(&circle),
        ],
        tracks: vec![
            Track { color: 0, path: &a, start: Some(a[0]), name: Some("cf1"), goals: &goals },
            Track { color: 11, path: &b, start: Some(b[0]), name: None, goals: &[] },
        ],
        max_points: None,
    };
    let svg = svg(&plot).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    assert!(svg.contains("two robots"));
    let lines =
        |colour: &str, tag: &str| svg.lines().filter(|l| l.starts_with(tag) && l.contains(colour)).count();
    // The border and the fence as frames, the circle as a polygon.
    assert_eq!(lines(&hex(GREY), "<polyline"), 1);
    assert_eq!(lines(&hex(FENCE), "<polyline"), 1);
    assert_eq!(svg.matches("<polygon").count(), 1);
    // Track 0: its path, its start and name, two crosses (two lines each).
    let first = hex(PALETTE[0]);
    assert_eq!(lines(&first, "<circle"), 1);
    assert!(svg.contains(">\ncf1\n</text>"));
    assert_eq!(lines(&first, "<line"), 4);
    // Track 1 (colour 11 wraps to 1): one point is no line, but its start is drawn.
    let second = hex(PALETTE[1]);
    assert_eq!(lines(&second, "<polyline"), 0);
    assert_eq!(lines(&second, "<circle"), 1);
}

#[test]
fn a_caption_titles_the_chart_and_long_paths_are_thinned() {
    let path: Vec<Vec2> = (0..1000).map(|k| Vec2::new(k as f64 / 1000.0, 0.0)).collect();
    let plot = Plot {
        title: "thin",
        layout: layout(Title::Caption),
        view: square_view(path.iter()),
        backdrop: Vec::new(),
        tracks: vec![Track { color: 0, path: &path, start: None, name: None, goals: &[] }],
        max_points: Some(100),
    };
    let svg = svg(&plot).unwrap();
    assert!(svg.contains("thin"));
    let line = svg.lines().find(|l| l.starts_with("<polyline") && l.contains(&hex(PALETTE[0]))).unwrap();
    let points = line.split("points=\"").nth(1).unwrap().split('"').next().unwrap();
    // One in ten, and the last.
    assert_eq!(points.split_whitespace().count(), 101);
}

#[test]
fn thinning_keeps_the_ends_and_short_paths_whole() {
    let path: Vec<Vec2> = (0..10).map(|k| Vec2::new(k as f64, 0.0)).collect();
    assert_eq!(thinned(&path, 400).count(), 10);
    let kept: Vec<f64> = thinned(&path, 4).map(|p| p.x).collect();
    assert_eq!(kept, [0.0, 3.0, 6.0, 9.0]);
    assert_eq!(thinned(&[], 4).count(), 0);
    assert_eq!(thinned(&path, 0).count(), 2, "the ends at least");
}

#[test]
fn views_hold_their_points_at_one_scale() {
    assert_eq!(square_view([].iter()), (Vec2::repeat(-1.0), Vec2::repeat(1.0)));
    let (lo, hi) = square_view([Vec2::new(0.0, 0.0), Vec2::new(4.0, 1.0)].iter());
    assert!((hi - lo - Vec2::repeat(4.0 * 1.08)).norm() < 1e-12, "square, with its margin");
    let far = [Vec2::new(5.0, 0.0), Vec2::new(f64::NAN, 0.0)];
    let (lo, hi, px) = fitted_view(Vec2::new(-1.0, -1.0), Vec2::new(1.0, 1.0), far.iter(), 640, 320..=960);
    assert!(hi.x > 5.0 && lo.x < -1.0 && hi.x.is_finite(), "holds the finite point, skips the NaN");
    assert_eq!(px.0, 640);
    assert!((px.1 as f64) >= 320.0);
    let scale = |i: usize| (hi[i] - lo[i]) / [px.0, px.1][i] as f64;
    assert!((scale(0) - scale(1)).abs() < 1e-12, "one scale on both axes");
}
