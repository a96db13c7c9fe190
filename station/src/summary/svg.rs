//! The trajectories of a flight as an SVG: the arena, its geofence, the obstacles, and per
//! drone its start, goal, path and name, in `rpf eval`'s plot style (src/eval/plot.rs).

use plotters::coord::Shift;
use plotters::prelude::*;
use rpf_planner::{Obstacle, Vec2};

use super::FlightLog;
use crate::fleet::Fleet;

/// Distinct colours for up to ten drones (matplotlib's tab10, as `rpf eval`'s plots); more
/// drones reuse them.
pub(super) const PALETTE: [RGBColor; 10] = [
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

/// The geofence's colour: a red apart from the palette's.
const FENCE: RGBColor = RGBColor(240, 110, 110);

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

/// Why the trajectories could not be drawn (a plotters failure; with an in-memory SVG this
/// only happens on a plotters bug, but the caller should report it, not crash).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SvgError {
    /// Plotters failed to draw an element.
    #[error("drawing the trajectories: {0}")]
    Draw(String),
}

fn draw_err(e: impl std::fmt::Display) -> SvgError {
    SvgError::Draw(e.to_string())
}

impl FlightLog {
    /// The flight's trajectories over `fleet`'s arena as an SVG document, at equal scale on
    /// both axes: the arena (thick grey), the geofence (thin red, the arena shrunk by
    /// `geofence_margin`), the obstacles (grey), and per enabled drone its start (dot and
    /// name), goal (cross) and path (line) in one colour. Disabled drones are left out.
    pub fn trajectories_svg(&self, fleet: &Fleet) -> Result<String, SvgError> {
        let (lo, hi, plot) = self.view(fleet);
        let size = (plot.0 + 2 * MARGIN_PX + Y_LABELS_PX, plot.1 + TITLE_PX + 2 * MARGIN_PX + X_LABELS_PX);
        let mut out = String::new();
        {
            let root = SVGBackend::with_string(&mut out, size).into_drawing_area();
            root.fill(&WHITE).map_err(draw_err)?;
            let (top, body) = root.split_vertically(TITLE_PX);
            self.draw_title(&top, fleet)?;
            let mut chart = ChartBuilder::on(&body)
                .margin(MARGIN_PX)
                .x_label_area_size(X_LABELS_PX)
                .y_label_area_size(Y_LABELS_PX)
                .build_cartesian_2d(lo.x..hi.x, lo.y..hi.y)
                .map_err(draw_err)?;
            debug_assert_eq!(chart.plotting_area().dim_in_pixel(), plot, "the plot keeps its aspect");
            chart
                .configure_mesh()
                .x_desc("x (m)")
                .y_desc("y (m)")
                .light_line_style(WHITE.mix(0.0))
                .draw()
                .map_err(draw_err)?;
            let grey = RGBColor(150, 150, 150);
            let (a, m) = (&fleet.arena, fleet.safety.geofence_margin);
            let rect = |lo: Vec2, hi: Vec2| {
                vec![(lo.x, lo.y), (hi.x, lo.y), (hi.x, hi.y), (lo.x, hi.y), (lo.x, lo.y)]
            };
            chart
                .draw_series(std::iter::once(PathElement::new(rect(a.min, a.max), grey.stroke_width(3))))
                .map_err(draw_err)?;
            let fence = rect(a.min + Vec2::repeat(m), a.max - Vec2::repeat(m));
            chart
                .draw_series(std::iter::once(PathElement::new(fence, FENCE.stroke_width(1))))
                .map_err(draw_err)?;
            for o in &a.obstacles {
                let outline: Vec<(f64, f64)> = o.outline(48).iter().map(|p| (p.x, p.y)).collect();
                let shape = match o {
                    Obstacle::Border { .. } => continue,
                    _ => Polygon::new(outline, grey.mix(0.7).filled()),
                };
                chart.draw_series(std::iter::once(shape)).map_err(draw_err)?;
            }
            for (i, d) in fleet.drones.iter().enumerate().filter(|(_, d)| d.enabled) {
                let color = PALETTE[i % PALETTE.len()];
                let path = self.trajectory(i);
                if path.len() > 1 {
                    chart
                        .draw_series(LineSeries::new(path.iter().map(|p| (p.x, p.y)), color.stroke_width(2)))
                        .map_err(draw_err)?;
                }
                let label = EmptyElement::at((d.start.x, d.start.y))
                    + Circle::new((0, 0), 4, color.filled())
                    + Text::new(d.name.clone(), (6, -16), ("sans-serif", 13).into_font().color(&color));
                chart.draw_series(std::iter::once(label)).map_err(draw_err)?;
                // Every leg's goal: a cross each.
                let crosses = d.legs.iter().map(|g| Cross::new((g.x, g.y), 6, color.stroke_width(2)));
                chart.draw_series(crosses).map_err(draw_err)?;
            }
            root.present().map_err(draw_err)?;
        }
        Ok(out)
    }

    fn draw_title(&self, area: &DrawingArea<SVGBackend<'_>, Shift>, fleet: &Fleet) -> Result<(), SvgError> {
        let enabled = fleet.enabled().count();
        let arrived = self.tracks.iter().filter(|t| t.arrived).count();
        let duration_s = self.now.zip(self.first).map_or(0.0, |(last, first)| last - first);
        let plural = |n: usize| if n == 1 { "" } else { "s" };
        let mut title = format!(
            "{enabled} drone{} · {duration_s:.1} s · {arrived}/{enabled} arrived · {} collision{}",
            plural(enabled),
            self.collisions,
            plural(self.collisions)
        );
        if let Some(m) = self.min_separation {
            title += &format!(" · min separation {m:.2} m");
        }
        let x = (MARGIN_PX + Y_LABELS_PX) as i32;
        area.draw(&Text::new(title, (x, 10), ("sans-serif", 15))).map_err(draw_err)
    }

    /// The view (lower and upper corners, m) and the plot's size in pixels, at one scale on
    /// both axes: the arena, every path, start and goal, with a 5 % margin, widened along one
    /// axis to the plot's aspect.
    fn view(&self, fleet: &Fleet) -> (Vec2, Vec2, (u32, u32)) {
        let (mut lo, mut hi) = (fleet.arena.min, fleet.arena.max);
        let mut take = |p: &Vec2| {
            if p.iter().all(|v| v.is_finite()) {
                lo = lo.inf(p);
                hi = hi.sup(p);
            }
        };
        for (i, d) in fleet.drones.iter().enumerate().filter(|(_, d)| d.enabled) {
            take(&d.start);
            d.legs.iter().for_each(&mut take);
            self.trajectory(i).iter().for_each(&mut take);
        }
        let pad = (hi - lo).max().max(0.5) * 0.05;
        let (mut lo, mut hi) = (lo - Vec2::repeat(pad), hi + Vec2::repeat(pad));
        let span = hi - lo;
        let height =
            (PLOT_WIDTH_PX as f64 * span.y / span.x).round().clamp(MIN_PLOT_PX as f64, MAX_PLOT_PX as f64);
        let plot = (PLOT_WIDTH_PX, height as u32);
        // Metres per pixel along each axis; the larger one wins and the other axis widens.
        let scale = (span.x / plot.0 as f64).max(span.y / plot.1 as f64);
        let grow = Vec2::new(scale * plot.0 as f64 - span.x, scale * plot.1 as f64 - span.y) / 2.0;
        lo -= grow;
        hi += grow;
        (lo, hi, plot)
    }
}
