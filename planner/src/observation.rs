//! The paper's "Observation Embedding" inputs: `o_loc = [d_o, φ_o, d_g, φ_g]` and one
//! `w_j = [d_ji, φ_ji, ψ_ji]` per detected neighbour, scaled for the network.
//!
//! Scaling (also in `docs/policy-onnx.md`, the contract with any trained policy):
//!
//! | input | raw | scaled |
//! |---|---|---|
//! | d_o  | distance to the nearest obstacle surface, m | `clamp(d_o, 0, d_r) / d_r`; 1 when nothing is within d_r |
//! | φ_o  | its azimuth in the robot frame, rad | `φ_o / π` ∈ (−1, 1]; 0 when nothing is within d_r |
//! | d_g  | distance to the goal, m | `min(d_g, d_m) / d_m` |
//! | φ_g  | azimuth of the goal, rad | `φ_g / π` |
//! | d_ji | distance to neighbour j, m | `d_ji / d_r` ∈ [0, 1) |
//! | φ_ji | azimuth of neighbour j, rad | `φ_ji / π` |
//! | ψ_ji | heading of j relative to i, rad | `wrap(θ_j − θ_i) / π` |
//!
//! At most [`MAX_NEIGHBOURS`] neighbours are kept, the nearest ones (ties by input order):
//! the mean embedding dilutes any one neighbour as the count grows, and the nearest are
//! the ones a collision can come from. The inter-robot *force* still sums over every
//! neighbour within d_r, as the paper's F_in does.

use core::f64::consts::PI;

use crate::geometry::{Surface, azimuth, wrap_angle};
use crate::params::Params;
use crate::situation::Situation;

/// How many neighbours the observation holds.
///
/// Sixteen covers a dense swarm (16 robots within 6 m is one every ~7 m²) while keeping
/// the per-tick embedding at 16 × 64 multiply-adds per input, small next to the 256 × 256
/// hidden layer.
pub const MAX_NEIGHBOURS: usize = 16;
/// Length of `o_loc`.
pub const LOCAL_DIM: usize = 4;
/// Length of each `w_j`.
pub const NEIGHBOUR_DIM: usize = 3;

/// One robot's scaled observation.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Observation {
    /// `o_loc`, scaled.
    pub local: [f32; LOCAL_DIM],
    /// `w_j` of the nearest detected neighbours, scaled, nearest first.
    pub neighbours: heapless::Vec<[f32; NEIGHBOUR_DIM], MAX_NEIGHBOURS>,
}

impl Observation {
    /// The observation of `s.me`, given its nearest obstacle surface (if any).
    pub fn new(params: &Params, s: &Situation<'_>, nearest: Option<&Surface>) -> Self {
        let me = &s.me;
        let dr = params.detection_range;
        let (d_o, phi_o) = match nearest {
            Some(surf) if surf.distance < dr => {
                let toward = me.position - surf.normal;
                (surf.distance.max(0.0), azimuth(&me.position, me.heading, &toward))
            }
            _ => (dr, 0.0),
        };
        let d_g = s.goal_distance();
        let phi_g = if d_g > 0.0 { azimuth(&me.position, me.heading, &s.goal) } else { 0.0 };
        let local = [
            (d_o / dr) as f32,
            (phi_o / PI) as f32,
            (d_g.min(params.goal_range) / params.goal_range) as f32,
            (phi_g / PI) as f32,
        ];

        // The nearest MAX_NEIGHBOURS within range, as (distance, index), kept sorted.
        let mut nearest_k: heapless::Vec<(f64, usize), MAX_NEIGHBOURS> = heapless::Vec::new();
        for (j, o) in s.others.iter().enumerate() {
            let d = (o.position - me.position).norm();
            if d >= dr {
                continue;
            }
            if nearest_k.is_full() {
                match nearest_k.last() {
                    Some(&(worst, _)) if d < worst => {
                        nearest_k.pop();
                    }
                    _ => continue,
                }
            }
            let at = nearest_k.iter().position(|&(dk, _)| d < dk).unwrap_or(nearest_k.len());
            // Cannot fail: a slot was freed above when the vector was full.
            let _ = nearest_k.insert(at, (d, j));
        }
        let mut neighbours = heapless::Vec::new();
        for &(d, j) in &nearest_k {
            let o = &s.others[j];
            let w = [
                (d / dr) as f32,
                (azimuth(&me.position, me.heading, &o.position) / PI) as f32,
                (wrap_angle(o.heading - me.heading) / PI) as f32,
            ];
            // Cannot fail: nearest_k has the same capacity.
            let _ = neighbours.push(w);
        }
        Observation { local, neighbours }
    }
}

impl Observation {
    /// A random observation anywhere in the scaled input ranges, with `neighbours`
    /// neighbours (at most [`MAX_NEIGHBOURS`]): the probes of the load-time cross-check,
    /// and test input.
    pub fn random(rng: &mut impl rand::Rng, neighbours: usize) -> Self {
        let mut o = Observation {
            local: [
                rng.random_range(0.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(0.0..1.0),
                rng.random_range(-1.0..1.0),
            ],
            neighbours: heapless::Vec::new(),
        };
        for _ in 0..neighbours.min(MAX_NEIGHBOURS) {
            let w = [rng.random_range(0.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
            // Cannot fail: at most MAX_NEIGHBOURS pushes.
            let _ = o.neighbours.push(w);
        }
        o
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Obstacle, Obstacles, Vec2};
    use crate::situation::RobotState;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn local_part_in_the_heading_frame() {
        let params = Params::default();
        let obstacles = Obstacles::new(vec![Obstacle::Circle { center: Vec2::new(0.0, 2.0), radius: 0.5 }]);
        // Facing +x; obstacle to the left at surface distance 1.5; goal 3 m behind-right.
        let me = RobotState::at_rest(Vec2::zeros(), 0.0);
        let goal = Vec2::new(0.0, -3.0);
        let s = Situation { robot: 0, me, goal, obstacles: &obstacles, others: &[] };
        let o = Observation::new(&params, &s, obstacles.nearest(&me.position).as_ref());
        assert_eq!(o.local, [0.25, 0.5, 0.3, -0.5]);
        assert!(o.neighbours.is_empty());
        // Nothing within d_r: d_o saturates at 1, φ_o = 0; d_g saturates at d_m.
        let far = Obstacles::new(vec![Obstacle::Circle { center: Vec2::new(0.0, 20.0), radius: 0.5 }]);
        let s = Situation { robot: 0, me, goal: Vec2::new(30.0, 0.0), obstacles: &far, others: &[] };
        let o = Observation::new(&params, &s, far.nearest(&me.position).as_ref());
        assert_eq!(o.local, [1.0, 0.0, 1.0, 0.0]);
    }

    /// What a robot at `me` bound for `goal` observes among `others`, no obstacle in sight.
    fn observe_open_field(me: RobotState, goal: Vec2, others: &[RobotState]) -> Observation {
        let s = Situation { robot: 0, me, goal, obstacles: &Obstacles::none(), others };
        Observation::new(&Params::default(), &s, None)
    }

    #[test]
    fn neighbours_scaled_in_range_and_relative_heading() {
        let me = RobotState::at_rest(Vec2::zeros(), FRAC_PI_2);
        let others = [
            RobotState::at_rest(Vec2::new(3.0, 0.0), 0.0), // right, heading −90° relative
            RobotState::at_rest(Vec2::new(0.0, 7.0), 0.0), // beyond d_r
            RobotState::at_rest(Vec2::new(0.0, 1.5), -FRAC_PI_2), // ahead, facing us
        ];
        let o = observe_open_field(me, Vec2::new(0.0, 5.0), &others);
        assert_eq!(o.neighbours.len(), 2);
        // Nearest first: the one ahead at 1.5 m, relative heading π (wrapped to +π).
        assert_eq!(o.neighbours[0], [0.25, 0.0, 1.0]);
        assert_eq!(o.neighbours[1], [0.5, -0.5, -0.5]);
    }

    #[test]
    fn keeps_the_nearest_when_crowded() {
        let me = RobotState::at_rest(Vec2::zeros(), 0.0);
        // 30 robots on a line, farthest first; distances 0.2 … 5.9 m.
        let others: Vec<_> =
            (0..30).rev().map(|k| RobotState::at_rest(Vec2::new(0.2 + 0.2 * k as f64, 0.0), 0.0)).collect();
        let o = observe_open_field(me, Vec2::new(0.0, 5.0), &others);
        assert_eq!(o.neighbours.len(), MAX_NEIGHBOURS);
        for (k, w) in o.neighbours.iter().enumerate() {
            let expected = ((0.2 + 0.2 * k as f64) / 6.0) as f32;
            assert!((w[0] - expected).abs() < 1e-6, "slot {k}: {} vs {expected}", w[0]);
        }
    }
}
