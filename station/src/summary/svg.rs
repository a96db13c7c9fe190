//! The trajectories of a flight as an SVG: the arena, its geofence, the obstacles, and per
//! drone its start, goal, path and name, drawn by rpf-plot in `rpf eval`'s plot style.

use rpf_planner::{Obstacle, Vec2};
use rpf_plot::{Backdrop, Layout, Plot, Title, Track, fitted_view};

use super::FlightLog;
use crate::fleet::Fleet;

#[cfg(test)]
pub(super) use rpf_plot::PALETTE;

/// Why the trajectories could not be drawn: rpf-plot's error.
pub use rpf_plot::PlotError as SvgError;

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

impl FlightLog {
    /// The flight's trajectories over `fleet`'s arena as an SVG document, at equal scale on
    /// both axes: the arena (thick grey), the geofence (thin red, the arena shrunk by
    /// `geofence_margin`), the obstacles (grey), and per enabled drone its start (dot and
    /// name), goal (cross) and path (line) in one colour. Disabled drones are left out.
    pub fn trajectories_svg(&self, fleet: &Fleet) -> Result<String, SvgError> {
        let enabled = || fleet.drones.iter().enumerate().filter(|(_, d)| d.enabled);
        let (a, m) = (&fleet.arena, fleet.safety.geofence_margin);
        let points = enabled().flat_map(|(i, d)| {
            std::iter::once(&d.start).chain(d.legs.iter()).chain(self.trajectory(i).iter())
        });
        let (lo, hi, plot) = fitted_view(a.min, a.max, points, PLOT_WIDTH_PX, MIN_PLOT_PX..=MAX_PLOT_PX);
        let size_px = (plot.0 + 2 * MARGIN_PX + Y_LABELS_PX, plot.1 + TITLE_PX + 2 * MARGIN_PX + X_LABELS_PX);
        let mut backdrop = vec![
            Backdrop::Arena { min: a.min, max: a.max },
            Backdrop::Fence { min: a.min + Vec2::repeat(m), max: a.max - Vec2::repeat(m) },
        ];
        // The arena frame is drawn above; a border among the obstacles would draw it twice.
        backdrop.extend(
            a.obstacles.iter().filter(|o| !matches!(o, Obstacle::Border { .. })).map(Backdrop::Obstacle),
        );
        let tracks = enabled()
            .map(|(i, d)| Track {
                color: i,
                path: self.trajectory(i),
                start: Some(d.start),
                name: Some(&d.name),
                goals: &d.legs,
            })
            .collect();
        let title = self.title(fleet);
        rpf_plot::svg(&Plot {
            title: &title,
            layout: Layout {
                size_px,
                title: Title::Band { height_px: TITLE_PX },
                margin_px: MARGIN_PX,
                x_labels_px: X_LABELS_PX,
                y_labels_px: Y_LABELS_PX,
            },
            view: (lo, hi),
            backdrop,
            tracks,
            max_points: None,
        })
    }

    /// "2 drones · 12.3 s · 2/2 arrived · 0 collisions · min separation 0.41 m".
    fn title(&self, fleet: &Fleet) -> String {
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
        title
    }
}
