//! Rooms a field alone cannot find its way through: a U open towards the robots with their
//! goals behind it, an S between two long walls, two rooms joined by one door off the
//! straight line, two rooms joined by a long single-file corridor, and a ring gathering
//! into a packed grid. Each seed draws the layout's details (a turn of the U, which side
//! the door or corridor is on, small offsets of every start and goal, which robot takes
//! which grid cell), so no two seeds are the same room.

use std::f64::consts::TAU;

use rand::Rng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use rpf_planner::Vec2;

use super::{Draft, ObstacleSpec};

/// Wall thickness, m.
const WALL: f64 = 0.2;
/// Spacing of a waiting group, m.
const SPACING: f64 = 0.7;
/// Largest offset of a start or goal from its place on a group's grid, m: groups stay
/// 0.7 − 2 × 0.08 = 0.54 m apart, above the 0.4 m every family keeps.
const JITTER: f64 = 0.08;

fn wall(center: Vec2, size: Vec2, yaw_deg: f64) -> ObstacleSpec {
    ObstacleSpec::Rect { center: [center.x, center.y], size: [size.x, size.y], yaw_deg }
}

fn jitter(rng: &mut ChaCha8Rng) -> Vec2 {
    Vec2::new(rng.random_range(-JITTER..JITTER), rng.random_range(-JITTER..JITTER))
}

/// `n` places of a grid `cols` wide, `SPACING` apart, its first column at `x0` running
/// towards `dx` (±1), centred on `y0`.
fn group(n: usize, rows: usize, x0: f64, dx: f64, y0: f64) -> Vec<Vec2> {
    (0..n)
        .map(|i| {
            let (c, r) = ((i / rows) as f64, (i % rows) as f64);
            Vec2::new(x0 + dx * c * SPACING, y0 + (r - (rows as f64 - 1.0) / 2.0) * SPACING)
        })
        .collect()
}

/// A U of three walls, its mouth `width` wide and `depth` deep, open to the west and
/// turned by up to ±15° per seed; `n` robots wait west of it, their goals east of its
/// bottom, so every straight way leads into the U.
pub(super) fn u_trap(rng: &mut ChaCha8Rng, n: usize, width: f64, depth: f64) -> Result<Draft, String> {
    let rows = ((width - 0.4) / SPACING).floor().max(1.0) as usize;
    let cols = n.div_ceil(rows);
    let turn = rng.random_range(-15.0_f64..15.0);
    let (sin, cos) = turn.to_radians().sin_cos();
    let rot = |p: Vec2| Vec2::new(cos * p.x - sin * p.y, sin * p.x + cos * p.y);
    let (hw, hd) = (width / 2.0 + WALL / 2.0, depth / 2.0);
    let starts = group(n, rows, -hd - 1.0, -1.0, 0.0);
    let goals = group(n, rows, hd + 1.0, 1.0, 0.0);
    let legs =
        starts.iter().zip(&goals).map(|(s, g)| (rot(*s + jitter(rng)), rot(*g + jitter(rng)))).collect();
    let obstacles = vec![
        wall(rot(Vec2::new(hd, 0.0)), Vec2::new(WALL, width + 2.0 * WALL), turn),
        wall(rot(Vec2::new(0.0, hw)), Vec2::new(depth + WALL, WALL), turn),
        wall(rot(Vec2::new(0.0, -hw)), Vec2::new(depth + WALL, WALL), turn),
    ];
    // Room to go round: 1.5 m beyond the arms, whatever the turn.
    let half_x = hd + 1.6 + cols as f64 * SPACING;
    let half_y = hw + 1.5 + half_x * 15f64.to_radians().sin();
    Ok(Draft {
        legs,
        obstacles,
        arena: Some((Vec2::new(-half_x, -half_y), Vec2::new(half_x, half_y))),
        description: format!("{n} robots behind a U {width} m wide and {depth} m deep, open towards them"),
    })
}

/// A room `length` long and 4 m wide with two long walls from opposite sides, each leaving
/// a gap `width` wide at its end, so the way is an S; `n / 2` robots each way between the
/// room's ends. Which wall comes first is drawn per seed.
pub(super) fn s_bend(rng: &mut ChaCha8Rng, n: usize, width: f64, length: f64) -> Result<Draft, String> {
    let half_y = 2.0;
    let (half_x, a) = (length / 2.0, length / 6.0);
    let flip = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
    let piece = (2.0 * half_y - width).max(0.4);
    let obstacles = vec![
        wall(Vec2::new(-a, flip * (-half_y + piece / 2.0)), Vec2::new(WALL, piece), 0.0),
        wall(Vec2::new(a, flip * (half_y - piece / 2.0)), Vec2::new(WALL, piece), 0.0),
    ];
    let per = n / 2;
    let rows = per.min(4);
    let west = group(per, rows, -half_x + 0.6, 1.0, 0.0);
    let east = group(per, rows, half_x - 0.6, -1.0, 0.0);
    if -half_x + 0.6 + (per.div_ceil(rows) as f64 - 1.0) * SPACING > -a - 0.5 {
        return Err(format!("{per} robots do not fit between the room's end and the first wall"));
    }
    let mut legs: Vec<(Vec2, Vec2)> = Vec::with_capacity(n);
    for (w, e) in west.iter().zip(&east) {
        legs.push((*w + jitter(rng), *e + jitter(rng)));
    }
    for (w, e) in west.iter().zip(&east) {
        // Each way's robots take the other's rows, shifted half a spacing.
        let shift = Vec2::new(0.0, SPACING / 2.0 * flip);
        legs.push((*e + shift + jitter(rng) * 0.5, *w + shift + jitter(rng) * 0.5));
    }
    Ok(Draft {
        legs,
        obstacles,
        arena: Some((Vec2::new(-half_x, -half_y), Vec2::new(half_x, half_y))),
        description: format!("{per} robots each way along an S between two walls, gaps {width} m"),
    })
}

/// Two rooms 3 m deep side by side, joined by a wall's opening `width` wide and `depth`
/// long (0.2: a door; longer: a corridor), its centre `offset` off the rooms' middle line
/// to a side drawn per seed; `n / 2` robots in each room swap rooms, each to the mirror of
/// its start, so the straight ways meet the wall.
pub(super) fn rooms(
    rng: &mut ChaCha8Rng,
    n: usize,
    width: f64,
    depth: f64,
    offset: f64,
) -> Result<Draft, String> {
    let per = n / 2;
    let rows = per.min(3);
    let cols = per.div_ceil(rows);
    let room = (cols as f64 - 1.0) * SPACING + 2.4;
    let half_x = depth / 2.0 + room;
    let half_y = ((rows as f64 - 1.0) * SPACING / 2.0 + 1.0).max(offset.abs() + width / 2.0 + 0.6).max(1.5);
    let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
    let door = side * offset;
    let (top, bottom) = (half_y - (door + width / 2.0), (door - width / 2.0) + half_y);
    if top < 0.4 || bottom < 0.4 {
        return Err(format!("an opening {width} m wide {offset} m off the middle leaves no wall"));
    }
    let obstacles = vec![
        wall(Vec2::new(0.0, half_y - top / 2.0), Vec2::new(depth, top), 0.0),
        wall(Vec2::new(0.0, -half_y + bottom / 2.0), Vec2::new(depth, bottom), 0.0),
    ];
    // The groups sit opposite the door's other side, so no straight way finds it.
    let y0 = -side * ((half_y - 1.0).min(offset)).max(0.0) * 0.5;
    let west = group(per, rows, -depth / 2.0 - 1.2, -1.0, y0);
    let mirror = |p: &Vec2| Vec2::new(-p.x, p.y);
    let mut legs: Vec<(Vec2, Vec2)> = Vec::with_capacity(n);
    for p in &west {
        legs.push((*p + jitter(rng), mirror(p) + jitter(rng)));
    }
    for p in &west {
        legs.push((
            mirror(p) + jitter(rng) * 0.5 + Vec2::new(0.0, 0.05),
            *p + jitter(rng) * 0.5 + Vec2::new(0.0, 0.05),
        ));
    }
    let what = if depth > WALL + 1e-9 {
        format!("a corridor {width} m wide and {depth} m long")
    } else {
        format!("a door {width} m wide")
    };
    Ok(Draft {
        legs,
        obstacles,
        arena: Some((Vec2::new(-half_x, -half_y), Vec2::new(half_x, half_y))),
        description: format!("two groups of {per} swap rooms through {what}, {offset} m off the middle"),
    })
}

/// `n` robots on a circle of `radius` at a seeded rotation gather into a square grid
/// `spacing` apart at its centre, each to a cell drawn per seed.
pub(super) fn pack(rng: &mut ChaCha8Rng, n: usize, spacing: f64, radius: f64) -> Result<Draft, String> {
    let k = (1..=n).find(|k| k * k >= n).unwrap_or(n);
    let rows = n.div_ceil(k);
    let mut cells: Vec<Vec2> = (0..n)
        .map(|i| {
            let (c, r) = ((i % k) as f64, (i / k) as f64);
            Vec2::new(c - (k as f64 - 1.0) / 2.0, r - (rows as f64 - 1.0) / 2.0) * spacing
        })
        .collect();
    cells.shuffle(rng);
    let extent = (k as f64) * spacing;
    if radius < extent + 0.5 {
        return Err(format!("a ring of {radius} m does not clear a grid {extent} m across"));
    }
    let phase = rng.random_range(0.0..TAU);
    let legs = (0..n)
        .map(|i| {
            let a = phase + TAU * i as f64 / n as f64;
            (Vec2::new(a.cos(), a.sin()) * radius, cells[i])
        })
        .collect();
    Ok(Draft {
        legs,
        obstacles: Vec::new(),
        arena: None,
        description: format!("{n} robots on a {radius} m ring gather into a grid {spacing} m apart"),
    })
}
