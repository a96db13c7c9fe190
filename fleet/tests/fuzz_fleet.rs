//! Fuzzing as a standing practice (docs/fuzzing.md): property-based generators over the
//! entry point of `rpf check` ([`rpf_fleet::check_str`], then rendering every diagnostic
//! and, for an accepted fleet, the radio budgets its summary prints), which the cargo-fuzz
//! target in `fleet/fuzz/` drives too.
//!
//! Seeds are the shipped `fleet.toml` and the broken-fleet corpus `tests/fleet-broken/`,
//! mutated at the level of TOML values (a number replaced by NaN, ±∞, 1e300, an integer
//! beyond i64, …), of lines (dropped, repeated, spliced in from another seed, whole
//! `[[drone]]` tables repeated) and of bytes. Nothing may panic; every span lies on the
//! text's character boundaries; a fleet comes out exactly when there is no error, and an
//! accepted fleet holds no NaN or infinity anywhere. Cases: a few dozen by default;
//! `PROPTEST_CASES=N` sets them (CI's release step, `.ci/run`).

use std::path::{Path, PathBuf};

use proptest::prelude::*;
use proptest::sample::Index;
use rpf_fleet::{budget, check_str};
use rpf_testkit::proptest_config as config;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// `fleet.toml` first, then the broken corpus in name order.
fn seeds() -> Vec<String> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(root().join("tests/fleet-broken"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    paths.sort();
    paths.insert(0, root().join("fleet.toml"));
    paths.iter().map(|p| std::fs::read_to_string(p).unwrap()).collect()
}

/// The entry point: what `rpf check` does with a file's text, with its invariants.
fn check(text: &str) -> Result<(), TestCaseError> {
    let c = check_str(text, "fuzz.toml");
    let d = &c.diagnostics;
    prop_assert_eq!(c.fleet.is_some(), !d.has_errors());
    for item in &d.items {
        let s = &item.span;
        prop_assert!(s.start <= s.end && s.end <= text.len(), "{:?} in {} bytes", item, text.len());
        prop_assert!(text.is_char_boundary(s.start) && text.is_char_boundary(s.end), "{:?}", item);
        let _ = (d.render(item), d.position(item));
    }
    if let Some(fleet) = &c.fleet {
        let all = format!("{fleet:?}");
        prop_assert!(!non_finite(&all), "an accepted fleet holds a non-finite number: {all}");
        for i in 0..fleet.radios.len() {
            let l = budget::load(fleet, i);
            prop_assert!(l.total().is_finite() && l.budget.is_finite(), "{:?}", l);
            let _ = budget::drones_that_fit(fleet, i);
        }
        for drone in fleet.enabled() {
            let _ = (drone.uri.to_string(), drone.rigid_body.to_string());
        }
    }
    Ok(())
}

/// Whether `debug` (a value's `{:?}`) shows a NaN or an infinity: `NaN` or `inf` as a word of
/// its own (not in `influence_range`, not inside a quoted name).
fn non_finite(debug: &str) -> bool {
    let word = |c: char| c.is_alphanumeric() || c == '_' || c == '"';
    ["NaN", "inf"].iter().any(|bad| {
        debug
            .match_indices(bad)
            .any(|(i, _)| !debug[..i].ends_with(word) && !debug[i + bad.len()..].starts_with(word))
    })
}

/// Numbers a fleet file should never hold, as TOML spells them.
const VALUES: [&str; 20] = [
    "nan",
    "+inf",
    "-inf",
    "1e300",
    "-1e300",
    "1e25",
    "-1e25",
    "1e-300",
    "0",
    "-0.0",
    "-1",
    "9223372036854775807",
    "-9223372036854775808",
    "18446744073709551616",
    "0x7fffffff",
    "1_000_000",
    "4294967296",
    "65536",
    "256",
    "\"\"",
];

/// Byte ranges of the numbers in `text` (values after `=`, in arrays and inline tables).
fn numbers(text: &str) -> Vec<std::ops::Range<usize>> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts = (b[i].is_ascii_digit()
            || (b[i] == b'-' && b.get(i + 1).is_some_and(u8::is_ascii_digit)))
            && i > 0
            && matches!(b[i - 1], b' ' | b'=' | b'[' | b',');
        if starts {
            let start = i;
            i += 1;
            while i < b.len() && (b[i].is_ascii_alphanumeric() || matches!(b[i], b'.' | b'_' | b'+' | b'-')) {
                i += 1;
            }
            out.push(start..i);
        } else {
            i += 1;
        }
    }
    out
}

/// One edit of a fleet file.
#[derive(Debug, Clone)]
enum Edit {
    /// A number replaced by one of [`VALUES`].
    Value(Index, usize),
    /// A number replaced by any float, in Rust's spelling (TOML reads most of them).
    Float(Index, f64),
    DropLine(Index),
    RepeatLine(Index, Index),
    /// A line of another seed inserted.
    SpliceLine(Index, Index),
    /// The last `[[drone]]` table repeated this many times.
    Drones(u8),
    /// A byte changed (the text is then read as UTF-8, lossily).
    Byte(Index, u8),
    Truncate(Index),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        8 => (any::<Index>(), 0..VALUES.len()).prop_map(|(i, v)| Edit::Value(i, v)),
        2 => (any::<Index>(), any::<f64>()).prop_map(|(i, v)| Edit::Float(i, v)),
        1 => any::<Index>().prop_map(Edit::DropLine),
        1 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Edit::RepeatLine(a, b)),
        2 => (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Edit::SpliceLine(a, b)),
        1 => (1u8..40).prop_map(Edit::Drones),
        1 => (any::<Index>(), any::<u8>()).prop_map(|(i, b)| Edit::Byte(i, b)),
        1 => any::<Index>().prop_map(Edit::Truncate),
    ]
}

fn apply(text: &str, other: &str, edits: &[Edit]) -> String {
    let mut text = text.to_owned();
    for e in edits {
        match e {
            Edit::Value(i, _) | Edit::Float(i, _) if !numbers(&text).is_empty() => {
                let ns = numbers(&text);
                let r = ns[i.index(ns.len())].clone();
                let value = if let Edit::Float(_, f) = e {
                    format!("{f:?}")
                } else if let Edit::Value(_, v) = e {
                    VALUES[*v].to_owned()
                } else {
                    String::new()
                };
                text.replace_range(r, &value);
            }
            Edit::DropLine(i) | Edit::RepeatLine(i, _) | Edit::SpliceLine(i, _) => {
                let mut lines: Vec<&str> = text.lines().collect();
                if lines.is_empty() {
                    continue;
                }
                let at = i.index(lines.len());
                let theirs: Vec<&str> = other.lines().collect();
                match e {
                    Edit::DropLine(_) => {
                        lines.remove(at);
                    }
                    Edit::RepeatLine(_, j) => lines.insert(j.index(lines.len() + 1), lines[at]),
                    Edit::SpliceLine(_, j) if !theirs.is_empty() => {
                        lines.insert(at, theirs[j.index(theirs.len())])
                    }
                    _ => {}
                }
                text = lines.join("\n") + "\n";
            }
            Edit::Drones(n) => {
                if let Some(at) = text.rfind("[[drone]]") {
                    let table = text[at..].to_owned();
                    for _ in 0..*n {
                        text.push('\n');
                        text.push_str(&table);
                    }
                }
            }
            Edit::Byte(i, b) if !text.is_empty() => {
                let mut bytes = text.into_bytes();
                let at = i.index(bytes.len());
                bytes[at] = *b;
                text = String::from_utf8_lossy(&bytes).into_owned();
            }
            Edit::Truncate(i) => {
                let mut at = i.index(text.len() + 1);
                while !text.is_char_boundary(at) {
                    at -= 1;
                }
                text.truncate(at);
            }
            _ => {}
        }
    }
    text
}

proptest! {
    #![proptest_config(config(64))]

    /// Any seed with a few value, line and byte edits: `rpf check` answers, never panics.
    #[test]
    fn mutated_fleets_never_panic(seed in any::<Index>(), other in any::<Index>(), edits in proptest::collection::vec(edit(), 1..6)) {
        let seeds = seeds();
        let text = apply(&seeds[seed.index(seeds.len())], &seeds[other.index(seeds.len())], &edits);
        check(&text)?;
    }

    /// The valid fleet with one number replaced: a value out of range must be an error, or
    /// else the fleet it gives holds only finite numbers.
    #[test]
    fn one_bad_number_in_the_valid_fleet(at in any::<Index>(), value in 0..VALUES.len()) {
        let text = apply(&seeds()[0], "", &[Edit::Value(at, value)]);
        check(&text)?;
    }
}

/// The seeds: the valid fleet is accepted and every broken one is refused, so the mutations
/// start on both sides of the line.
#[test]
fn the_seeds_check_as_their_headers_say() {
    let seeds = seeds();
    assert!(seeds.len() > 50);
    assert!(check_str(&seeds[0], "fleet.toml").fleet.is_some());
    for s in &seeds[1..] {
        assert!(check_str(s, "broken.toml").fleet.is_none(), "{s}");
    }
    assert!(numbers(&seeds[0]).len() > 50);
    assert!(non_finite("Arena { ceiling: inf }") && non_finite("[NaN, 1.0]") && non_finite("-inf"));
    assert!(!non_finite("influence_range: 10.0, name: \"inf\""));
}
