//! Trajectory plots as SVG documents, in the one style that `rpf eval`'s per-run plots and
//! the station's flight summary share: obstacles in grey, the arena as a thick grey frame,
//! and per robot (or drone) one colour of [`PALETTE`] for its path (a line), its start (a
//! dot, with its name if it has one) and its goals (crosses).
//!
//! A [`Plot`] says what to draw and where; [`svg`] draws it. The callers choose the view
//! ([`square_view`] for eval's fixed-size plots, [`fitted_view`] for a plot that follows
//! the arena's aspect) and the [`Layout`] (title as a caption or in a band of its own),
//! because both outputs predate this crate and keep their shape.
//!
//! [`arena_svg`] draws the flight summary's plot from an [`ArenaPlot`]: plain values (the
//! arena's and the fence's corners, the obstacles, the tracks) that the caller takes from
//! the station's summary, so that the station's sans-IO core links no plotting library and
//! this crate knows nothing of fleets.
//!
//! [`training_curve`] draws `rpf train`'s return and success rate against the episode.
//!
//! What this crate does not do: no file I/O (the SVG is returned as a string, the caller
//! writes it), no axes other than metres, no colours per series beyond the palette.
//!
//! ```
//! use rpf_plot::{Backdrop, Layout, Plot, Title, Track, square_view, svg};
//! use rpf_planner::Vec2;
//!
//! let path = [Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.5)];
//! let goal = [Vec2::new(1.0, 0.5)];
//! let plot = Plot {
//!     title: "one robot",
//!     layout: Layout { size_px: (400, 400), title: Title::Caption, margin_px: 12, x_labels_px: 32, y_labels_px: 40 },
//!     view: square_view(path.iter()),
//!     backdrop: vec![Backdrop::Arena { min: Vec2::new(-1.0, -1.0), max: Vec2::new(2.0, 2.0) }],
//!     tracks: vec![Track { color: 0, path: &path, start: path.first().copied(), name: Some("r0"), goals: &goal }],
//!     max_points: None,
//! };
//! let text = svg(&plot)?;
//! assert!(text.starts_with("<svg") && text.contains("one robot"));
//! # Ok::<(), rpf_plot::PlotError>(())
//! ```
#![forbid(unsafe_code)]
#![deny(missing_docs)]

mod arena;
mod curve;
mod view;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use rpf_planner::{Obstacle, Vec2};

pub use arena::{ArenaPlot, arena_svg};
pub use curve::{CURVE_WINDOW, EpisodePoint, RETURN_COLOR, SUCCESS_COLOR, training_curve};
pub use view::{fitted_view, square_view};

/// A colour, 8 bits per channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rgb(pub u8, pub u8, pub u8);

impl From<Rgb> for RGBColor {
    fn from(c: Rgb) -> Self {
        RGBColor(c.0, c.1, c.2)
    }
}

/// Distinct colours for up to ten robots (matplotlib's tab10); more robots reuse them.
pub const PALETTE: [Rgb; 10] = [
    Rgb(31, 119, 180),
    Rgb(255, 127, 14),
    Rgb(44, 160, 44),
    Rgb(214, 39, 40),
    Rgb(148, 103, 189),
    Rgb(140, 86, 75),
    Rgb(227, 119, 194),
    Rgb(127, 127, 127),
    Rgb(188, 189, 34),
    Rgb(23, 190, 207),
];

/// The arena's frame and the obstacles' fill (at 70 %).
pub const GREY: Rgb = Rgb(150, 150, 150);

/// The geofence's colour: a red apart from the palette's.
pub const FENCE: Rgb = Rgb(240, 110, 110);

/// Where the title goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Title {
    /// Centred above the chart, as plotters captions it (eval's plots).
    Caption,
    /// Left-aligned with the plot in a band of its own above the chart, so the chart below
    /// keeps the pixel size its view was fitted to (the flight summary).
    Band {
        /// The band's height, px.
        height_px: u32,
    },
}

/// The document's size and the room around the chart, px.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Layout {
    /// Width and height of the whole SVG.
    pub size_px: (u32, u32),
    /// Where the title goes.
    pub title: Title,
    /// The chart's margin on every side.
    pub margin_px: u32,
    /// Height of the x-axis label area.
    pub x_labels_px: u32,
    /// Width of the y-axis label area.
    pub y_labels_px: u32,
}

/// What is drawn under the tracks, in order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Backdrop<'a> {
    /// The flight area: a thick grey frame.
    Arena {
        /// Lower corner, m.
        min: Vec2,
        /// Upper corner, m.
        max: Vec2,
    },
    /// The geofence: a thin red frame.
    Fence {
        /// Lower corner, m.
        min: Vec2,
        /// Upper corner, m.
        max: Vec2,
    },
    /// An obstacle, filled grey; a [`Obstacle::Border`] is drawn as an [`Backdrop::Arena`].
    Obstacle(&'a Obstacle),
}

/// One robot's path, start and goals.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Track<'a> {
    /// Its colour: `PALETTE[color % 10]`.
    pub color: usize,
    /// Where it went, m; drawn as a line when it has two points or more.
    pub path: &'a [Vec2],
    /// Its start, a dot.
    pub start: Option<Vec2>,
    /// Its name, written beside the start.
    pub name: Option<&'a str>,
    /// Its goals, a cross each.
    pub goals: &'a [Vec2],
}

/// Everything one plot shows.
#[derive(Clone, Debug, PartialEq)]
pub struct Plot<'a> {
    /// The title.
    pub title: &'a str,
    /// Size and room around the chart.
    pub layout: Layout,
    /// The lower and upper corners shown, m.
    pub view: (Vec2, Vec2),
    /// Drawn first, in order.
    pub backdrop: Vec<Backdrop<'a>>,
    /// Drawn over the backdrop, in order.
    pub tracks: Vec<Track<'a>>,
    /// Draw at most about this many points of each path (the last always), so that a plot
    /// of 64 robots over 2000 steps stays a small file; `None` draws every point.
    pub max_points: Option<usize>,
}

/// Why a plot could not be drawn (a plotters failure; with an in-memory SVG this only
/// happens on a plotters bug, but the caller should report it, not crash).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// Plotters failed to draw an element.
    #[error("drawing the trajectories: {0}")]
    Draw(String),
    /// Plotters failed to draw the training curve ([`training_curve`]).
    #[error("drawing the training curve: {0}")]
    Curve(String),
}

fn draw_err(e: impl std::fmt::Display) -> PlotError {
    PlotError::Draw(e.to_string())
}

type Chart<'a, 'b> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// `plot` as an SVG document.
pub fn svg(plot: &Plot<'_>) -> Result<String, PlotError> {
    let l = &plot.layout;
    let (lo, hi) = plot.view;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, l.size_px).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let body: DrawingArea<SVGBackend<'_>, Shift>;
        let mut builder;
        match l.title {
            Title::Caption => {
                body = root.clone();
                builder = ChartBuilder::on(&body);
                builder.caption(plot.title, ("sans-serif", 15));
            }
            Title::Band { height_px } => {
                let (top, rest) = root.split_vertically(height_px);
                let x = (l.margin_px + l.y_labels_px) as i32;
                top.draw(&Text::new(plot.title, (x, 10), ("sans-serif", 15))).map_err(draw_err)?;
                body = rest;
                builder = ChartBuilder::on(&body);
            }
        }
        let mut chart = builder
            .margin(l.margin_px)
            .x_label_area_size(l.x_labels_px)
            .y_label_area_size(l.y_labels_px)
            .build_cartesian_2d(lo.x..hi.x, lo.y..hi.y)
            .map_err(draw_err)?;
        chart
            .configure_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(draw_err)?;
        for b in &plot.backdrop {
            draw_backdrop(&mut chart, b)?;
        }
        for t in &plot.tracks {
            draw_track(&mut chart, t, plot.max_points)?;
        }
        root.present().map_err(draw_err)?;
    }
    Ok(out)
}

fn draw_backdrop(chart: &mut Chart<'_, '_>, b: &Backdrop<'_>) -> Result<(), PlotError> {
    let rect = |min: &Vec2, max: &Vec2| {
        vec![(min.x, min.y), (max.x, min.y), (max.x, max.y), (min.x, max.y), (min.x, min.y)]
    };
    let grey = RGBColor::from(GREY);
    let drawn = match b {
        Backdrop::Arena { min, max } | Backdrop::Obstacle(Obstacle::Border { min, max }) => {
            chart.draw_series(std::iter::once(PathElement::new(rect(min, max), grey.stroke_width(3))))
        }
        Backdrop::Fence { min, max } => chart.draw_series(std::iter::once(PathElement::new(
            rect(min, max),
            RGBColor::from(FENCE).stroke_width(1),
        ))),
        Backdrop::Obstacle(o) => {
            let outline: Vec<(f64, f64)> = o.outline(48).iter().map(|p| (p.x, p.y)).collect();
            chart.draw_series(std::iter::once(Polygon::new(outline, grey.mix(0.7).filled())))
        }
    };
    drawn.map(|_| ()).map_err(draw_err)
}

fn draw_track(chart: &mut Chart<'_, '_>, t: &Track<'_>, max_points: Option<usize>) -> Result<(), PlotError> {
    let color = RGBColor::from(PALETTE[t.color % PALETTE.len()]);
    if t.path.len() > 1 {
        let points = thinned(t.path, max_points.unwrap_or(usize::MAX)).map(|p| (p.x, p.y));
        chart.draw_series(LineSeries::new(points, color.stroke_width(2))).map_err(draw_err)?;
    }
    if let Some(s) = t.start {
        let dot = EmptyElement::at((s.x, s.y)) + Circle::new((0, 0), 4, color.filled());
        match t.name {
            Some(name) => {
                let font = ("sans-serif", 13).into_font().color(&color);
                let label = dot + Text::new(name.to_owned(), (6, -16), font);
                chart.draw_series(std::iter::once(label)).map_err(draw_err)?;
            }
            None => {
                chart.draw_series(std::iter::once(dot)).map_err(draw_err)?;
            }
        }
    }
    let crosses = t.goals.iter().map(|g| Cross::new((g.x, g.y), 6, color.stroke_width(2)));
    chart.draw_series(crosses).map_err(draw_err)?;
    Ok(())
}

/// The points of `path` drawn: one in every few so that at most about `max` remain, the
/// last always (a step is 5 cm; one point in a few loses nothing at a plot's scale).
fn thinned(path: &[Vec2], max: usize) -> impl Iterator<Item = &Vec2> {
    let every = path.len().div_ceil(max.max(1)).max(1);
    let last = path.len().saturating_sub(1);
    path.iter().enumerate().filter(move |(k, _)| k % every == 0 || *k == last).map(|(_, p)| p)
}

#[cfg(test)]
mod tests;
