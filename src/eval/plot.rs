//! Trajectory plots: one SVG per scenario × method, obstacles in grey, one colour per
//! robot, starts as dots and goals as crosses.

use std::path::Path;

use plotters::prelude::*;
use rpf_planner::{MethodName, Obstacle, Vec2};
use rpf_sim::{Episode, Scenario};

/// Distinct colours for up to ten robots; more robots reuse them.
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Writes the trajectories of `episode` to `path`.
pub fn trajectories(
    path: &Path,
    scenario: &Scenario,
    method: MethodName,
    seed: u64,
    episode: &Episode,
) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let (lo, hi) = bounds(episode);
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
    let root = SVGBackend::new(path, (760, 776)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 15))
        .margin(12)
        .x_label_area_size(32)
        .y_label_area_size(40)
        .build_cartesian_2d(lo.x..hi.x, lo.y..hi.y)?;
    chart.configure_mesh().x_desc("x (m)").y_desc("y (m)").light_line_style(WHITE.mix(0.0)).draw()?;

    let grey = RGBColor(150, 150, 150);
    for o in episode.layout.obstacles.items() {
        match o {
            Obstacle::Border { min, max } => {
                let corners =
                    [(min.x, min.y), (max.x, min.y), (max.x, max.y), (min.x, max.y), (min.x, min.y)];
                chart
                    .draw_series(std::iter::once(PathElement::new(corners.to_vec(), grey.stroke_width(3))))?;
            }
            _ => {
                let outline: Vec<(f64, f64)> = o.outline(48).iter().map(|p| (p.x, p.y)).collect();
                chart.draw_series(std::iter::once(Polygon::new(outline, grey.mix(0.7).filled())))?;
            }
        }
    }
    for (i, p) in episode.paths.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        chart.draw_series(LineSeries::new(thinned(p).map(|q| (q.x, q.y)), color.stroke_width(2)))?;
        if let Some(s) = p.first() {
            chart.draw_series(std::iter::once(Circle::new((s.x, s.y), 4, color.filled())))?;
        }
        let g = episode.layout.goals[i];
        chart.draw_series(std::iter::once(Cross::new((g.x, g.y), 6, color.stroke_width(2))))?;
    }
    root.present()?;
    Ok(())
}

/// Points of a path drawn: at most about [`MAX_POINTS`], the last always, so that a plot of
/// 64 robots over 2000 steps stays a small file (a step is 5 cm; one point in a few loses
/// nothing at the plot's scale).
fn thinned(path: &[Vec2]) -> impl Iterator<Item = &Vec2> {
    let every = path.len().div_ceil(MAX_POINTS).max(1);
    let last = path.len().saturating_sub(1);
    path.iter().enumerate().filter(move |(k, _)| k % every == 0 || *k == last).map(|(_, p)| p)
}

/// Points per path a plot keeps at most, about.
const MAX_POINTS: usize = 400;

/// A square view holding the arena, the paths and the goals, with a margin.
fn bounds(episode: &Episode) -> (Vec2, Vec2) {
    let mut lo = Vec2::repeat(f64::INFINITY);
    let mut hi = Vec2::repeat(f64::NEG_INFINITY);
    let mut take = |p: &Vec2| {
        lo = lo.inf(p);
        hi = hi.sup(p);
    };
    episode.paths.iter().flatten().for_each(&mut take);
    episode.layout.goals.iter().for_each(&mut take);
    if let Some((a, b)) = &episode.layout.arena {
        take(a);
        take(b);
    }
    if !lo.x.is_finite() {
        return (Vec2::repeat(-1.0), Vec2::repeat(1.0));
    }
    let center = (lo + hi) / 2.0;
    let half = ((hi - lo).max() / 2.0).max(0.5) * 1.08;
    (center - Vec2::repeat(half), center + Vec2::repeat(half))
}
