//! What part of the plane a plot shows.

use rpf_planner::Vec2;

/// A square view holding `points` (paths, goals, the arena's corners), with an 8 % margin
/// and at least 1 m across; (−1, −1)…(1, 1) without points. Eval's plots are square, so
/// their scale is one on both axes whatever the scenario.
pub fn square_view<'a>(points: impl IntoIterator<Item = &'a Vec2>) -> (Vec2, Vec2) {
    let mut lo = Vec2::repeat(f64::INFINITY);
    let mut hi = Vec2::repeat(f64::NEG_INFINITY);
    for p in points {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    if !lo.x.is_finite() {
        return (Vec2::repeat(-1.0), Vec2::repeat(1.0));
    }
    let center = (lo + hi) / 2.0;
    let half = ((hi - lo).max() / 2.0).max(0.5) * 1.08;
    (center - Vec2::repeat(half), center + Vec2::repeat(half))
}

/// A view at one scale on both axes holding the arena `min`…`max` and the finite ones of
/// `points`, with a 5 % margin, and the plot's size in pixels: `width_px` wide, its height
/// following the view's aspect within `height_px` (a long corridor is widened rather than
/// drawn as a sliver), the view widened along one axis to the plot's aspect.
pub fn fitted_view<'a>(
    min: Vec2,
    max: Vec2,
    points: impl IntoIterator<Item = &'a Vec2>,
    width_px: u32,
    height_px: std::ops::RangeInclusive<u32>,
) -> (Vec2, Vec2, (u32, u32)) {
    let (mut lo, mut hi) = (min, max);
    for p in points.into_iter().filter(|p| p.iter().all(|v| v.is_finite())) {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let pad = (hi - lo).max().max(0.5) * 0.05;
    let (mut lo, mut hi) = (lo - Vec2::repeat(pad), hi + Vec2::repeat(pad));
    let span = hi - lo;
    let height =
        (width_px as f64 * span.y / span.x).round().clamp(*height_px.start() as f64, *height_px.end() as f64);
    let plot = (width_px, height as u32);
    // Metres per pixel along each axis; the larger one wins and the other axis widens.
    let scale = (span.x / plot.0 as f64).max(span.y / plot.1 as f64);
    let grow = Vec2::new(scale * plot.0 as f64 - span.x, scale * plot.1 as f64 - span.y) / 2.0;
    lo -= grow;
    hi += grow;
    (lo, hi, plot)
}
