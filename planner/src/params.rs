//! The constants of the paper's experiments, gathered so a scenario or a fleet file can
//! change them in one place.

/// Planner constants shared by every method.
///
/// The defaults are the paper's section "Simulation and experiments": v = 0.5 m/s,
/// r = 0.1 m, d_r = 6 m, ρ = 10 m, F̄_in = 1 and d_m = 10 m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    /// Desired (constant) speed v in m/s; every method flies at most this fast.
    pub speed: f64,
    /// Safety radius r in metres: a robot has arrived when its goal is closer than r, it
    /// collides with an obstacle below r and with another robot below 2r.
    pub safety_radius: f64,
    /// Detection range d_r in metres: neighbours closer than this are sensed and feel the
    /// inter-robot force; obstacles beyond it are absent from the observation.
    pub detection_range: f64,
    /// Influence range ρ of obstacles in metres: the repulsive force is zero beyond it.
    pub influence_range: f64,
    /// Wall-following threshold F̄_in: above it the inter-robot force picks the tangent.
    pub wall_threshold: f64,
    /// Goal range d_m in metres: the scale of the goal distance in the observation (and of
    /// the dense reward R_p in training).
    pub goal_range: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            speed: 0.5,
            safety_radius: 0.1,
            detection_range: 6.0,
            influence_range: 10.0,
            wall_threshold: 1.0,
            goal_range: 10.0,
        }
    }
}

/// Distances below this are clamped before they divide anything.
///
/// The repulsive force grows as 1/d_o³ and the inter-robot force as 1/d_ji; at d → 0 both
/// are unbounded and the direction (p − p_o)/d_o is undefined. One millimetre is two
/// orders below the safety radius, so the clamp only acts once a robot is already deep in
/// collision, and there it keeps every force finite and its direction taken from the
/// obstacle's outward normal rather than from a zero-length vector.
pub const MIN_DISTANCE: f64 = 1e-3;
