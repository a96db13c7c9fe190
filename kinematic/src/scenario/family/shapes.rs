//! The families laid out by formula: circles, crossing streams, parked partners, goals by
//! the walls, the default fleet's room, grids and lines. Only the circle's rotation is
//! drawn; the rest changes with the seed through the start perturbation alone.

use std::f64::consts::{PI, TAU};

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rpf_planner::Vec2;

use super::{Draft, MIN_SEPARATION, ObstacleSpec};

/// `n` robots evenly on a circle of `radius` at a seeded rotation, each to the antipode.
pub(super) fn circle(rng: &mut ChaCha8Rng, n: usize, radius: f64) -> Draft {
    let phase = rng.random_range(0.0..TAU);
    let legs = (0..n)
        .map(|k| {
            let a = phase + TAU * k as f64 / n as f64;
            let s = Vec2::new(a.cos(), a.sin()) * radius;
            (s, -s)
        })
        .collect();
    Draft {
        legs,
        obstacles: Vec::new(),
        arena: None,
        description: format!("{n} robots on a {radius} m circle swap to the antipode"),
    }
}

/// `streams` streams (2 or 4) of `n / streams` robots abreast, lanes `lane` apart, each
/// flying through the origin; stream k heads along 0°, A, 180°, 180° + A. Each starts as
/// far from the origin as the others, at least 3 m and clear of the other streams' paths,
/// so all meet in the middle at once.
pub(super) fn cross(n: usize, streams: usize, angle_deg: f64, lane: f64) -> Result<Draft, String> {
    let per = n / streams;
    let half = (per as f64 - 1.0) * lane / 2.0;
    let a = angle_deg.to_radians();
    let headings: Vec<f64> = if streams == 2 { vec![0.0, a] } else { vec![0.0, a, PI, PI + a] };
    let lay = |d: f64| -> Vec<(Vec2, Vec2)> {
        headings
            .iter()
            .flat_map(|h| {
                let u = Vec2::new(h.cos(), h.sin());
                let w = Vec2::new(-u.y, u.x);
                (0..per).map(move |j| {
                    let o = w * (j as f64 * lane - half);
                    (o - u * d, o + u * d)
                })
            })
            .collect()
    };
    let apart = |pts: &mut dyn Iterator<Item = Vec2>| {
        let v: Vec<Vec2> = pts.collect();
        v.iter().enumerate().all(|(i, p)| v[..i].iter().all(|q| (p - q).norm() >= MIN_SEPARATION + 0.1))
    };
    // The streams' start blocks lie on rays at least 15° apart, so they part as d grows.
    let mut d = (half + 1.5).max(3.0);
    while d < 100.0 {
        let legs = lay(d);
        if apart(&mut legs.iter().map(|l| l.0)) && apart(&mut legs.iter().map(|l| l.1)) {
            return Ok(Draft {
                legs,
                obstacles: Vec::new(),
                arena: None,
                description: format!(
                    "{streams} streams of {per} robots, lanes {lane} m apart, crossing at {angle_deg}°"
                ),
            });
        }
        d += 0.25;
    }
    Err("the streams' starts cannot be kept apart".into())
}

/// `n / 2` robots fly 6 m east in lanes 1.5 m apart; each has a partner that starts 1.2 m
/// east of its own goal, so arrives first and parks `gap` from the long flyer's goal:
/// beside it (across the lane) in even lanes, on its path (short of it) in odd ones.
pub(super) fn parked(n: usize, gap: f64) -> Result<Draft, String> {
    let m = n / 2;
    let mut legs = Vec::with_capacity(n);
    for k in 0..m {
        let y = (k as f64 - (m as f64 - 1.0) / 2.0) * 1.5;
        legs.push((Vec2::new(-3.0, y), Vec2::new(3.0, y)));
        let parked = if k % 2 == 0 { Vec2::new(3.0, y + gap) } else { Vec2::new(3.0 - gap, y) };
        legs.push((parked + Vec2::new(1.2, 0.0), parked));
    }
    Ok(Draft {
        legs,
        obstacles: Vec::new(),
        arena: None,
        description: format!("{m} robots fly 6 m to goals {gap} m from a partner parked there first"),
    })
}

/// The point at arc length `t` along the square ring `offset` inside the walls of a room
/// `lo`–`lo + side`, counter-clockwise from its lower-left corner.
fn ring(lo: f64, side: f64, offset: f64, t: f64) -> Vec2 {
    let s = side - 2.0 * offset;
    let t = t.rem_euclid(4.0 * s);
    let (a, b) = (lo + offset, lo + offset + s);
    match (t / s).floor() as u8 {
        0 => Vec2::new(a + t, a),
        1 => Vec2::new(b, a + t - s),
        2 => Vec2::new(b - (t - 2.0 * s), b),
        _ => Vec2::new(a, b - (t - 3.0 * s)),
    }
}

/// A walled square room: goals evenly on the ring `gap` inside the walls (corners
/// included when they fall there), starts on the ring 1 m inside, across the room. The
/// room grows with `n` so that neighbours on either ring are at least 0.7 m apart.
pub(super) fn wall_goal(n: usize, gap: f64) -> Draft {
    let side = (2.0 + 0.7 * n as f64 / 4.0).max(2.0 * gap + 0.7 * n as f64 / 4.0).max(4.0).ceil();
    let lo = -side / 2.0;
    let (goal_ring, start_ring) = (4.0 * (side - 2.0 * gap), 4.0 * (side - 2.0));
    let legs = (0..n)
        .map(|k| {
            let f = (k as f64 + 0.5) / n as f64;
            (ring(lo, side, 1.0, (f + 0.5) * start_ring), ring(lo, side, gap, f * goal_ring))
        })
        .collect();
    Draft {
        legs,
        obstacles: Vec::new(),
        arena: Some((Vec2::repeat(lo), Vec2::repeat(-lo))),
        description: format!("{n} robots cross a walled {side} m room to goals {gap} m from the walls"),
    }
}

/// The default fleet's room: fleet.toml's walled 4 m square with its lamp stand and box
/// (as `lab-6`).
pub(super) fn lab_room() -> (Vec<ObstacleSpec>, (Vec2, Vec2)) {
    (
        vec![
            ObstacleSpec::Circle { center: [0.0, 0.0], radius: 0.2 },
            ObstacleSpec::Rect { center: [0.9, -0.35], size: [0.3, 0.3], yaw_deg: 20.0 },
        ],
        (Vec2::repeat(-2.0), Vec2::repeat(2.0)),
    )
}

/// `n` robots on fleet.toml's 1.4 m ring in its room, each to the opposite side.
pub(super) fn lab(n: usize) -> Draft {
    let (obstacles, arena) = lab_room();
    let legs = (0..n)
        .map(|k| {
            let a = TAU * k as f64 / n as f64;
            let s = Vec2::new(a.cos(), a.sin()) * 1.4;
            (s, -s)
        })
        .collect();
    Draft {
        legs,
        obstacles,
        arena: Some(arena),
        description: format!("{n} robots swap across the default fleet's room past its lamp and box"),
    }
}

/// The first `n` cells of a square grid `spacing` apart, row by row, centred on the
/// origin; robot i goes to robot n−1−i's start (for a full grid, the grid turned by 180°;
/// with odd n the middle robot starts at its goal and holds).
pub(super) fn grid(n: usize, spacing: f64) -> Draft {
    let k = (1..=n).find(|k| k * k >= n).unwrap_or(n);
    let rows = n.div_ceil(k);
    let cells: Vec<Vec2> = (0..n)
        .map(|i| {
            let (c, r) = ((i % k) as f64, (i / k) as f64);
            Vec2::new(c - (k as f64 - 1.0) / 2.0, r - (rows as f64 - 1.0) / 2.0) * spacing
        })
        .collect();
    let legs = (0..n).map(|i| (cells[i], cells[n - 1 - i])).collect();
    Draft {
        legs,
        obstacles: Vec::new(),
        arena: None,
        description: format!("{n} robots on a grid {spacing} m apart turn it by 180°"),
    }
}

/// `n` robots in a line along x, `spacing` apart; robot i goes to robot n−1−i's start, so
/// each must pass every other head-on.
pub(super) fn line(n: usize, spacing: f64) -> Draft {
    let at = |i: usize| Vec2::new((i as f64 - (n as f64 - 1.0) / 2.0) * spacing, 0.0);
    Draft {
        legs: (0..n).map(|i| (at(i), at(n - 1 - i))).collect(),
        obstacles: Vec::new(),
        arena: None,
        description: format!("{n} robots in a line {spacing} m apart reverse their order"),
    }
}
