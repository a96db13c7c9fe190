//! The flight summary's plot: one arena at one scale on both axes, its geofence, its
//! obstacles and the drones' tracks, under a title band. The station says what is shown
//! (as plain values, [`ArenaPlot`]); the sizes and the drawing are this crate's.

use rpf_planner::{Obstacle, Vec2};

use crate::{Backdrop, Layout, Plot, PlotError, Title, Track, fitted_view, svg};

/// Width of the plot itself, px; its height follows the arena's aspect within
/// [`MIN_PLOT_PX`, `MAX_PLOT_PX`] (a long corridor is widened rather than drawn as a sliver).
const PLOT_WIDTH_PX: u32 = 640;
const MIN_PLOT_PX: u32 = 320;
const MAX_PLOT_PX: u32 = 960;
/// The title band above the chart, the chart's margin and its axis label areas, px.
const TITLE_PX: u32 = 30;
const MARGIN_PX: u32 = 12;
const X_LABELS_PX: u32 = 32;
const Y_LABELS_PX: u32 = 44;

/// What an arena's plot shows: the flight summary's trajectories.
#[derive(Clone, Debug, PartialEq)]
pub struct ArenaPlot<'a> {
    /// The title, in a band above the chart.
    pub title: &'a str,
    /// The arena's lower and upper corners, m: a thick grey frame.
    pub arena: (Vec2, Vec2),
    /// The geofence's lower and upper corners, m: a thin red frame.
    pub fence: (Vec2, Vec2),
    /// The obstacles, filled grey; a border among them is left out, the arena's frame
    /// draws it.
    pub obstacles: &'a [Obstacle],
    /// Each drone's path, start, name and goals, drawn over the rest.
    pub tracks: Vec<Track<'a>>,
}

/// `plot` as an SVG document: the view holds the arena and every track's points (at one
/// scale on both axes, [`fitted_view`]); every point of every path is drawn.
pub fn arena_svg(plot: &ArenaPlot<'_>) -> Result<String, PlotError> {
    let (min, max) = plot.arena;
    let points = plot.tracks.iter().flat_map(|t| t.start.iter().chain(t.goals.iter()).chain(t.path.iter()));
    let (lo, hi, chart_px) = fitted_view(min, max, points, PLOT_WIDTH_PX, MIN_PLOT_PX..=MAX_PLOT_PX);
    let size_px =
        (chart_px.0 + 2 * MARGIN_PX + Y_LABELS_PX, chart_px.1 + TITLE_PX + 2 * MARGIN_PX + X_LABELS_PX);
    let mut backdrop =
        vec![Backdrop::Arena { min, max }, Backdrop::Fence { min: plot.fence.0, max: plot.fence.1 }];
    // The arena frame is drawn above; a border among the obstacles would draw it twice.
    backdrop.extend(
        plot.obstacles.iter().filter(|o| !matches!(o, Obstacle::Border { .. })).map(Backdrop::Obstacle),
    );
    svg(&Plot {
        title: plot.title,
        layout: Layout {
            size_px,
            title: Title::Band { height_px: TITLE_PX },
            margin_px: MARGIN_PX,
            x_labels_px: X_LABELS_PX,
            y_labels_px: Y_LABELS_PX,
        },
        view: (lo, hi),
        backdrop,
        tracks: plot.tracks.clone(),
        max_points: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{FENCE, GREY, PALETTE, Rgb};

    fn hex(c: Rgb) -> String {
        format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
    }

    /// Arena ±2 m, fence ±1.8 m, a circle and a border; two drones, the second coloured
    /// as the fleet's third.
    fn plot<'a>(obstacles: &'a [Obstacle], paths: &'a [Vec<Vec2>; 2], goals: &'a [Vec2; 2]) -> ArenaPlot<'a> {
        ArenaPlot {
            title: "2 drones · 0.8 s · 1/2 arrived · 0 collisions",
            arena: (Vec2::new(-2.0, -2.0), Vec2::new(2.0, 2.0)),
            fence: (Vec2::new(-1.8, -1.8), Vec2::new(1.8, 1.8)),
            obstacles,
            tracks: vec![
                Track {
                    color: 0,
                    path: &paths[0],
                    start: paths[0].first().copied(),
                    name: Some("cf1"),
                    goals: &goals[..1],
                },
                Track {
                    color: 2,
                    path: &paths[1],
                    start: paths[1].first().copied(),
                    name: Some("cf3"),
                    goals: &goals[1..],
                },
            ],
        }
    }

    #[test]
    fn it_draws_the_arena_the_fence_the_obstacles_and_each_drone_in_its_colour() {
        let obstacles = [
            Obstacle::Circle { center: Vec2::zeros(), radius: 0.3 },
            Obstacle::Border { min: Vec2::new(-2.0, -2.0), max: Vec2::new(2.0, 2.0) },
        ];
        let paths = [
            vec![Vec2::new(-1.0, -1.0), Vec2::new(-0.9, -1.0), Vec2::new(-0.8, -1.0)],
            vec![Vec2::new(1.0, -1.0), Vec2::new(1.0, -0.9)],
        ];
        let goals = [Vec2::new(1.0, 1.0), Vec2::new(-1.0, 1.0)];
        let svg = arena_svg(&plot(&obstacles, &paths, &goals)).unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"), "{}", &svg[..80]);
        let lines = |colour: &str, tag: &str| {
            svg.lines().filter(|l| l.starts_with(tag) && l.contains(colour)).count()
        };
        for (name, colour) in [("cf1", PALETTE[0]), ("cf3", PALETTE[2])] {
            let colour = hex(colour);
            assert_eq!(lines(&colour, "<polyline"), 1, "one trajectory for {name} in {colour}");
            assert!(svg.contains(&format!(">\n{name}\n</text>")), "{name} is labelled");
            assert_eq!(lines(&colour, "<circle"), 1, "{name}'s start");
            assert_eq!(lines(&colour, "<line"), 2, "{name}'s goal, a cross");
        }
        assert_eq!(lines(&hex(PALETTE[1]), "<polyline"), 0, "no track has the second colour");
        assert_eq!(lines(&hex(GREY), "<polyline"), 1, "the arena, framed once though a border is listed");
        assert_eq!(lines(&hex(FENCE), "<polyline"), 1, "the fence");
        assert_eq!(svg.matches("<polygon").count(), 1, "the circle");
        assert!(svg.contains("1/2 arrived"), "the title");
    }

    #[test]
    fn the_chart_follows_the_arenas_aspect_within_bounds_and_holds_every_point() {
        let size = |p: &ArenaPlot<'_>| {
            let svg = arena_svg(p).unwrap();
            let head = svg.lines().next().unwrap().to_owned();
            let number = |key: &str| -> u32 {
                let rest = &head[head.find(key).unwrap() + key.len()..];
                rest[..rest.find('"').unwrap()].parse().unwrap()
            };
            (number("width=\""), number("height=\""))
        };
        let paths = [vec![Vec2::new(0.0, 0.0)], vec![Vec2::new(1.0, 0.0)]];
        let goals = [Vec2::new(1.0, 1.0), Vec2::new(-1.0, 1.0)];
        let square = plot(&[], &paths, &goals);
        let (w, h) = size(&square);
        assert_eq!(w, PLOT_WIDTH_PX + 2 * MARGIN_PX + Y_LABELS_PX);
        assert_eq!(
            h,
            PLOT_WIDTH_PX + TITLE_PX + 2 * MARGIN_PX + X_LABELS_PX,
            "a square arena, a square chart"
        );
        // A corridor 20 m × 1 m is widened to the least height, not drawn as a sliver.
        let corridor = ArenaPlot { arena: (Vec2::new(0.0, 0.0), Vec2::new(20.0, 1.0)), ..square.clone() };
        assert_eq!(size(&corridor).1, MIN_PLOT_PX + TITLE_PX + 2 * MARGIN_PX + X_LABELS_PX);
        // A drone that flew far outside widens the view (the chart keeps its pixel size).
        let far = [vec![Vec2::new(0.0, 0.0), Vec2::new(0.0, 9.0)], vec![Vec2::new(1.0, 0.0)]];
        let tall = plot(&[], &far, &goals);
        assert_eq!(size(&tall).1, MAX_PLOT_PX + TITLE_PX + 2 * MARGIN_PX + X_LABELS_PX);
    }
}
