//! Doors, corridors and bottlenecks: a wall across a walled room with one opening.

use rpf_planner::Vec2;

use super::{Draft, MIN_GAP, ObstacleSpec};

/// Grid spacing of a waiting group, m.
const SPACING: f64 = 0.6;

/// A room split by a wall `length` thick (0.2 m: a door; longer: a corridor) with an
/// opening `width` wide in its middle. Two-way: n/2 robots on each side swap to the
/// mirrored places on the other side. One-way: all n start west and cross to the east.
/// Groups wait on a grid 0.6 m apart from 1 m off the wall; the room grows with them.
pub(super) fn passage(n: usize, width: f64, length: f64, one_way: bool) -> Result<Draft, String> {
    let group = if one_way { n } else { n / 2 };
    let rows = (1..=group).find(|r| r * r >= group).unwrap_or(group);
    let cols = group.div_ceil(rows);
    let half_y = ((rows as f64 - 1.0) * SPACING / 2.0 + 1.0).max(2.0).max(width / 2.0 + 1.0);
    let near = length / 2.0 + 1.0;
    let half_x = near + (cols as f64 - 1.0) * SPACING + 0.8;
    let west: Vec<Vec2> = (0..group)
        .map(|i| {
            let (c, r) = ((i / rows) as f64, (i % rows) as f64);
            Vec2::new(-(near + c * SPACING), (r - (rows as f64 - 1.0) / 2.0) * SPACING)
        })
        .collect();
    let mirror = |p: &Vec2| Vec2::new(-p.x, p.y);
    let mut legs: Vec<(Vec2, Vec2)> = west.iter().map(|p| (*p, mirror(p))).collect();
    if !one_way {
        legs.extend(west.iter().map(|p| (mirror(p), *p)));
    }
    let wall = half_y - width / 2.0;
    if wall < MIN_GAP {
        return Err(format!("an opening of {width} m leaves no wall in a room {} m across", 2.0 * half_y));
    }
    let piece = |sign: f64| ObstacleSpec::Rect {
        center: [0.0, sign * (width / 2.0 + wall / 2.0)],
        size: [length, wall],
        yaw_deg: 0.0,
    };
    let what = if length > 0.2 + 1e-9 {
        format!("a corridor {width} m wide and {length} m long")
    } else {
        format!("a door {width} m wide")
    };
    let how = if one_way { format!("{n} robots cross") } else { format!("two groups of {group} swap sides") };
    Ok(Draft {
        legs,
        obstacles: vec![piece(1.0), piece(-1.0)],
        arena: Some((Vec2::new(-half_x, -half_y), Vec2::new(half_x, half_y))),
        description: format!("{how} through {what}"),
    })
}
