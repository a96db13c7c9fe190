//! The random families: seeded starts and goals in a walled square, empty, among seeded
//! cylinders and boxes, or in the default fleet's room; passable by construction, drawn
//! again when a draw is not.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rpf_planner::{Obstacle, Vec2};

use super::{Draft, Family, MIN_GAP, ObstacleSpec, check, gap, shapes, wall_gap};
use crate::scenario::{Scenario, ScenarioError};

/// Whole layouts drawn before giving up.
pub(crate) const LAYOUT_ATTEMPTS: usize = 50;
/// Draws of one obstacle, and of one robot's start and goal, per layout.
const ITEM_ATTEMPTS: usize = 400;
/// Least distance between any two of the starts and goals of different robots, m: above
/// the 4r every family keeps, so that the 1 cm start perturbation cannot bring two below.
const SEPARATION: f64 = 0.5;
/// Least distance of a start or goal from a surface, m.
const CLEARANCE: f64 = 0.3;
/// Least start–goal distance, as a share of the arena's side.
const TRAVEL: f64 = 0.4;

/// The instance of `seed`: in a walled square of side `width` with `obstacles` drawn
/// obstacles, or (`None`) in the default fleet's room.
pub(super) fn draw(
    family: &Family,
    seed: u64,
    n: usize,
    width: f64,
    obstacles: Option<usize>,
) -> Result<Scenario, ScenarioError> {
    let mut why = String::new();
    for attempt in 0..LAYOUT_ATTEMPTS {
        let mut rng = family.rng(seed, attempt as u64);
        let (items, (lo, hi), what) = match obstacles {
            Some(k) => {
                let (lo, hi) = (Vec2::repeat(-width / 2.0), Vec2::repeat(width / 2.0));
                let Some(items) = draw_obstacles(&mut rng, lo, hi, k) else {
                    why = format!("{k} obstacles with gaps of {MIN_GAP} m do not fit");
                    continue;
                };
                let what =
                    if k == 0 { "an empty".to_owned() } else { format!("{k} cylinders and boxes in a") };
                (items, (lo, hi), format!("{what} walled {width} m square"))
            }
            None => {
                let (items, arena) = shapes::lab_room();
                (items, arena, "the default fleet's room, its lamp and box".to_owned())
            }
        };
        let scenario = Draft {
            legs: Vec::new(),
            obstacles: items,
            arena: Some((lo, hi)),
            description: format!("{n} robots, seeded random starts and goals: {what}"),
        }
        .into_scenario(family.name());
        let Some(legs) = draw_legs(&mut rng, &scenario, lo, hi, n) else {
            why = format!("{n} starts and goals {SEPARATION} m apart and {CLEARANCE} m clear do not fit");
            continue;
        };
        let draft = Draft {
            legs,
            obstacles: scenario.obstacles,
            arena: Some((lo, hi)),
            description: scenario.description,
        };
        let scenario = draft.into_scenario(family.name());
        match scenario.validate().and_then(|()| check(&scenario)) {
            Ok(()) => return Ok(scenario),
            Err(e) => why = e,
        }
    }
    Err(ScenarioError::Unpassable {
        origin: family.name().to_owned(),
        seed,
        attempts: LAYOUT_ATTEMPTS,
        reason: why,
    })
}

fn obstacle(o: &ObstacleSpec) -> Obstacle {
    match o {
        ObstacleSpec::Circle { center, radius } => {
            Obstacle::Circle { center: Vec2::new(center[0], center[1]), radius: *radius }
        }
        ObstacleSpec::Rect { center, size, yaw_deg } => Obstacle::Rect {
            center: Vec2::new(center[0], center[1]),
            half_extents: Vec2::new(size[0] / 2.0, size[1] / 2.0),
            yaw: yaw_deg.to_radians(),
        },
    }
}

/// `k` obstacles, each a cylinder (radius 0.15–0.5 m) or a box (0.2–1.2 m by 0.2–0.8 m,
/// any yaw) by a coin's toss, every gap to another obstacle and to the wall at least
/// [`MIN_GAP`]; `None` when one does not fit.
fn draw_obstacles(rng: &mut ChaCha8Rng, lo: Vec2, hi: Vec2, k: usize) -> Option<Vec<ObstacleSpec>> {
    let mut specs: Vec<ObstacleSpec> = Vec::with_capacity(k);
    let mut shapes: Vec<Obstacle> = Vec::with_capacity(k);
    for _ in 0..k {
        let placed = (0..ITEM_ATTEMPTS).find_map(|_| {
            let center = [rng.random_range(lo.x..hi.x), rng.random_range(lo.y..hi.y)];
            let spec = if rng.random_bool(0.5) {
                ObstacleSpec::Circle { center, radius: rng.random_range(0.15..0.5) }
            } else {
                ObstacleSpec::Rect {
                    center,
                    size: [rng.random_range(0.2..1.2), rng.random_range(0.2..0.8)],
                    yaw_deg: rng.random_range(0.0..180.0),
                }
            };
            let o = obstacle(&spec);
            let fits = wall_gap(&o, lo, hi) >= MIN_GAP && shapes.iter().all(|p| gap(p, &o) >= MIN_GAP);
            fits.then_some((spec, o))
        })?;
        specs.push(placed.0);
        shapes.push(placed.1);
    }
    Some(specs)
}

/// `n` starts and goals in the arena `lo`–`hi` of `scenario`: each [`CLEARANCE`] clear of
/// every surface, [`SEPARATION`] from every other robot's start and goal, and at least
/// [`TRAVEL`] of the side from its own; `None` when one does not fit.
fn draw_legs(
    rng: &mut ChaCha8Rng,
    scenario: &Scenario,
    lo: Vec2,
    hi: Vec2,
    n: usize,
) -> Option<Vec<(Vec2, Vec2)>> {
    let obstacles = scenario.obstacles();
    let travel = TRAVEL * (hi.x - lo.x).min(hi.y - lo.y);
    let clear = |p: &Vec2| obstacles.nearest(p).is_none_or(|s| s.distance >= CLEARANCE);
    let mut legs: Vec<(Vec2, Vec2)> = Vec::with_capacity(n);
    for _ in 0..n {
        let leg = (0..ITEM_ATTEMPTS).find_map(|_| {
            let mut point = || Vec2::new(rng.random_range(lo.x..hi.x), rng.random_range(lo.y..hi.y));
            let (s, g) = (point(), point());
            let apart = |p: &Vec2| {
                legs.iter().all(|(a, b)| (a - p).norm() >= SEPARATION && (b - p).norm() >= SEPARATION)
            };
            (clear(&s) && clear(&g) && (g - s).norm() >= travel && apart(&s) && apart(&g)).then_some((s, g))
        })?;
        legs.push(leg);
    }
    Some(legs)
}
