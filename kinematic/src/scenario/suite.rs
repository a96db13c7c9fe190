//! Suites: named sets of scenarios and families `rpf eval --suite` runs, and [`Source`],
//! what one name stands for.
//!
//! Training, validation and test are kept apart: [`TRAINING`] are the arenas `rpf train`
//! flies (and validates on, with seeds of their own); the `validation` suite holds
//! families for choosing among checkpoints or settings, held out of training; the
//! `generalisation` suite holds the test families, neither trained nor validated on.

use std::path::Path;

use super::{BUILT_IN, EVALUATION, Family, Scenario, ScenarioError};

/// The arenas `rpf train` cycles through by default (`rpf_train::TrainConfig::paper`; a
/// test keeps the two equal). No suite but `paper` (the paper's own evaluation, which
/// tests on two of its training arenas) holds one of these or a family laid out like one.
pub const TRAINING: [&str; 6] =
    ["arena-dense-6", "swap-6-r2", "swap-8-r4", "swap-8-r7", "swap-8-r10", "room-6"];

/// A named set of scenarios and families.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Suite {
    /// Its name, as `--suite` takes it.
    pub name: &'static str,
    /// One line on what it is for.
    pub description: &'static str,
    /// Built-in scenario or family names.
    pub members: &'static [&'static str],
    /// Seeds per member and method when `--seeds` is not given.
    pub seeds: u64,
}

/// The test families: every family, several sizes each, N up to 64, none trained or
/// validated on.
const GENERALISATION: [&str; 39] = [
    "circle-4-r1",
    "circle-16-r3",
    "circle-24-r8",
    "circle-32-r10",
    "circle-64-r6",
    "circle-64-r16",
    "open-16-w8",
    "open-32-w12",
    "clutter-10-w10-o10",
    "clutter-16-w10-o16",
    "clutter-32-w14-o28",
    "cross-4-s2-a90-l1",
    "cross-16-s2-a60-l0.8",
    "cross-16-s4-a90-l1",
    "cross-32-s4-a45-l0.6",
    "door-6-w1.2",
    "door-16-w0.6",
    "corridor-8-w0.8-l3",
    // Two-way corridors a pair can only pass in by stepping to the walls, and single file
    // (added with the rules for passages, never run before they were final).
    "corridor-2-w0.55-l5",
    "corridor-10-w0.65-l3",
    "corridor-4-w0.43-l3",
    "door-6-w0.45",
    // Single file, added with the second version of giving way (never run before it).
    "corridor-6-w0.44-l2",
    "door-4-w0.42",
    "funnel-16-w0.8",
    "parked-8-g0.5",
    "parked-16-g0.4",
    "wallgoal-12-g0.25",
    "wallgoal-32-g0.3",
    "lab-12",
    "labroom-8",
    "grid-16-s1",
    "grid-36-s0.6",
    "line-8-s0.6",
    // Rooms a field alone cannot find its way through, added with guidance (issue 35) and
    // first run when it was final: other sizes than the validation's, drawn per seed.
    "utrap-6-w2.2-d1.6",
    "sbend-4-w0.8-l6",
    "rooms-12-w0.7-o1.4",
    "hall-4-w0.44-l4-o1.2",
    "pack-16-s0.5-r4",
];

/// Families held out of training and of the test, for choosing checkpoints and settings:
/// the same generators at other parameters.
const VALIDATION: [&str; 42] = [
    "circle-12-r4.5",
    "circle-48-r12",
    // Dense rings, doors and funnels narrower than two robots, a bigger clutter and the
    // lab room with ten: the first sixteen could not tell the inter-robot scale κ's
    // candidates apart (docs/rpf.md).
    "circle-12-r2.5",
    "circle-20-r3.5",
    "circle-24-r4",
    "door-12-w0.6",
    "funnel-12-w0.8",
    "clutter-20-w10-o20",
    "lab-10",
    "open-24-w10",
    "clutter-12-w9-o12",
    "clutter-24-w12-o20",
    "cross-8-s2-a120-l1.2",
    "cross-8-s4-a90-l0.8",
    "door-8-w0.8",
    "corridor-6-w1-l2",
    "funnel-8-w1",
    "parked-12-g0.6",
    "wallgoal-16-g0.4",
    "lab-8",
    "labroom-6",
    "grid-25-s0.8",
    "line-6-s0.8",
    // Narrow two-way corridors and single file: the rules for passages were made on these
    // (docs/rpf.md).
    "corridor-2-w0.6-l4",
    "corridor-2-w0.5-l3",
    "corridor-12-w0.6-l2",
    "corridor-2-w0.4-l2",
    "corridor-4-w0.4-l2",
    // Traps, an S, doors and corridors off the straight line, packed goals: guidance and
    // its settings were made on these (docs/rpf.md, "Guidance").
    "utrap-4-w2-d1.2",
    "utrap-3-w2.6-d2",
    "sbend-4-w1-l5",
    "sbend-2-w0.7-l7",
    "rooms-12-w0.8-o1",
    "hall-4-w0.46-l3-o1",
    "pack-9-s0.5-r3",
    "pack-16-s0.6-r4.5",
    // Narrower and longer doors and corridors, more robots at them, tighter packing: the
    // reservation queue and arrival order were made on these (docs/rpf.md, "Traffic").
    "rooms-10-w0.75-o1.5",
    "rooms-12-w0.65-o1.2",
    "hall-4-w0.42-l4.5-o1",
    "hall-6-w0.45-l3.5-o0.8",
    "pack-12-s0.5-r3.5",
    "pack-16-s0.45-r4",
];

/// Every suite.
pub const SUITES: [Suite; 4] = [
    Suite {
        name: "paper",
        description: "the paper's four evaluation scenarios, what `rpf eval` runs by default",
        members: &EVALUATION,
        seeds: 20,
    },
    Suite {
        name: "generalisation",
        description: "the test families: every family at several sizes, up to 64 robots, never trained or validated on",
        members: &GENERALISATION,
        seeds: 20,
    },
    Suite {
        name: "validation",
        description: "families held out of training and of the test, for choosing checkpoints and settings",
        members: &VALIDATION,
        seeds: 20,
    },
    Suite {
        name: "smoke",
        description: "three small families, a quick check that the suite machinery runs",
        members: &["circle-4-r1", "door-4-w0.8", "clutter-4-w5-o4"],
        seeds: 2,
    },
];

/// The suites' names, for messages.
pub(crate) fn names() -> String {
    SUITES.iter().map(|s| s.name).collect::<Vec<_>>().join(", ")
}

impl Suite {
    /// The suite called `name`.
    pub fn find(name: &str) -> Result<&'static Suite, ScenarioError> {
        SUITES.iter().find(|s| s.name == name).ok_or_else(|| ScenarioError::NoSuite { name: name.to_owned() })
    }
}

/// What a scenario name stands for: one scenario, or a family that lays out one per seed.
#[derive(Clone, Debug, PartialEq)]
pub enum Source {
    /// A built-in scenario or a TOML file: the same scenario for every seed (which still
    /// sets its perturbation and, for random layouts, its starts and goals).
    Scenario(Box<Scenario>),
    /// A generated family.
    Family(Family),
}

impl Source {
    /// A built-in scenario by name (these keep their exact layouts), else a family name,
    /// else a TOML file at that path.
    pub fn resolve(name_or_path: &str) -> Result<Self, ScenarioError> {
        if BUILT_IN.iter().any(|(n, _)| *n == name_or_path) {
            return Scenario::load(name_or_path).map(|s| Source::Scenario(Box::new(s)));
        }
        if Family::looks_like(name_or_path) {
            match Family::parse(name_or_path) {
                Ok(f) => return Ok(Source::Family(f)),
                // A file that happens to be named like a family is still a file.
                Err(e) if !Path::new(name_or_path).is_file() => return Err(e),
                Err(_) => {}
            }
        }
        Scenario::load(name_or_path).map(|s| Source::Scenario(Box::new(s)))
    }

    /// The name results are filed under: the scenario's, or the family's.
    pub fn name(&self) -> &str {
        match self {
            Source::Scenario(s) => &s.name,
            Source::Family(f) => f.name(),
        }
    }

    /// The scenario to run with `seed`.
    pub fn instance(&self, seed: u64) -> Result<Scenario, ScenarioError> {
        match self {
            Source::Scenario(s) => Ok(s.as_ref().clone()),
            Source::Family(f) => f.instance(seed),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::RobotsSpec;

    #[test]
    fn every_suite_member_resolves_and_lays_out() {
        for suite in SUITES {
            assert!(!suite.members.is_empty() && suite.seeds > 0, "{}", suite.name);
            for m in suite.members {
                let source = Source::resolve(m).unwrap_or_else(|e| panic!("{}: {e}", suite.name));
                assert_eq!(source.name(), *m);
                let s = source.instance(0).unwrap_or_else(|e| panic!("{m}: {e}"));
                assert_eq!(s.name, *m);
                assert!(s.layout(0).is_ok(), "{m}");
            }
        }
        assert_eq!(Suite::find("paper").unwrap().members, EVALUATION);
        let e = Suite::find("nope").unwrap_err();
        assert!(e.to_string().contains("generalisation"), "{e}");
    }

    #[test]
    fn test_validation_and_training_are_disjoint() {
        let test = Suite::find("generalisation").unwrap().members;
        let validation = Suite::find("validation").unwrap().members;
        assert!(test.iter().all(|m| !validation.contains(m) && !TRAINING.contains(m)));
        assert!(validation.iter().all(|m| !TRAINING.contains(m)));
        // No circle family is a training circle under another name.
        let circle = |s: &Scenario| -> Option<(usize, i64)> {
            match &s.robots {
                RobotsSpec::Circle { count, radius, .. } => Some((*count, (radius * 1000.0).round() as i64)),
                RobotsSpec::List { robots } => {
                    let r = robots[0].start[0].hypot(robots[0].start[1]);
                    let on_circle = robots.iter().all(|p| (p.start[0].hypot(p.start[1]) - r).abs() < 1e-9)
                        && s.obstacles.is_empty()
                        && s.arena.is_none();
                    on_circle.then(|| (robots.len(), (r * 1000.0).round() as i64))
                }
                RobotsSpec::Random { .. } => None,
            }
        };
        let trained: Vec<_> = TRAINING.iter().filter_map(|t| circle(&Scenario::load(t).unwrap())).collect();
        assert_eq!(trained.len(), 4);
        for m in test.iter().chain(validation) {
            let s = Source::resolve(m).unwrap().instance(0).unwrap();
            if let Some(c) = circle(&s) {
                assert!(!trained.contains(&c), "{m} is a training circle");
            }
        }
    }

    #[test]
    fn built_in_names_keep_their_scenarios() {
        for (name, _) in BUILT_IN {
            assert_eq!(
                Source::resolve(name).unwrap(),
                Source::Scenario(Box::new(Scenario::load(name).unwrap()))
            );
        }
        assert!(matches!(Source::resolve("circle-24-r8"), Ok(Source::Family(_))));
        assert!(matches!(Source::resolve("circle-24"), Err(ScenarioError::Family { .. })));
        assert!(matches!(Source::resolve("nowhere"), Err(ScenarioError::NotFound { .. })));
    }
}
