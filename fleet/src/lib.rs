//! The rpf fleet file, `fleet.toml`: Motive, the Crazyradios, the arena, the planner, the
//! safety thresholds and the drones, parsed and checked (docs/fleet.md documents every key).
//!
//! - [`check_str`] / [`check_file`] / [`Fleet::load`]: the file checked, every finding a
//!   [`Diagnostic`] with file, line and column, and the [`Fleet`] when there is no error.
//! - [`fleet`]: the [`Fleet`] and its parts, with defaults filled in ([`fleet::defaults`]).
//! - [`budget`]: the packets per second each radio must send, against its budget (one of
//!   the file's cross checks, and what `rpf check` prints).
//! - [`Geofence`]: the arena shrunk by the margin, up to the ceiling less the margin: the
//!   one rule the safety filter, `rpf check`, the operator's goals and the drawings share.
//! - [`DroneUri`]: the drones' `radio://` and `udp://` URIs.
//! - [`manoeuvre`]: the take-off and landing figures the file's heights and timeouts are
//!   checked against, which the station's mission flies by.
//! - [`stored_fleet`]: a fleet file stored in a recording, read back for a replay.
//!
//! What this crate does not do: fly. It knows the file and what the file implies (the
//! geofence, the radio budget); the flight, the safety filter and the planner tick are
//! rpf-station's, which depends on this crate.
//!
//! A fleet file goes through two layers, like ripgrep's low and high arguments: the text is
//! parsed into the file as written (every value with its span, each section on its own so
//! every broken entry is reported), then built into a [`Fleet`] with defaults filled in,
//! range checks where each value stands, and cross checks (duplicates, channels, geometry,
//! radio budget). A [`Diagnostic`] renders rustc-style: `file:line:column`, the line, a
//! caret and what to change.
//!
//! ```
//! let text = r#"
//! [mocap]
//! server = "192.168.1.10"
//! [[radio]]
//! dongle = 0
//! channel = 80
//! [arena]
//! min = [-2.0, -2.0]
//! max = [2.0, 2.0]
//! ceiling = 2.0
//! [planner]
//! method = "apf"
//! [[drone]]
//! name = "cf1"
//! uri = "radio://0/80/2M/E7E7E7E701"
//! start = [-1.0, 0.0]
//! goal = [1.0, 0.0]
//! "#;
//! let checked = rpf_fleet::check_str(text, "fleet.toml");
//! let fleet = checked.fleet.expect("a valid fleet");
//! assert_eq!(fleet.drones[0].uri.radio().map(|u| u.channel), Some(80));
//! assert_eq!(rpf_fleet::budget::load(&fleet, 0).setpoints, 10.0);
//!
//! let broken = text.replace("channel = 80", "channel = 81");
//! let checked = rpf_fleet::check_str(&broken, "fleet.toml");
//! assert!(checked.fleet.is_none());
//! assert!(checked.diagnostics.to_string().contains("fleet.toml:15:7"));
//! ```
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod budget;
mod build;
mod checks;
mod diagnostic;
pub mod fleet;
pub mod geofence;
pub mod manoeuvre;
mod schema;
pub mod stored_fleet;
mod uri;

use std::path::Path;

pub use budget::RadioLoad;
pub use checks::{PlaceProblem, place_problem};
pub use diagnostic::{Diagnostic, Diagnostics, LineCol, Severity, line_col};
pub use fleet::{
    Arena, Drone, Fleet, Gains, LegMode, LiveAccess, Mocap, Planner, PositionSource, Radio, RigidBody,
    Safety, Transmission, UpAxis,
};
pub use geofence::Geofence;
pub use uri::{Datarate, DroneUri, MAX_CHANNEL, RadioUri, UdpUri, UriError};

/// The result of checking a fleet file: the fleet if there is no error, and every finding.
#[derive(Clone, Debug)]
pub struct Checked {
    /// The fleet, present exactly when [`Checked::diagnostics`] holds no error.
    pub fleet: Option<Fleet>,
    /// Every error and warning, with the file's text to render them.
    pub diagnostics: Diagnostics,
}

/// Why a fleet file could not be used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FleetError {
    /// The file could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The fleet file.
        path: std::path::PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// There is no file at the path: most often a first run in a folder without a fleet.
    #[error(
        "{}: no such fleet file; `rpf init` writes the commented default one as ./fleet.toml \
         (`rpf init DIR`: DIR/fleet.toml)",
        path.display()
    )]
    Missing {
        /// The fleet file.
        path: std::path::PathBuf,
    },
    /// The file has errors; the diagnostics say where and what to change.
    #[error("{0}")]
    Invalid(Diagnostics),
}

/// Checks the fleet file `text`; `origin` names it in messages. Pure: the policy file is
/// not looked for (see [`check_file`]).
pub fn check_str(text: &str, origin: &str) -> Checked {
    let mut items = Vec::new();
    let mut fleet = None;
    if let Some(raw) = schema::parse(text, &mut items)
        && let Some((f, spans)) = build::build(&raw, &mut items)
    {
        checks::run(&f, &spans, &mut items);
        fleet = Some(f);
    }
    // A bad value in [defaults] is found once per drone that inherits it; say it once.
    let mut seen = std::collections::HashSet::new();
    items.retain(|d| seen.insert((d.span.clone(), d.message.clone())));
    let diagnostics = Diagnostics::new(origin, text, items);
    if diagnostics.has_errors() {
        fleet = None;
    }
    Checked { fleet, diagnostics }
}

/// Reads and checks the fleet file at `path`, resolves a relative policy file against the
/// file's directory, and warns when a method that needs a policy names a file that is not on
/// disk (only the commands that plan need it; `rpf check` still passes). A fleet that names
/// no policy flies the shipped one, which is always there.
pub fn check_file(path: &Path) -> Result<Checked, FleetError> {
    let text = read_fleet_text(path)?;
    let mut checked = check_str(&text, &path.display().to_string());
    if let Some(fleet) = &mut checked.fleet
        && let rpf_planner::PolicySource::File(policy) = &mut fleet.planner.policy
    {
        let dir = path.parent().unwrap_or(Path::new(""));
        if policy.is_relative() {
            *policy = dir.join(&*policy);
        }
        if fleet.planner.method.needs_policy() && !policy.is_file() {
            let span = schema::policy_span(&text);
            checked.diagnostics.items.push(
                Diagnostic::warning(
                    span,
                    format!(
                        "method {} needs a trained policy and {} does not exist",
                        fleet.planner.method,
                        policy.display()
                    ),
                )
                .help(
                    "point `policy` at an ONNX file (`rpf train` writes one), leave `policy` out to fly \
                     the shipped one, or set method = \"apf\"",
                ),
            );
        }
    }
    Ok(checked)
}

/// The largest fleet file read: a lab's is some kilobytes; 25 000 drones are 3 MB.
pub const FLEET_MAX_BYTES: u64 = 16 * rpf_files::MIB;

/// The text of the fleet file at `path`: a regular file of at most [`FLEET_MAX_BYTES`]
/// (`rpf check /dev/zero` is refused, not read until memory runs out).
pub fn read_fleet_text(path: &Path) -> Result<String, FleetError> {
    rpf_files::read_to_string(path, FLEET_MAX_BYTES, "a fleet file").map_err(|source| {
        if source.kind() == std::io::ErrorKind::NotFound {
            FleetError::Missing { path: path.to_owned() }
        } else {
            FleetError::Io { path: path.to_owned(), source }
        }
    })
}

impl Fleet {
    /// The fleet in `text`, or every error in it.
    pub fn from_toml(text: &str, origin: &str) -> Result<Fleet, FleetError> {
        let c = check_str(text, origin);
        c.fleet.ok_or(FleetError::Invalid(c.diagnostics))
    }

    /// The fleet in the file at `path` (policy path resolved as by [`check_file`]).
    pub fn load(path: &Path) -> Result<Fleet, FleetError> {
        let c = check_file(path)?;
        c.fleet.ok_or(FleetError::Invalid(c.diagnostics))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rpf_planner::{MethodName, PolicySource, Shipped};

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(200))]

        /// Bad input never panics: any cut and insertion into a valid file yields a fleet or
        /// diagnostics whose spans lie inside the text.
        #[test]
        fn mangled_fleets_never_panic(at in 0usize..1000, cut in 0usize..40, insert in "[ -~\n]{0,12}") {
            let base = testkit::BASE;
            let at = at % base.len();
            let end = (at + cut).min(base.len());
            let text = format!("{}{insert}{}", &base[..at], &base[end..]);
            let c = check_str(&text, "m.toml");
            proptest::prop_assert_eq!(c.fleet.is_some(), !c.diagnostics.has_errors());
            for d in &c.diagnostics.items {
                proptest::prop_assert!(d.span.end <= text.len() && d.span.start <= d.span.end, "{:?}", d);
                let _ = c.diagnostics.render(d);
            }
        }
    }

    #[test]
    fn check_file_resolves_the_policy_next_to_the_fleet_and_warns_when_absent() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("lab.toml");
        let text = testkit::BASE.replace("method = \"apf\"", "method = \"rpf\"\npolicy = \"p.onnx\"");
        std::fs::write(&path, &text).unwrap();
        let c = check_file(&path).unwrap();
        let w = &c.diagnostics.items[0];
        assert_eq!((w.severity, c.diagnostics.position(w).line), (Severity::Warning, 20));
        assert!(w.message.contains("needs a trained policy"), "{w:?}");
        assert_eq!(c.fleet.unwrap().planner.policy, PolicySource::File(dir.path().join("p.onnx")));
        std::fs::write(dir.path().join("p.onnx"), b"").unwrap();
        assert!(check_file(&path).unwrap().diagnostics.items.is_empty());
        let e = Fleet::load(&dir.path().join("absent.toml")).unwrap_err();
        assert!(matches!(e, FleetError::Missing { .. }), "{e}");
        assert!(e.to_string().contains("absent.toml: no such fleet file; `rpf init` writes"), "{e}");
        let e = Fleet::from_toml(&text.replace("channel = 80", "channel = 81"), "lab.toml").unwrap_err();
        assert!(e.to_string().ends_with("lab.toml: 2 errors, 1 warning"), "{e}");
    }

    #[test]
    fn a_fleet_path_that_is_no_regular_file_or_too_large_is_refused_naming_it() {
        let e = check_file(Path::new("/dev/zero")).unwrap_err();
        assert_eq!(e.to_string(), "/dev/zero: a character device, not a regular file");
        let dir = tempfile::tempdir().unwrap();
        let big = dir.path().join("big.toml");
        std::fs::write(&big, vec![b'#'; (FLEET_MAX_BYTES + 1) as usize]).unwrap();
        let e = Fleet::load(&big).unwrap_err();
        assert!(e.to_string().ends_with("more than a fleet file may hold (16.0 MiB)"), "{e}");
        let fifo = dir.path().join("pipe.toml");
        if std::process::Command::new("mkfifo").arg(&fifo).status().is_ok_and(|s| s.success()) {
            let e = check_file(&fifo).unwrap_err();
            assert!(e.to_string().ends_with("pipe.toml: a FIFO (named pipe), not a regular file"), "{e}");
        }
    }

    #[test]
    fn a_fleet_without_a_policy_flies_the_shipped_one_of_its_method() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("lab.toml");
        for (method, shipped) in [("rpf", Shipped::Rpf), ("rpf-paper", Shipped::Rpf), ("ppo", Shipped::Ppo)] {
            std::fs::write(&path, testkit::edit("method = \"apf\"", &format!("method = \"{method}\"")))
                .unwrap();
            let c = check_file(&path).unwrap();
            assert!(c.diagnostics.items.is_empty(), "{method}: {:?}", c.diagnostics.items);
            let fleet = c.fleet.unwrap();
            assert_eq!(fleet.planner.policy, PolicySource::Shipped(shipped), "{method}");
            assert_eq!(
                fleet.planner.policy.to_string(),
                format!("the shipped policy {}", shipped.file_name())
            );
        }
        assert_eq!(Fleet::load(&path).unwrap().planner.method, MethodName::Ppo);
    }

    #[test]
    fn an_explicit_policy_is_a_file_next_to_the_fleet_and_an_absolute_one_stays() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("lab.toml");
        let abs = dir.path().join("elsewhere/abs.onnx");
        std::fs::create_dir_all(abs.parent().unwrap()).unwrap();
        std::fs::write(&abs, b"").unwrap();
        let text = testkit::edit(
            "method = \"apf\"",
            &format!("method = \"rpf\"\npolicy = {:?}", abs.display().to_string()),
        );
        std::fs::write(&path, text).unwrap();
        let c = check_file(&path).unwrap();
        assert!(c.diagnostics.items.is_empty(), "{:?}", c.diagnostics.items);
        assert_eq!(c.fleet.unwrap().planner.policy, PolicySource::File(abs));
        // A missing explicit file is found at its key's line; the shipped one never stands in.
        let text = testkit::edit("method = \"apf\"", "method = \"ppo\"\npolicy = \"models/ppo.onnx\"");
        std::fs::write(&path, &text).unwrap();
        let c = check_file(&path).unwrap();
        let w = &c.diagnostics.items[0];
        assert_eq!((w.severity, c.diagnostics.position(w).line), (Severity::Warning, 20));
        assert!(w.message.contains("models/ppo.onnx does not exist"), "{w:?}");
        let rendered = c.diagnostics.render(w);
        assert!(rendered.contains("lab.toml:20:10"), "{rendered}");
        assert_eq!(c.fleet.unwrap().planner.policy, PolicySource::File(dir.path().join("models/ppo.onnx")));
        // Pure checking resolves nothing.
        let f = check_str(&text, "lab.toml").fleet.unwrap();
        assert_eq!(f.planner.policy, PolicySource::File("models/ppo.onnx".into()));
    }

    #[test]
    fn an_empty_policy_is_an_error_at_its_key() {
        let text = testkit::edit("method = \"apf\"", "method = \"rpf\"\npolicy = \"\"");
        let (line, message) = testkit::one_error(&text);
        assert_eq!((line, message.as_str()), (20, "`policy` is empty"));
    }
}

/// A small valid fleet and helpers the unit tests share: this crate's, and rpf-station's
/// (its dev-dependency turns on the `testkit` feature).
#[cfg(any(test, feature = "testkit"))]
#[doc(hidden)]
pub mod testkit {
    /// Two drones on one radio, one on a second radio, one obstacle.
    pub const BASE: &str = r#"[mocap]
server = "192.168.1.10"

[[radio]]
dongle = 0
channel = 80

[[radio]]
dongle = 1
channel = 76

[arena]
min = [-2.0, -2.0]
max = [2.0, 2.0]
ceiling = 2.0
obstacles = [{ shape = "circle", center = [0.0, 0.0], radius = 0.3 }]

[planner]
method = "apf"

[[drone]]
name = "cf1"
uri = "radio://0/80/2M/E7E7E7E701"
start = [-1.0, -1.0]
goal = [1.0, 1.0]

[[drone]]
name = "cf2"
uri = "radio://0/80/2M/E7E7E7E702"
start = [1.0, -1.0]
goal = [-1.0, 1.0]

[[drone]]
name = "cf3"
uri = "radio://1/76/2M/E7E7E7E703"
start = [0.0, -1.5]
goal = [0.0, 1.5]
"#;

    /// `BASE` with the first occurrence of `from` replaced by `to` (which must exist).
    pub fn edit(from: &str, to: &str) -> String {
        assert!(BASE.contains(from), "the base fleet has no `{from}`");
        BASE.replacen(from, to, 1)
    }

    /// The errors of a text as (line, message), in file order.
    pub fn errors(text: &str) -> Vec<(usize, String)> {
        let c = crate::check_str(text, "t.toml");
        let d = &c.diagnostics;
        let mut v: Vec<_> = d
            .items
            .iter()
            .filter(|i| i.severity == crate::Severity::Error)
            .map(|i| (d.position(i).line, i.message.clone()))
            .collect();
        v.sort();
        assert_eq!(c.fleet.is_some(), v.is_empty(), "a fleet is built exactly when there is no error");
        v
    }

    /// The one error of a text, asserting there is exactly one.
    pub fn one_error(text: &str) -> (usize, String) {
        let e = errors(text);
        assert_eq!(e.len(), 1, "expected one error, got {e:#?}");
        e.into_iter().next().unwrap_or_default()
    }
}
