//! The training curve of `rpf train` (`training.svg`): the return per robot and the
//! success rate against the episode, each the mean of the last [`CURVE_WINDOW`] episodes,
//! since one episode's figures swing with its arena and its noise.
//!
//! Two series on two charts, in pure blue and pure red ([`RETURN_COLOR`],
//! [`SUCCESS_COLOR`]) rather than the trajectory [`PALETTE`](crate::PALETTE): the curve
//! predates the palette and keeps its look.

use plotters::prelude::*;

use crate::{PlotError, Rgb};

/// Episodes in each point's moving mean.
pub const CURVE_WINDOW: usize = 20;

/// The return's colour.
pub const RETURN_COLOR: Rgb = Rgb(0, 0, 255);

/// The success rate's colour.
pub const SUCCESS_COLOR: Rgb = Rgb(255, 0, 0);

/// One episode of the curve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodePoint {
    /// Episode index, from 0.
    pub episode: usize,
    /// Undiscounted return per robot.
    pub return_mean: f32,
    /// Every robot arrived and none collided.
    pub success: bool,
}

/// The curve of `episodes` (in order) as an SVG document, 900 × 560 px; `method` names
/// the trained method in the title.
pub fn training_curve(episodes: &[EpisodePoint], method: &str) -> Result<String, PlotError> {
    let ret = moving_mean(episodes, |e| f64::from(e.return_mean));
    let success = moving_mean(episodes, |e| if e.success { 1.0 } else { 0.0 });
    let x1 = episodes.last().map_or(1.0, |e| e.episode as f64 + 1.0);
    let (lo, hi) =
        ret.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (_, y)| (a.min(*y), b.max(*y)));
    let (lo, hi) = if lo.is_finite() && hi > lo { (lo, hi) } else { (-1.0, 1.0) };
    let err = |e: &dyn std::fmt::Display| PlotError::Curve(e.to_string());
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (900, 560)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let (top, bottom) = root.split_vertically(300);
        let mut c = ChartBuilder::on(&top)
            .caption(
                format!("rpf train --method {method}: return per robot (mean of 20 episodes)"),
                ("sans-serif", 15),
            )
            .margin(10)
            .x_label_area_size(28)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..x1, lo..hi)
            .map_err(|e| err(&e))?;
        c.configure_mesh()
            .y_desc("return")
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_label_formatter(&|y| format!("{y:.0}"))
            .draw()
            .map_err(|e| err(&e))?;
        c.draw_series(LineSeries::new(ret, RGBColor::from(RETURN_COLOR).stroke_width(2)))
            .map_err(|e| err(&e))?;
        let mut c = ChartBuilder::on(&bottom)
            .caption("success rate (mean of 20 episodes)", ("sans-serif", 15))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..x1, 0.0..1.0)
            .map_err(|e| err(&e))?;
        c.configure_mesh()
            .x_desc("episode")
            .y_desc("success")
            .x_label_formatter(&|x| format!("{x:.0}"))
            .draw()
            .map_err(|e| err(&e))?;
        c.draw_series(LineSeries::new(success, RGBColor::from(SUCCESS_COLOR).stroke_width(2)))
            .map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))?;
    }
    Ok(out)
}

/// (episode, mean of `value` over the episode and the [`CURVE_WINDOW`] − 1 before it).
fn moving_mean(episodes: &[EpisodePoint], value: impl Fn(&EpisodePoint) -> f64) -> Vec<(f64, f64)> {
    (0..episodes.len())
        .map(|i| {
            let w = &episodes[i.saturating_sub(CURVE_WINDOW - 1)..=i];
            (episodes[i].episode as f64, w.iter().map(&value).sum::<f64>() / w.len() as f64)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn points(n: usize) -> Vec<EpisodePoint> {
        (0..n)
            .map(|k| EpisodePoint { episode: k, return_mean: k as f32, success: k.is_multiple_of(4) })
            .collect()
    }

    #[test]
    fn each_point_is_the_mean_of_the_last_twenty_episodes() {
        let ret = moving_mean(&points(30), |e| f64::from(e.return_mean));
        assert_eq!(ret[0], (0.0, 0.0));
        assert_eq!(ret[3], (3.0, 1.5));
        assert_eq!(ret[29], (29.0, (10..30).sum::<usize>() as f64 / 20.0));
        let success = moving_mean(&points(8), |e| if e.success { 1.0 } else { 0.0 });
        assert_eq!(success[7], (7.0, 0.25));
    }

    #[test]
    fn the_curve_is_an_svg_in_blue_and_red_with_its_title() {
        let svg = training_curve(&points(30), "rpf").unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("width=\"900\"") && svg.contains("height=\"560\""));
        assert!(svg.contains("rpf train --method rpf: return per robot (mean of 20 episodes)"));
        assert!(svg.contains("#0000FF") && svg.contains("#FF0000"), "{svg}");
        // No episodes, or a flat return: the axes fall back to [-1, 1] rather than fail.
        assert!(training_curve(&[], "ppo").unwrap().contains("success rate"));
        let flat = [EpisodePoint { episode: 0, return_mean: 2.0, success: true }];
        assert!(training_curve(&flat, "ppo").is_ok());
    }
}
