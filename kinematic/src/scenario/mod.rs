//! Scenarios: who starts where, goes where, among which obstacles; TOML files under
//! `scenarios/` and the paper's four built in by name; families generated from a name and
//! a seed ([`family`]) and the suites of them `rpf eval --suite` runs ([`suite`]).

use std::path::{Path, PathBuf};

use rpf_planner::{Params, Vec2};
use serde::Deserialize;

pub mod family;
mod layout;
pub mod suite;

pub use family::Family;
pub use layout::ScenarioLayout;
pub use suite::{SUITES, Source, Suite};

/// The largest start perturbation a scenario may ask for, m: enough to break a perfectly
/// symmetric start, small enough to change no result but a stalemate.
pub const MAX_START_PERTURBATION: f64 = 0.01;

/// The scenarios built in by name, each the TOML file of the same name in `scenarios/`.
pub const BUILT_IN: [(&str, &str); 9] = [
    ("circle-8-r3", include_str!("../../../scenarios/circle-8-r3.toml")),
    ("circle-8-r8", include_str!("../../../scenarios/circle-8-r8.toml")),
    ("swap-6-r2", include_str!("../../../scenarios/swap-6-r2.toml")),
    ("arena-dense-6", include_str!("../../../scenarios/arena-dense-6.toml")),
    ("swap-8-r4", include_str!("../../../scenarios/swap-8-r4.toml")),
    ("swap-8-r7", include_str!("../../../scenarios/swap-8-r7.toml")),
    ("swap-8-r10", include_str!("../../../scenarios/swap-8-r10.toml")),
    ("room-6", include_str!("../../../scenarios/room-6.toml")),
    ("lab-6", include_str!("../../../scenarios/lab-6.toml")),
];

/// The paper's evaluation: the scenarios `rpf eval` runs by default. `swap-8-r4`,
/// `swap-8-r7`, `swap-8-r10` and `room-6` are built in as training arenas only
/// (docs/training.md), `lab-6` as the default fleet's dry run held out of training.
pub const EVALUATION: [&str; 4] = ["circle-8-r3", "circle-8-r8", "swap-6-r2", "arena-dense-6"];

/// Why a scenario could not be loaded or laid out.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ScenarioError {
    /// Neither a built-in name nor a readable file.
    #[error("no scenario `{name}`: not a built-in ({}) and not a readable file: {source}", built_in_names())]
    NotFound {
        /// What was asked for.
        name: String,
        /// Why the file could not be read.
        source: std::io::Error,
    },
    /// The TOML does not parse or does not match the schema.
    #[error("{origin}: {message}")]
    Parse {
        /// The file or built-in name.
        origin: String,
        /// The parser's message, with line and column.
        message: String,
    },
    /// The values are out of range.
    #[error("{origin}: {reason}")]
    Invalid {
        /// The file or built-in name.
        origin: String,
        /// What is wrong.
        reason: String,
    },
    /// Random starts and goals meeting the constraints could not be drawn.
    #[error(
        "{origin}: seed {seed}: could not place robot {robot} clear of obstacles and other robots after {attempts} attempts; loosen min_separation, min_clearance or min_travel"
    )]
    Infeasible {
        /// The file or built-in name.
        origin: String,
        /// The seed.
        seed: u64,
        /// The robot that did not fit.
        robot: usize,
        /// How often it was tried.
        attempts: usize,
    },
    /// A family name that does not parse, or whose parameters break a family's rules.
    #[error("scenario family `{name}`: {reason}")]
    Family {
        /// The name asked for.
        name: String,
        /// What is wrong, with the grammar where that helps.
        reason: String,
    },
    /// A random family could not draw a layout that is passable by construction.
    #[error(
        "{origin}: seed {seed}: no passable layout in {attempts} draws (the last: {reason}); use fewer robots or obstacles, or a larger arena"
    )]
    Unpassable {
        /// The family.
        origin: String,
        /// The seed.
        seed: u64,
        /// Layouts drawn.
        attempts: usize,
        /// Why the last draw was refused.
        reason: String,
    },
    /// No suite of that name.
    #[error("no suite `{name}`; the suites are {}", suite::names())]
    NoSuite {
        /// The name asked for.
        name: String,
    },
}

fn built_in_names() -> String {
    BUILT_IN.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
}

/// A scenario as written in TOML.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Its name, used in results and file names.
    pub name: String,
    /// One line on what it tests.
    #[serde(default)]
    pub description: String,
    /// Steps before an episode ends unfinished (the paper: 1000).
    #[serde(default = "default_max_steps")]
    pub max_steps: usize,
    /// Step length, s (the paper: 0.1).
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// Radius of the seeded random shift of every start, m (at most 0.01).
    #[serde(default)]
    pub start_perturbation: f64,
    /// Planner constants that differ from the paper's.
    #[serde(default)]
    pub params: ParamsSpec,
    /// The flight area; with `border_is_obstacle` its border repels like an obstacle.
    #[serde(default)]
    pub arena: Option<ArenaSpec>,
    /// How robots start and where they go.
    pub robots: RobotsSpec,
    /// Static obstacles.
    #[serde(default)]
    pub obstacles: Vec<ObstacleSpec>,
}

fn default_max_steps() -> usize {
    1000
}

fn default_dt() -> f64 {
    0.1
}

/// Overrides of [`Params`]; absent keys keep the paper's values.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ParamsSpec {
    /// v, m/s.
    pub speed: Option<f64>,
    /// r, m.
    pub safety_radius: Option<f64>,
    /// d_r, m.
    pub detection_range: Option<f64>,
    /// ρ, m.
    pub influence_range: Option<f64>,
    /// F̄_in.
    pub wall_threshold: Option<f64>,
    /// d_m, m.
    pub goal_range: Option<f64>,
}

/// The flight area.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ArenaSpec {
    /// Lower-left corner, m.
    pub min: [f64; 2],
    /// Upper-right corner, m.
    pub max: [f64; 2],
    /// Whether the border is an obstacle (as in the paper's lab experiment).
    #[serde(default)]
    pub border_is_obstacle: bool,
}

/// How robots are laid out.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(tag = "layout", rename_all = "kebab-case", deny_unknown_fields)]
pub enum RobotsSpec {
    /// Evenly on a circle; each goes to the antipode.
    Circle {
        /// Number of robots.
        count: usize,
        /// Circle radius, m.
        radius: f64,
        /// Circle centre, m.
        #[serde(default)]
        center: [f64; 2],
        /// Rotate the whole circle by a seeded random angle (the paper's "random initial
        /// positions" of training arena b).
        #[serde(default)]
        random_phase: bool,
    },
    /// Seeded random starts and goals inside the arena.
    Random {
        /// Number of robots.
        count: usize,
        /// Least distance between two starts and between two goals, m.
        min_separation: f64,
        /// Least distance of a start or goal from any obstacle surface, m.
        min_clearance: f64,
        /// Least start–goal distance, m.
        #[serde(default)]
        min_travel: f64,
    },
    /// Given starts and goals.
    List {
        /// One entry per robot.
        robots: Vec<RobotSpec>,
    },
}

/// One robot of a [`RobotsSpec::List`].
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// Start, m.
    pub start: [f64; 2],
    /// Goal, m.
    pub goal: [f64; 2],
}

/// An obstacle in TOML.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(tag = "shape", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ObstacleSpec {
    /// A cylinder.
    Circle {
        /// Centre, m.
        center: [f64; 2],
        /// Radius, m.
        radius: f64,
    },
    /// A box or wall.
    Rect {
        /// Centre, m.
        center: [f64; 2],
        /// Side lengths along its own axes, m.
        size: [f64; 2],
        /// Rotation, degrees counter-clockwise.
        #[serde(default)]
        yaw_deg: f64,
    },
}

pub(crate) fn v2(a: [f64; 2]) -> Vec2 {
    Vec2::new(a[0], a[1])
}

/// The largest scenario file read (one of a thousand robots is some 100 KiB).
pub const SCENARIO_MAX_BYTES: u64 = 16 * rpf_files::MIB;

impl Scenario {
    /// A built-in scenario by name, or else a TOML file at that path.
    pub fn load(name_or_path: &str) -> Result<Self, ScenarioError> {
        if let Some((_, text)) = BUILT_IN.iter().find(|(n, _)| *n == name_or_path) {
            return Scenario::from_toml(text, name_or_path);
        }
        let path = PathBuf::from(name_or_path);
        let text = rpf_files::read_to_string(&path, SCENARIO_MAX_BYTES, "a scenario file")
            .map_err(|source| ScenarioError::NotFound { name: name_or_path.to_owned(), source })?;
        Scenario::from_toml(&text, &path.display().to_string())
    }

    /// Every built-in scenario.
    pub fn built_in() -> Vec<Scenario> {
        BUILT_IN.iter().filter_map(|(n, t)| Scenario::from_toml(t, n).ok()).collect()
    }

    /// The paper's evaluation scenarios, [`EVALUATION`].
    pub fn evaluation() -> Vec<Scenario> {
        Scenario::built_in().into_iter().filter(|s| EVALUATION.contains(&s.name.as_str())).collect()
    }

    /// Parses and validates a scenario; `origin` names it in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, ScenarioError> {
        let s: Scenario = toml::from_str(text)
            .map_err(|e| ScenarioError::Parse { origin: origin.to_owned(), message: e.to_string() })?;
        s.validate().map_err(|reason| ScenarioError::Invalid { origin: origin.to_owned(), reason })?;
        Ok(s)
    }

    /// Reads a scenario file.
    pub fn from_path(path: &Path) -> Result<Self, ScenarioError> {
        let text = rpf_files::read_to_string(path, SCENARIO_MAX_BYTES, "a scenario file")
            .map_err(|source| ScenarioError::NotFound { name: path.display().to_string(), source })?;
        Scenario::from_toml(&text, &path.display().to_string())
    }

    /// The planner constants of this scenario.
    pub fn params(&self) -> Params {
        let d = Params::default();
        let p = &self.params;
        Params {
            speed: p.speed.unwrap_or(d.speed),
            safety_radius: p.safety_radius.unwrap_or(d.safety_radius),
            detection_range: p.detection_range.unwrap_or(d.detection_range),
            influence_range: p.influence_range.unwrap_or(d.influence_range),
            wall_threshold: p.wall_threshold.unwrap_or(d.wall_threshold),
            goal_range: p.goal_range.unwrap_or(d.goal_range),
        }
    }

    pub(crate) fn validate(&self) -> Result<(), String> {
        let positive = |what: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("{what} must be a positive number, is {v}"))
            }
        };
        positive("dt", self.dt)?;
        if self.max_steps == 0 {
            return Err("max_steps must be at least 1".into());
        }
        if !(0.0..=MAX_START_PERTURBATION).contains(&self.start_perturbation) {
            return Err(format!(
                "start_perturbation is {} m; it must lie in [0, {MAX_START_PERTURBATION}] m",
                self.start_perturbation
            ));
        }
        let p = self.params();
        positive("params.speed", p.speed)?;
        positive("params.safety_radius", p.safety_radius)?;
        positive("params.detection_range", p.detection_range)?;
        positive("params.influence_range", p.influence_range)?;
        positive("params.goal_range", p.goal_range)?;
        if !(p.wall_threshold.is_finite() && p.wall_threshold >= 0.0) {
            return Err(format!("params.wall_threshold must be ≥ 0, is {}", p.wall_threshold));
        }
        if let Some(a) = &self.arena
            && (!(a.min[0] < a.max[0] && a.min[1] < a.max[1])
                || a.min.iter().chain(&a.max).any(|v| !v.is_finite()))
        {
            return Err(format!("arena: min {:?} must lie below and left of max {:?}", a.min, a.max));
        }
        for (k, o) in self.obstacles.iter().enumerate() {
            match o {
                ObstacleSpec::Circle { center, radius } => {
                    positive(&format!("obstacles[{k}].radius"), *radius)?;
                    finite(&format!("obstacles[{k}].center"), center)?;
                }
                ObstacleSpec::Rect { center, size, yaw_deg } => {
                    positive(&format!("obstacles[{k}].size[0]"), size[0])?;
                    positive(&format!("obstacles[{k}].size[1]"), size[1])?;
                    finite(&format!("obstacles[{k}].center"), center)?;
                    finite(&format!("obstacles[{k}].yaw_deg"), &[*yaw_deg, 0.0])?;
                }
            }
        }
        match &self.robots {
            RobotsSpec::Circle { count, radius, center, .. } => {
                if *count == 0 {
                    return Err("robots.count must be at least 1".into());
                }
                positive("robots.radius", *radius)?;
                finite("robots.center", center)?;
            }
            RobotsSpec::Random { count, min_separation, min_clearance, min_travel } => {
                if *count == 0 {
                    return Err("robots.count must be at least 1".into());
                }
                if self.arena.is_none() {
                    return Err("layout = \"random\" needs an [arena] to draw starts and goals in".into());
                }
                for (what, v) in [
                    ("min_separation", min_separation),
                    ("min_clearance", min_clearance),
                    ("min_travel", min_travel),
                ] {
                    if !(v.is_finite() && *v >= 0.0) {
                        return Err(format!("robots.{what} must be ≥ 0, is {v}"));
                    }
                }
            }
            RobotsSpec::List { robots } => {
                if robots.is_empty() {
                    return Err("robots.robots must list at least one robot".into());
                }
                for (k, r) in robots.iter().enumerate() {
                    finite(&format!("robots.robots[{k}].start"), &r.start)?;
                    finite(&format!("robots.robots[{k}].goal"), &r.goal)?;
                }
            }
        }
        Ok(())
    }

    /// Number of robots.
    pub fn robot_count(&self) -> usize {
        match &self.robots {
            RobotsSpec::Circle { count, .. } | RobotsSpec::Random { count, .. } => *count,
            RobotsSpec::List { robots } => robots.len(),
        }
    }
}

fn finite(what: &str, v: &[f64; 2]) -> Result<(), String> {
    if v.iter().all(|x| x.is_finite()) { Ok(()) } else { Err(format!("{what} must be finite, is {v:?}")) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn built_ins_parse_and_lay_out() {
        assert_eq!(Scenario::built_in().len(), BUILT_IN.len());
        for (name, _) in BUILT_IN {
            let s = Scenario::load(name).unwrap();
            assert_eq!(s.name, name);
            let l = s.layout(3).unwrap();
            assert_eq!(l.starts.len(), s.robot_count());
            assert_eq!(l.goals.len(), s.robot_count());
        }
    }

    #[test]
    fn circle_swaps_to_the_antipode_within_the_perturbation() {
        let s = Scenario::load("circle-8-r3").unwrap();
        let l = s.layout(0).unwrap();
        for (st, g) in l.starts.iter().zip(&l.goals) {
            assert!((st.norm() - 3.0).abs() <= s.start_perturbation + 1e-12);
            assert!((g.norm() - 3.0).abs() < 1e-12);
            assert!((st + g).norm() <= s.start_perturbation + 1e-12);
        }
    }

    #[test]
    fn layouts_are_deterministic_per_seed() {
        let s = Scenario::load("arena-dense-6").unwrap();
        assert_eq!(s.layout(5).unwrap(), s.layout(5).unwrap());
        assert_ne!(s.layout(5).unwrap().starts, s.layout(6).unwrap().starts);
    }

    #[test]
    fn random_starts_and_goals_respect_clearance_and_separation() {
        let s = Scenario::load("arena-dense-6").unwrap();
        let RobotsSpec::Random { min_separation, min_clearance, min_travel, .. } = s.robots.clone() else {
            panic!("arena-dense-6 is random")
        };
        for seed in 0..50 {
            let l = s.layout(seed).unwrap();
            for (i, (st, g)) in l.starts.iter().zip(&l.goals).enumerate() {
                // The perturbation is zero in this scenario, so constraints hold exactly.
                for p in [st, g] {
                    assert!(
                        l.obstacles.nearest(p).unwrap().distance >= min_clearance,
                        "seed {seed} robot {i}"
                    );
                }
                assert!((g - st).norm() >= min_travel);
                for j in 0..i {
                    assert!((l.starts[j] - st).norm() >= min_separation);
                    assert!((l.goals[j] - g).norm() >= min_separation);
                }
            }
        }
    }

    #[test]
    fn bad_files_name_the_problem() {
        let e = Scenario::from_toml(
            "name = \"x\"\n[robots]\nlayout = \"circle\"\ncount = 0\nradius = 1.0\n",
            "x.toml",
        )
        .unwrap_err();
        assert_eq!(e.to_string(), "x.toml: robots.count must be at least 1");
        let e = Scenario::from_toml("name = \"x\"\nstart_perturbation = 0.5\n[robots]\nlayout = \"circle\"\ncount = 2\nradius = 1.0\n", "x.toml")
            .unwrap_err();
        assert!(e.to_string().contains("start_perturbation is 0.5 m"), "{e}");
        let e = Scenario::from_toml(
            "name = \"x\"\nbogus = 1\n[robots]\nlayout = \"circle\"\ncount = 2\nradius = 1.0\n",
            "y.toml",
        )
        .unwrap_err();
        assert!(e.to_string().starts_with("y.toml: ") && e.to_string().contains("bogus"), "{e}");
        let e = Scenario::from_toml("name = \"x\"\n[robots]\nlayout = \"spiral\"\n", "z.toml").unwrap_err();
        assert!(e.to_string().contains("spiral"), "{e}");
        let e = Scenario::load("no-such-scenario").unwrap_err();
        assert!(e.to_string().contains("circle-8-r3"), "{e}");
        let e = Scenario::from_toml(
            "name = \"x\"\n[arena]\nmin = [0.0, 0.0]\nmax = [1.0, 1.0]\n[robots]\nlayout = \"random\"\ncount = 5\nmin_separation = 5.0\nmin_clearance = 0.0\n",
            "tight.toml",
        )
        .unwrap()
        .layout(1)
        .unwrap_err();
        assert!(matches!(e, ScenarioError::Infeasible { robot: 1, .. }), "{e}");
    }
}
