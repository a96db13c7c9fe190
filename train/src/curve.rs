//! The training curve of a run's log (`training.svg`), drawn by rpf-plot's
//! [`training_curve`](rpf_plot::training_curve): what of each [`EpisodeLog`] the curve
//! shows is decided here, next to the log, so the renderer knows nothing of training.

use rpf_plot::{EpisodePoint, PlotError};

use crate::EpisodeLog;

/// The curve of `log` (in episode order) as an SVG document; `method` is named in the
/// title (`rpf`, `ppo`).
pub fn svg(log: &[EpisodeLog], method: &str) -> Result<String, PlotError> {
    let points: Vec<EpisodePoint> = log
        .iter()
        .map(|l| EpisodePoint { episode: l.episode, return_mean: l.return_mean, success: l.success })
        .collect();
    rpf_plot::training_curve(&points, method)
}
