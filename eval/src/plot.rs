//! Eval's trajectory plots: one SVG per scenario × method, of the first seed's run.

use rpf_kinematic::{Episode, Scenario};
use rpf_planner::MethodName;
use rpf_plot::{Backdrop, Layout, Plot, PlotError, Title, Track, square_view};

/// The plots' size and room around the chart, px: square, so that the square view keeps one
/// scale on both axes.
const LAYOUT: Layout =
    Layout { size_px: (760, 776), title: Title::Caption, margin_px: 12, x_labels_px: 32, y_labels_px: 40 };

/// Points per path a plot keeps at most, about.
const MAX_POINTS: usize = 400;

/// The trajectories of `episode` as an SVG document: obstacles in grey, one colour per
/// robot, starts as dots and goals as crosses, the run's figures in the title.
pub(crate) fn trajectories(
    scenario: &Scenario,
    method: MethodName,
    seed: u64,
    episode: &Episode,
) -> Result<String, PlotError> {
    let layout = &episode.layout;
    let corners = layout.arena.iter().flat_map(|(a, b)| [a, b]);
    let view = square_view(episode.paths.iter().flatten().chain(&layout.goals).chain(corners));
    let m = &episode.metrics;
    let title = format!(
        "{} · {method} · seed {seed}: {}/{} arrived, {} collisions, l = {:.2} m, ξ = {:.3}",
        scenario.name,
        m.arrived,
        m.robots,
        m.collisions_robot + m.collisions_obstacle,
        m.travel_distance,
        m.smoothness
    );
    let tracks = episode
        .paths
        .iter()
        .enumerate()
        .map(|(i, path)| Track {
            color: i,
            path,
            start: path.first().copied(),
            name: None,
            goals: layout.goals.get(i..=i).unwrap_or_default(),
        })
        .collect();
    rpf_plot::svg(&Plot {
        title: &title,
        layout: LAYOUT,
        view,
        backdrop: layout.obstacles.items().iter().map(Backdrop::Obstacle).collect(),
        tracks,
        max_points: Some(MAX_POINTS),
    })
}
