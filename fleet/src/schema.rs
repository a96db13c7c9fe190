//! The first layer of `fleet.toml`: the file as written, every value that a check may point
//! at kept with its span. Optional keys stay `None` here; [`crate::fleet`] fills the
//! defaults and builds the typed [`crate::Fleet`].
//!
//! Each top-level section and each `[[radio]]` / `[[drone]]` entry is deserialised on its
//! own, so one typo does not hide the next one: every entry that fails reports its error.

use serde::Deserialize;
use toml::Spanned;
use toml::de::{DeTable, DeValue, ValueDeserializer};

use crate::diagnostic::Diagnostic;

mod hints;

/// Optional value with its span.
type Opt<T> = Option<Spanned<T>>;

/// `[mocap]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct MocapSpec {
    pub source: Opt<PositionSource>,
    pub server: Opt<String>,
    pub local_interface: Opt<String>,
    pub transmission: Opt<Transmission>,
    pub multicast_group: Opt<String>,
    pub command_port: Opt<u16>,
    pub data_port: Opt<u16>,
    pub up_axis: Opt<UpAxis>,
    pub rate_hz: Opt<f64>,
}

/// Where each drone's position comes from (`[mocap] source`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PositionSource {
    /// Motive's NatNet stream; the station forwards each drone's pose to its estimator.
    Natnet,
    /// The drone's own estimate (Lighthouse, Loco, CrazySim), read from a log block; no
    /// Motive, no external poses.
    Onboard,
}

/// How Motive sends frames (Motive's "Transmission Type").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Transmission {
    /// To the multicast group; any number of clients listen (Motive's default).
    Multicast,
    /// To the client that sent NAT_CONNECT, kept alive by the client.
    Unicast,
}

/// The vertical axis of Motive's streamed frame (Motive's "Up Axis").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum UpAxis {
    /// Z up (set in Motive's streaming settings; what the station flies in).
    Z,
    /// Y up (Motive's default); converted to Z-up at the mocap edge.
    Y,
}

/// One `[[radio]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RadioSpec {
    pub dongle: Spanned<u8>,
    pub channel: Spanned<u8>,
    pub datarate: Opt<String>,
    pub pose_broadcast: Opt<bool>,
    pub pose_orientation: Opt<bool>,
    pub pose_rate_hz: Opt<f64>,
    pub budget: Opt<f64>,
}

/// `[arena]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ArenaSpec {
    pub min: Spanned<[f64; 2]>,
    pub max: Spanned<[f64; 2]>,
    pub ceiling: Spanned<f64>,
    pub flight_altitude: Opt<f64>,
    pub border_is_obstacle: Opt<bool>,
    #[serde(default)]
    pub obstacles: Vec<Spanned<ObstacleSpec>>,
}

/// An obstacle, in the shapes and keys of the scenario files (`sim/src/kinematic/scenario`):
/// `shape = "circle"` with `center` and `radius`, or `shape = "rect"` with `center`, `size`
/// and `yaw_deg`. A flat struct rather than a tagged enum so every key keeps its span; the
/// build layer checks which keys each shape takes.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ObstacleSpec {
    pub shape: Spanned<String>,
    pub center: Spanned<[f64; 2]>,
    pub radius: Opt<f64>,
    pub size: Opt<[f64; 2]>,
    pub yaw_deg: Opt<f64>,
}

/// `[planner]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PlannerSpec {
    pub method: Opt<String>,
    pub policy: Opt<String>,
    pub rate_hz: Opt<f64>,
    pub lookahead_s: Opt<f64>,
    pub speed: Opt<f64>,
    pub safety_radius: Opt<f64>,
    pub detection_range: Opt<f64>,
    pub influence_range: Opt<f64>,
    pub wall_threshold: Opt<f64>,
    pub goal_range: Opt<f64>,
    pub eta: Opt<f64>,
    pub lambda: Opt<f64>,
    pub gains: Opt<String>,
    pub correlation_s: Opt<f64>,
    pub seed: Opt<u64>,
    pub legs: Opt<String>,
}

/// `[safety]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SafetySpec {
    pub pose_stale_s: Opt<f64>,
    pub pose_lost_s: Opt<f64>,
    pub link_lost_s: Opt<f64>,
    pub battery_warn_v: Opt<f64>,
    pub battery_critical_v: Opt<f64>,
    pub geofence_margin: Opt<f64>,
    pub min_separation: Opt<f64>,
    pub tracking_margin: Opt<f64>,
    pub battery_takeoff_v: Opt<f64>,
    pub estimate_tolerance: Opt<f64>,
    pub kalman_variance_m2: Opt<f64>,
    pub connect_timeout_s: Opt<f64>,
    pub takeoff_timeout_s: Opt<f64>,
    pub land_timeout_s: Opt<f64>,
    pub stall_after_s: Opt<f64>,
}

/// `[live]`: what the live view accepts besides its built-in allow-list (docs/live.md,
/// "Who may connect").
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct LiveSpec {
    pub allowed_origins: Opt<Vec<Spanned<String>>>,
    pub allowed_hosts: Opt<Vec<Spanned<String>>>,
}

/// `[defaults]`: the per-drone settings every `[[drone]]` inherits unless it sets its own.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct DefaultsSpec {
    pub takeoff_height: Opt<f64>,
    pub start_tolerance: Opt<f64>,
    pub log_rate_hz: Opt<f64>,
    pub status_rate_hz: Opt<f64>,
    pub hold_s: Opt<f64>,
    pub repeat: Opt<i64>,
}

/// A Motive rigid body, by the name in Motive's Assets pane or by its streaming id.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum RigidBody {
    /// The asset name (Motive streams it in the model description).
    Name(String),
    /// The streaming id.
    Id(i32),
}

impl std::fmt::Display for RigidBody {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RigidBody::Name(n) => write!(f, "\"{n}\""),
            RigidBody::Id(i) => write!(f, "id {i}"),
        }
    }
}

impl<'de> Deserialize<'de> for RigidBody {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = RigidBody;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a rigid body name (a string) or a streaming id (an integer)")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<RigidBody, E> {
                Ok(RigidBody::Name(v.to_owned()))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<RigidBody, E> {
                i32::try_from(v)
                    .map(RigidBody::Id)
                    .map_err(|_| E::custom(format!("rigid body id {v} is out of range")))
            }
        }
        d.deserialize_any(V)
    }
}

/// One `[[drone]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct DroneSpec {
    pub name: Spanned<String>,
    pub uri: Spanned<String>,
    pub rigid_body: Opt<RigidBody>,
    pub start: Spanned<[f64; 2]>,
    pub goal: Opt<[f64; 2]>,
    pub goals: Opt<Vec<Spanned<[f64; 2]>>>,
    pub hold_s: Opt<f64>,
    pub repeat: Opt<i64>,
    pub enabled: Opt<bool>,
    pub takeoff_height: Opt<f64>,
    pub start_tolerance: Opt<f64>,
    pub log_rate_hz: Opt<f64>,
    pub status_rate_hz: Opt<f64>,
}

/// The whole file, each part deserialised separately.
#[derive(Debug, Default)]
pub(crate) struct RawFleet {
    pub mocap: Option<Spanned<MocapSpec>>,
    pub radios: Vec<Spanned<RadioSpec>>,
    pub arena: Option<Spanned<ArenaSpec>>,
    pub planner: Option<Spanned<PlannerSpec>>,
    pub safety: Option<Spanned<SafetySpec>>,
    pub defaults: Option<Spanned<DefaultsSpec>>,
    pub live: Option<Spanned<LiveSpec>>,
    pub drones: Vec<Spanned<DroneSpec>>,
    /// Where each missing section would go: the end of the file.
    pub end: usize,
    /// The sections with an entry that did not deserialise (already reported): the checks
    /// that need them are skipped rather than reporting them missing.
    pub failed: Vec<&'static str>,
}

impl RawFleet {
    pub fn failed(&self, section: &str) -> bool {
        self.failed.contains(&section)
    }
}

/// The top-level sections, for "unknown section" messages.
const SECTIONS: [&str; 8] = ["mocap", "radio", "arena", "planner", "safety", "defaults", "live", "drone"];

/// Parses `text`, pushing one diagnostic per syntax error or per failing section or entry.
/// Returns `None` on a syntax error; otherwise the parts that deserialised, with the others
/// listed in [`RawFleet::failed`].
pub(crate) fn parse(text: &str, out: &mut Vec<Diagnostic>) -> Option<RawFleet> {
    let (root, errors) = DeTable::parse_recoverable(text);
    if !errors.is_empty() {
        // The recovering parser often reports a mistake twice (`a = = 1`: the extra `=`, then
        // the stray value); the first report of each line is the useful one.
        let mut last_line = 0;
        let lines = crate::diagnostic::LineIndex::new(text);
        let mut found: Vec<Diagnostic> = errors
            .iter()
            .map(|e| from_toml_error(e, text.len()).help("fix the TOML syntax here (https://toml.io)"))
            .collect();
        hints::single_brackets_for_lists(text, &mut found, out);
        for d in found {
            let line = lines.line_col(text, d.span.start).line;
            if line != last_line {
                out.push(d);
                last_line = line;
            }
        }
        return None;
    }
    let mut raw = RawFleet { end: text.len(), ..RawFleet::default() };
    for (key, value) in root.into_inner() {
        let span = key.span();
        let before = out.len();
        let section = match key.get_ref().as_ref() {
            "mocap" => {
                raw.mocap = one(value, out);
                "mocap"
            }
            "arena" => {
                raw.arena = one(value, out);
                "arena"
            }
            "planner" => {
                raw.planner = one(value, out);
                "planner"
            }
            "safety" => {
                raw.safety = one(value, out);
                "safety"
            }
            "defaults" => {
                raw.defaults = one(value, out);
                "defaults"
            }
            "live" => {
                raw.live = one(value, out);
                "live"
            }
            "radio" => {
                raw.radios = many("radio", value, out);
                "radio"
            }
            "drone" => {
                raw.drones = many("drone", value, out);
                "drone"
            }
            other => {
                out.push(unknown_section(other, span));
                continue;
            }
        };
        if out.len() > before {
            raw.failed.push(section);
        }
    }
    Some(raw)
}

fn one<T: for<'de> Deserialize<'de>>(
    value: Spanned<DeValue<'_>>,
    out: &mut Vec<Diagnostic>,
) -> Option<Spanned<T>> {
    let start = value.span().start;
    Spanned::<T>::deserialize(ValueDeserializer::from(value))
        .map_err(|e| out.push(from_toml_error(&e, start)))
        .ok()
}

fn many<T: for<'de> Deserialize<'de>>(
    name: &str,
    value: Spanned<DeValue<'_>>,
    out: &mut Vec<Diagnostic>,
) -> Vec<Spanned<T>> {
    let span = value.span();
    match value.into_inner() {
        DeValue::Array(items) => items.into_iter().filter_map(|item| one(item, out)).collect(),
        _ => {
            out.push(
                Diagnostic::error(span, format!("`{name}` must be a list of tables"))
                    .help(format!("write each entry under its own [[{name}]] header (two brackets)")),
            );
            Vec::new()
        }
    }
}

fn unknown_section(name: &str, span: std::ops::Range<usize>) -> Diagnostic {
    let d = Diagnostic::error(span, format!("unknown section `{name}`"));
    match SECTIONS.iter().find(|s| edit_distance(s, name) <= 2) {
        Some(s) => d.help(format!("did you mean `{s}`? (sections: {})", SECTIONS.join(", "))),
        None => d.help(format!("the sections are {}; see docs/fleet.md", SECTIONS.join(", "))),
    }
}

/// A toml error as a diagnostic; errors without a span point at `fallback`.
fn from_toml_error(e: &toml::de::Error, fallback: usize) -> Diagnostic {
    let span = e.span().unwrap_or(fallback..fallback);
    let message = e.message().trim_end().to_owned();
    if let Some(near) = hints::did_you_mean(&message) {
        return Diagnostic::error(span, message).help(near);
    }
    let help = if message.starts_with("unknown field") {
        "remove the key or correct its spelling; docs/fleet.md lists every key"
    } else if message.starts_with("missing field") {
        "add the key; docs/fleet.md says what it means"
    } else if message.starts_with("unknown variant") {
        "use one of the values listed"
    } else if message.starts_with("invalid type") {
        "write the value in the type named (numbers without quotes, strings in quotes)"
    } else {
        "see docs/fleet.md for the format"
    };
    Diagnostic::error(span, message).help(help)
}

/// Levenshtein distance, for "did you mean".
pub(crate) fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != *cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

/// Where a finding about the policy file points: its `policy` key, else `method`, else the
/// `[planner]` table, else the file's start.
pub(crate) fn policy_span(text: &str) -> std::ops::Range<usize> {
    let mut sink = Vec::new();
    parse(text, &mut sink).and_then(|raw| raw.planner).map_or(0..0, |p| {
        let spec = p.get_ref();
        spec.policy.as_ref().or(spec.method.as_ref()).map_or(p.span(), Spanned::span)
    })
}

#[cfg(test)]
mod tests {
    use crate::testkit::{BASE, edit, errors, one_error};

    #[test]
    fn the_base_fleet_is_valid() {
        assert!(errors(BASE).is_empty());
    }

    #[test]
    fn unknown_keys_in_several_entries_are_all_reported() {
        let text = edit("name = \"cf1\"", "name = \"cf1\"\nspeeed = 1.0").replacen(
            "name = \"cf3\"",
            "name = \"cf3\"\ncolour = \"red\"",
            1,
        );
        let e = errors(&text);
        assert_eq!(e.len(), 2, "{e:#?}");
        assert_eq!(e[0].0, 23);
        assert!(e[0].1.contains("unknown field `speeed`"), "{e:#?}");
        assert_eq!(e[1].0, 36);
        assert!(e[1].1.contains("unknown field `colour`"), "{e:#?}");
    }

    #[test]
    fn a_broken_section_does_not_hide_the_cross_checks() {
        let text = edit("method = \"apf\"", "method = \"apf\"\nsped = 1.0").replacen(
            "name = \"cf2\"",
            "name = \"cf1\"",
            1,
        );
        let e = errors(&text);
        assert_eq!(e.len(), 2, "{e:#?}");
        assert!(e[0].0 == 20 && e[0].1.contains("unknown field `sped`"), "{e:#?}");
        assert!(e[1].0 == 29 && e[1].1 == "drone name \"cf1\" is used twice", "{e:#?}");
        // A radio that failed is not reported again as missing by its drones.
        let e = errors(&edit("channel = 76", "channel = 76\nchanel = 91"));
        assert_eq!(e.len(), 1, "{e:#?}");
    }

    #[test]
    fn syntax_errors_name_their_line() {
        let (line, msg) = one_error(&edit("channel = 76", "channel = = 90"));
        assert_eq!(line, 10, "{msg}");
    }

    #[test]
    fn unknown_sections_suggest_the_near_one() {
        let text = format!("{BASE}\n[saftey]\npose_stale_s = 0.1\n");
        let c = crate::check_str(&text, "t.toml");
        let d = &c.diagnostics.items[0];
        assert_eq!(d.message, "unknown section `saftey`");
        assert!(d.help.as_deref().unwrap_or("").contains("did you mean `safety`?"));
        assert_eq!(c.diagnostics.position(d).line, 39);
    }

    #[test]
    fn a_single_table_where_a_list_belongs_is_explained() {
        let second = BASE.match_indices("[[drone]]").nth(1).map(|(i, _)| i).unwrap_or(BASE.len());
        let text = BASE[..second].replace("[[drone]]", "[drone]");
        let e = errors(&text);
        assert!(e.iter().any(|(l, m)| *l == 21 && m == "`drone` must be a list of tables"), "{e:#?}");
        let e = errors(&BASE.replace("[[drone]]", "[[drones]]"));
        assert!(e.iter().any(|(l, m)| *l == 21 && m.contains("unknown section `drones`")), "{e:#?}");
    }

    #[test]
    fn a_typo_of_a_key_or_value_suggests_the_near_one() {
        let c = crate::check_str(&edit("name = \"cf2\"", "name = \"cf2\"\ntakeof_height = 0.5"), "t.toml");
        let d = &c.diagnostics.items[0];
        assert!(d.message.starts_with("unknown field `takeof_height`"), "{d:?}");
        assert_eq!(d.help.as_deref(), Some("did you mean `takeoff_height`? (docs/fleet.md lists every key)"));
        assert_eq!(c.diagnostics.position(d).line, 29);
        let c = crate::check_str(&edit("server = ", "transmission = \"unicst\"\nserver = "), "t.toml");
        assert_eq!(c.diagnostics.items[0].help.as_deref(), Some("did you mean `unicast`?"));
        // A word near no key keeps the general help.
        let c = crate::check_str(&edit("name = \"cf2\"", "name = \"cf2\"\ncolour = 1"), "t.toml");
        assert!(c.diagnostics.items[0].help.as_deref().unwrap_or("").starts_with("remove the key"));
    }

    #[test]
    fn single_brackets_for_several_drones_are_one_error_naming_the_fix() {
        let text = BASE.replace("[[drone]]", "[drone]");
        let e = errors(&text);
        assert_eq!(e.len(), 1, "{e:#?}");
        assert_eq!(
            e[0],
            (21, "`[drone]` is written 3 times: several drones each need a `[[drone]]` header".into())
        );
        let c = crate::check_str(&text, "t.toml");
        let help = c.diagnostics.items[0].help.clone().unwrap_or_default();
        assert!(help.contains("`[[drone]]` (two brackets) on lines 21, 27, 33"), "{help}");
        // One written wrong among correct ones; radios too; another syntax error still shows.
        let second = BASE.match_indices("[[drone]]").nth(1).map_or(0, |(i, _)| i);
        let mixed = format!("{}[drone]{}", &BASE[..second], &BASE[second + 9..]);
        let e = errors(&mixed);
        assert_eq!(e, [(27, "`[drone]` is written where the other drones have `[[drone]]`".to_owned())]);
        let radios = BASE.replace("[[radio]]", "[radio]").replace("ceiling = 2.0", "ceiling = = 2.0");
        let e = errors(&radios);
        assert_eq!(e.len(), 2, "{e:#?}");
        assert!(e[0].0 == 4 && e[0].1.starts_with("`[radio]` is written 2 times"), "{e:#?}");
        assert_eq!(e[1].0, 15);
    }

    #[test]
    fn wrong_types_and_missing_keys_point_at_the_entry() {
        let (line, msg) = one_error(&edit("channel = 76", "channel = \"ninety\""));
        assert_eq!(line, 10);
        assert!(msg.contains("invalid type"), "{msg}");
        let (line, msg) = one_error(&edit("goal = [1.0, 1.0]\n", ""));
        assert!(msg.contains("needs a `goal` (or a list of `goals`)"), "{msg}");
        assert!((21..=25).contains(&line), "line {line}");
        let (line, msg) = one_error(&edit("radius = 0.3", "radius = 0.3, height = 2.0"));
        assert_eq!(line, 16);
        assert!(msg.contains("height"), "{msg}");
    }

    #[test]
    fn rigid_bodies_are_names_or_ids() {
        let c = crate::check_str(&edit("name = \"cf2\"", "name = \"cf2\"\nrigid_body = 7"), "t.toml");
        assert_eq!(c.fleet.unwrap().drones[1].rigid_body, crate::RigidBody::Id(7));
        let (_, msg) = one_error(&edit("name = \"cf2\"", "name = \"cf2\"\nrigid_body = 1.5"));
        assert!(msg.contains("rigid body name"), "{msg}");
    }

    /// The keys a section accepts, read back from serde's "unknown field" message.
    fn keys<T: for<'de> serde::Deserialize<'de> + std::fmt::Debug>() -> Vec<String> {
        let e = toml::from_str::<T>("zzz_unknown = 1").unwrap_err();
        let msg = e.message().to_owned();
        let expected = msg.split_once("expected").map_or("", |(_, rest)| rest);
        expected.split('`').skip(1).step_by(2).map(str::to_owned).collect()
    }

    #[test]
    fn docs_fleet_md_documents_every_key() {
        let docs = include_str!("../../docs/fleet.md");
        let rows: Vec<&str> = docs.lines().filter(|l| l.starts_with("| `")).collect();
        let sections = [
            ("mocap", keys::<super::MocapSpec>()),
            ("radio", keys::<super::RadioSpec>()),
            ("arena", keys::<super::ArenaSpec>()),
            ("obstacle", keys::<super::ObstacleSpec>()),
            ("planner", keys::<super::PlannerSpec>()),
            ("safety", keys::<super::SafetySpec>()),
            ("defaults", keys::<super::DefaultsSpec>()),
            ("drone", keys::<super::DroneSpec>()),
        ];
        let live = keys::<super::LiveSpec>();
        assert_eq!(live.len(), 2, "live: read {live:?}");
        for (section, keys) in sections.into_iter().chain([("live", live)]) {
            assert!(keys.len() >= 2, "{section}: read {keys:?}");
            for key in keys {
                let quoted = format!("`{key}`");
                let documented =
                    rows.iter().any(|r| r.split('|').nth(1).is_some_and(|c| c.contains(&quoted)));
                assert!(documented, "docs/fleet.md has no row for [{section}] {key}");
            }
        }
    }

    #[test]
    fn edit_distance_counts_edits() {
        assert_eq!(super::edit_distance("safety", "saftey"), 2);
        assert_eq!(super::edit_distance("drone", "drones"), 1);
        assert_eq!(super::edit_distance("", "abc"), 3);
    }
}
