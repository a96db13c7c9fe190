//! Scenario families: scenarios generated from a name and a seed, for testing a planner
//! on layouts it never trained on.
//!
//! A family's name carries its parameters, `KIND-N-kV-…` with N the number of robots and
//! each further part a letter and a number (`circle-24-r8`, `clutter-16-w10-o12`,
//! `door-6-w1.2`); [`FAMILIES`] lists the grammar. [`Family::instance`] lays out the
//! scenario of one seed as an ordinary [`Scenario`] (its robots listed), so
//! [`crate::run_episode`] runs it unchanged; the seed then also draws the start
//! perturbation of at most 1 cm, as for the built-in scenarios.
//!
//! Every instance is checked before it is returned: starts at least 4r apart, goals at
//! least 4r apart, every start and goal at least 2r clear of walls and obstacles, and, in
//! walled arenas, every goal reachable from its start on an occupancy grid inflated by r.
//! Random families also keep every gap between obstacles and between an obstacle and the
//! wall at least 4r, and draw again (a bounded number of times) when a draw fails;
//! fixed families refuse parameters that break a rule with [`ScenarioError::Family`].

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rpf_planner::{Params, Vec2};

use super::{ArenaSpec, ObstacleSpec, ParamsSpec, RobotSpec, RobotsSpec, Scenario, ScenarioError};

mod maps;
mod passable;
mod random;
mod shapes;
mod walls;

pub(crate) use passable::{Grid, gap, wall_gap};

/// Least distance between two starts and between two goals, m: 4r, room for two robots to
/// pass between.
pub const MIN_SEPARATION: f64 = 0.4;
/// Least gap between two obstacles, and between an obstacle and the wall, in random
/// arenas, m: 4r.
pub const MIN_GAP: f64 = 0.4;
/// Least distance of a start or goal from a wall or obstacle surface, m: 2r.
pub const MIN_CLEARANCE: f64 = 0.2;
/// The most robots a family lays out.
pub const MAX_ROBOTS: usize = 128;

/// The families and their names' grammar, with what each parameter means.
pub const FAMILIES: [(&str, &str); 18] = [
    ("circle", "circle-N-rR: N robots on a circle of radius R m at a seeded rotation swap to the antipode"),
    ("open", "open-N-wW: N robots, seeded random starts and goals in an empty walled W m square"),
    (
        "clutter",
        "clutter-N-wW-oK: N robots, seeded random starts and goals in a walled W m square among K seeded cylinders and boxes",
    ),
    (
        "cross",
        "cross-N-sS-aA-lL: S (2 or 4) streams of N/S robots abreast, lanes L m apart, crossing at A degrees",
    ),
    ("door", "door-N-wW: two groups of N/2 swap sides through a door W m wide in a wall across a room"),
    ("corridor", "corridor-N-wW-lL: two groups of N/2 swap ends through a corridor W m wide and L m long"),
    ("funnel", "funnel-N-wW: N robots all cross through a door W m wide, a one-way bottleneck"),
    (
        "parked",
        "parked-N-gG: N/2 robots fly 6 m; each has a partner that arrives first and parks G m from its goal, beside it or on its path",
    ),
    (
        "wallgoal",
        "wallgoal-N-gG: N robots cross a walled room to goals G m from the walls and in the corners",
    ),
    (
        "lab",
        "lab-N: the default fleet's walled 4 m room (lamp and box), N robots on its 1.4 m ring swap across",
    ),
    ("labroom", "labroom-N: N robots, seeded random starts and goals in the default fleet's room"),
    ("grid", "grid-N-sS: N robots on a square grid S m apart change to the grid turned by 180 degrees"),
    ("line", "line-N-sS: N robots in a single-file line S m apart reverse their order along it"),
    (
        "utrap",
        "utrap-N-wW-dD: N robots west of a U W m wide and D m deep, open towards them and turned per seed, fly to goals behind it",
    ),
    (
        "sbend",
        "sbend-N-wW-lL: N/2 robots each way along an S between two long walls with gaps W m wide, in a room L m long",
    ),
    (
        "rooms",
        "rooms-N-wW-oO: two groups of N/2 swap rooms through one door W m wide, O m off the middle to a side drawn per seed",
    ),
    (
        "hall",
        "hall-N-wW-lL-oO: two groups of N/2 swap rooms through a corridor W m wide and L m long, O m off the middle",
    ),
    (
        "pack",
        "pack-N-sS-rR: N robots on a ring of radius R m gather into a square grid S m apart, cells drawn per seed",
    ),
];

/// A family of scenarios, parsed from its name.
#[derive(Clone, Debug, PartialEq)]
pub struct Family {
    name: String,
    kind: Kind,
}

/// What a family lays out, with its parameters checked.
#[derive(Clone, Debug, PartialEq)]
enum Kind {
    Circle { n: usize, radius: f64 },
    Random { n: usize, width: f64, obstacles: usize },
    Cross { n: usize, streams: usize, angle_deg: f64, lane: f64 },
    Passage { n: usize, width: f64, length: f64, one_way: bool },
    Parked { n: usize, gap: f64 },
    WallGoal { n: usize, gap: f64 },
    Lab { n: usize },
    LabRoom { n: usize },
    Grid { n: usize, spacing: f64 },
    Line { n: usize, spacing: f64 },
    UTrap { n: usize, width: f64, depth: f64 },
    SBend { n: usize, width: f64, length: f64 },
    Rooms { n: usize, width: f64, depth: f64, offset: f64 },
    Pack { n: usize, spacing: f64, radius: f64 },
}

impl Family {
    /// Whether `name` starts with a family's kind (`circle-`, `door-`, …), so that a parse
    /// error is the message to show rather than "no such file".
    pub fn looks_like(name: &str) -> bool {
        name.split_once('-').is_some_and(|(kind, _)| FAMILIES.iter().any(|(k, _)| *k == kind))
    }

    /// Parses a family name; every parameter is range-checked here.
    pub fn parse(name: &str) -> Result<Self, ScenarioError> {
        let fail = |reason: String| ScenarioError::Family { name: name.to_owned(), reason };
        let mut parts = name.split('-');
        let kind = parts.next().unwrap_or_default();
        let Some((_, grammar)) = FAMILIES.iter().find(|(k, _)| *k == kind) else {
            let kinds: Vec<&str> = FAMILIES.iter().map(|(k, _)| *k).collect();
            return Err(fail(format!("no family `{kind}`; the families are {}", kinds.join(", "))));
        };
        let usage = |why: String| fail(format!("{why}; expected {grammar}"));
        let n: usize = parts
            .next()
            .and_then(|t| t.parse().ok())
            .ok_or_else(|| usage("the second part must be the number of robots".into()))?;
        let rest: Vec<&str> = parts.collect();
        let keys: &[char] = match kind {
            "circle" => &['r'],
            "open" => &['w'],
            "clutter" => &['w', 'o'],
            "cross" => &['s', 'a', 'l'],
            "door" | "funnel" => &['w'],
            "corridor" => &['w', 'l'],
            "parked" | "wallgoal" => &['g'],
            "grid" | "line" => &['s'],
            "utrap" => &['w', 'd'],
            "sbend" => &['w', 'l'],
            "rooms" => &['w', 'o'],
            "hall" => &['w', 'l', 'o'],
            "pack" => &['s', 'r'],
            _ => &[],
        };
        let v = values(&rest, keys).map_err(usage)?;
        let kind = (|| -> Result<Kind, String> {
            Ok(match kind {
                "circle" => Kind::Circle { n, radius: range("r", v[0], 0.1, 50.0)? },
                "open" => Kind::Random { n, width: range("w", v[0], 2.0, 40.0)?, obstacles: 0 },
                "clutter" => Kind::Random {
                    n,
                    width: range("w", v[0], 2.0, 40.0)?,
                    obstacles: whole("o", v[1], 0, 200)?,
                },
                "cross" => Kind::Cross {
                    n,
                    streams: match whole("s", v[0], 2, 4)? {
                        3 => return Err("s must be 2 or 4, is 3".into()),
                        s => s,
                    },
                    angle_deg: range("a", v[1], 15.0, 165.0)?,
                    lane: range("l", v[2], MIN_SEPARATION, 11.9)?,
                },
                "door" | "funnel" => Kind::Passage {
                    n,
                    width: range("w", v[0], MIN_GAP, 5.0)?,
                    length: 0.2,
                    one_way: kind == "funnel",
                },
                "corridor" => Kind::Passage {
                    n,
                    width: range("w", v[0], MIN_GAP, 5.0)?,
                    length: range("l", v[1], 0.2, 10.0)?,
                    one_way: false,
                },
                "parked" => Kind::Parked { n, gap: range("g", v[0], MIN_SEPARATION, 1.0)? },
                "wallgoal" => Kind::WallGoal { n, gap: range("g", v[0], MIN_CLEARANCE, 1.0)? },
                "lab" => Kind::Lab { n },
                "labroom" => Kind::LabRoom { n },
                "grid" => Kind::Grid { n, spacing: range("s", v[0], MIN_SEPARATION, 5.0)? },
                "utrap" => {
                    Kind::UTrap { n, width: range("w", v[0], 1.0, 6.0)?, depth: range("d", v[1], 0.5, 6.0)? }
                }
                "sbend" => Kind::SBend {
                    n,
                    width: range("w", v[0], MIN_GAP, 2.0)?,
                    length: range("l", v[1], 4.0, 20.0)?,
                },
                "rooms" => Kind::Rooms {
                    n,
                    width: range("w", v[0], MIN_GAP, 3.0)?,
                    depth: 0.2,
                    offset: range("o", v[1], 0.0, 5.0)?,
                },
                "hall" => Kind::Rooms {
                    n,
                    width: range("w", v[0], MIN_GAP, 3.0)?,
                    depth: range("l", v[1], 0.2, 10.0)?,
                    offset: range("o", v[2], 0.0, 5.0)?,
                },
                "pack" => Kind::Pack {
                    n,
                    spacing: range("s", v[0], MIN_SEPARATION, 5.0)?,
                    radius: range("r", v[1], 1.0, 50.0)?,
                },
                _ => Kind::Line { n, spacing: range("s", v[0], MIN_SEPARATION, 5.0)? },
            })
        })()
        .and_then(Kind::checked_count)
        .map_err(fail)?;
        Ok(Family { name: name.to_owned(), kind })
    }

    /// The family's name, which is also every instance's scenario name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Number of robots of every instance.
    pub fn robot_count(&self) -> usize {
        self.kind.count()
    }

    /// The scenario of `seed`; the same seed always gives the same scenario.
    pub fn instance(&self, seed: u64) -> Result<Scenario, ScenarioError> {
        let fixed = |draft: Result<Draft, String>| {
            let reason = |reason| ScenarioError::Family { name: self.name.clone(), reason };
            let s = draft.map_err(reason)?.into_scenario(&self.name);
            s.validate().map_err(reason)?;
            check(&s).map_err(reason)?;
            Ok(s)
        };
        match &self.kind {
            Kind::Circle { n, radius } => fixed(Ok(shapes::circle(&mut self.rng(seed, 0), *n, *radius))),
            Kind::Random { n, width, obstacles } => random::draw(self, seed, *n, *width, Some(*obstacles)),
            Kind::LabRoom { n } => random::draw(self, seed, *n, 4.0, None),
            Kind::Cross { n, streams, angle_deg, lane } => {
                fixed(shapes::cross(*n, *streams, *angle_deg, *lane))
            }
            Kind::Passage { n, width, length, one_way } => {
                fixed(walls::passage(*n, *width, *length, *one_way))
            }
            Kind::Parked { n, gap } => fixed(shapes::parked(*n, *gap)),
            Kind::WallGoal { n, gap } => fixed(Ok(shapes::wall_goal(*n, *gap))),
            Kind::Lab { n } => fixed(Ok(shapes::lab(*n))),
            Kind::Grid { n, spacing } => fixed(Ok(shapes::grid(*n, *spacing))),
            Kind::Line { n, spacing } => fixed(Ok(shapes::line(*n, *spacing))),
            Kind::UTrap { n, width, depth } => {
                fixed(maps::u_trap(&mut self.rng(seed, 0), *n, *width, *depth))
            }
            Kind::SBend { n, width, length } => {
                fixed(maps::s_bend(&mut self.rng(seed, 0), *n, *width, *length))
            }
            Kind::Rooms { n, width, depth, offset } => {
                fixed(maps::rooms(&mut self.rng(seed, 0), *n, *width, *depth, *offset))
            }
            Kind::Pack { n, spacing, radius } => {
                fixed(maps::pack(&mut self.rng(seed, 0), *n, *spacing, *radius))
            }
        }
    }

    /// The generator's random stream for `seed` and draw `attempt`: apart from the start
    /// perturbation's (seeded by `seed` alone in [`Scenario::layout`]) and different for
    /// every family name.
    fn rng(&self, seed: u64, attempt: u64) -> ChaCha8Rng {
        // FNV-1a: stable across Rust versions, unlike the standard hasher.
        let name = self
            .name
            .bytes()
            .fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3));
        ChaCha8Rng::seed_from_u64(
            name ^ seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ attempt.wrapping_mul(0xC2B2_AE3D_27D4_EB4F),
        )
    }
}

impl Kind {
    fn count(&self) -> usize {
        match self {
            Kind::Circle { n, .. }
            | Kind::Random { n, .. }
            | Kind::Cross { n, .. }
            | Kind::Passage { n, .. }
            | Kind::Parked { n, .. }
            | Kind::WallGoal { n, .. }
            | Kind::Lab { n }
            | Kind::LabRoom { n }
            | Kind::Grid { n, .. }
            | Kind::Line { n, .. }
            | Kind::UTrap { n, .. }
            | Kind::SBend { n, .. }
            | Kind::Rooms { n, .. }
            | Kind::Pack { n, .. } => *n,
        }
    }

    /// Refuses robot counts the layout cannot split as it needs.
    fn checked_count(self) -> Result<Self, String> {
        let n = self.count();
        let (least, most) = match &self {
            Kind::Random { .. } => (1, 64),
            Kind::LabRoom { .. } => (1, 12),
            Kind::Circle { .. } | Kind::Grid { .. } | Kind::Line { .. } | Kind::Lab { .. } => (2, MAX_ROBOTS),
            _ => (2, MAX_ROBOTS),
        };
        if !(least..=most).contains(&n) {
            return Err(format!("N must lie in {least}..={most}, is {n}"));
        }
        let even = match &self {
            Kind::Cross { streams, .. } => Some(*streams),
            Kind::Passage { one_way: false, .. }
            | Kind::Parked { .. }
            | Kind::SBend { .. }
            | Kind::Rooms { .. } => Some(2),
            _ => None,
        };
        if let Some(k) = even
            && !n.is_multiple_of(k)
        {
            return Err(format!("N must be a multiple of {k}, is {n}"));
        }
        Ok(self)
    }
}

/// Parses `key value` parts such as `r8` or `w1.2`, exactly the keys given, in order.
fn values(parts: &[&str], keys: &[char]) -> Result<Vec<f64>, String> {
    if parts.len() != keys.len() {
        return Err(format!("{} parameter(s) after N, found {}", keys.len(), parts.len()));
    }
    parts
        .iter()
        .zip(keys)
        .map(|(p, k)| {
            let v = p.strip_prefix(*k).ok_or_else(|| format!("`{p}` should start with `{k}`"))?;
            v.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| format!("`{p}`: `{v}` is not a number"))
        })
        .collect()
}

fn range(key: &str, v: f64, lo: f64, hi: f64) -> Result<f64, String> {
    if (lo..=hi).contains(&v) { Ok(v) } else { Err(format!("{key} must lie in [{lo}, {hi}], is {v}")) }
}

fn whole(key: &str, v: f64, lo: usize, hi: usize) -> Result<usize, String> {
    range(key, v, lo as f64, hi as f64)?;
    if v.fract() != 0.0 {
        return Err(format!("{key} must be a whole number, is {v}"));
    }
    // In range and whole, so the conversion is exact.
    Ok(v as usize)
}

/// A family's layout before it becomes a [`Scenario`].
struct Draft {
    /// Start and goal of every robot.
    legs: Vec<(Vec2, Vec2)>,
    obstacles: Vec<ObstacleSpec>,
    /// The walled arena, if any: lower-left and upper-right corners.
    arena: Option<(Vec2, Vec2)>,
    description: String,
}

impl Draft {
    /// The scenario, with a step limit that gives every robot three times its straight
    /// path at the paper's speed, and at least the paper's 1000 steps.
    fn into_scenario(self, name: &str) -> Scenario {
        let p = Params::default();
        let longest = self.legs.iter().map(|(s, g)| (g - s).norm()).fold(0.0, f64::max);
        let dt = 0.1;
        let steps = (3.0 * longest / (p.speed * dt)).ceil();
        // Arenas are bounded where they come in, so `steps` is far below usize::MAX.
        let max_steps = if steps.is_finite() { (steps as usize).max(1000) } else { 1000 };
        Scenario {
            name: name.to_owned(),
            description: self.description,
            max_steps,
            dt,
            start_perturbation: super::MAX_START_PERTURBATION,
            params: ParamsSpec::default(),
            arena: self.arena.map(|(lo, hi)| ArenaSpec {
                min: [lo.x, lo.y],
                max: [hi.x, hi.y],
                border_is_obstacle: true,
            }),
            robots: RobotsSpec::List {
                robots: self
                    .legs
                    .iter()
                    .map(|(s, g)| RobotSpec { start: [s.x, s.y], goal: [g.x, g.y] })
                    .collect(),
            },
            obstacles: self.obstacles,
        }
    }
}

/// The starts and goals of a scenario with listed robots.
pub(crate) fn legs(s: &Scenario) -> Vec<(Vec2, Vec2)> {
    match &s.robots {
        RobotsSpec::List { robots } => {
            robots.iter().map(|r| (super::v2(r.start), super::v2(r.goal))).collect()
        }
        _ => Vec::new(),
    }
}

/// The rules every instance keeps (the module's documentation); the first broken one.
pub(crate) fn check(s: &Scenario) -> Result<(), String> {
    let legs = legs(s);
    for (i, (si, gi)) in legs.iter().enumerate() {
        for (j, (sj, gj)) in legs.iter().enumerate().take(i) {
            if (si - sj).norm() < MIN_SEPARATION - 1e-9 {
                return Err(format!(
                    "robots {j} and {i} start {:.3} m apart, below {MIN_SEPARATION} m",
                    (si - sj).norm()
                ));
            }
            if (gi - gj).norm() < MIN_SEPARATION - 1e-9 {
                return Err(format!(
                    "robots {j} and {i} have goals {:.3} m apart, below {MIN_SEPARATION} m",
                    (gi - gj).norm()
                ));
            }
        }
    }
    let obstacles = s.obstacles();
    for (i, (st, g)) in legs.iter().enumerate() {
        for (what, p) in [("start", st), ("goal", g)] {
            if let Some(near) = obstacles.nearest(p)
                && near.distance < MIN_CLEARANCE - 1e-9
            {
                return Err(format!(
                    "robot {i}'s {what} is {:.3} m from a surface, below {MIN_CLEARANCE} m",
                    near.distance
                ));
            }
        }
    }
    if let Some(a) = &s.arena {
        let grid = Grid::new(super::v2(a.min), super::v2(a.max), &obstacles, s.params().safety_radius);
        if let Some(i) = legs.iter().position(|(st, g)| !grid.connected(st, g)) {
            return Err(format!("robot {i}'s goal cannot be reached from its start"));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests;
