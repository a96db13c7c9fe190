//! What to change, for the mistakes people make in a fleet file: a near-miss key or value
//! ("did you mean"), and `[drone]` written where each drone needs its own `[[drone]]`.

use std::ops::Range;

use crate::diagnostic::Diagnostic;

/// The candidate nearest to `word`, when it is near enough to be a typo of it: at most two
/// edits, and fewer edits than a third of the longer word plus one (so `uri` is not offered
/// for `eta`). Ties go to the first candidate, in the order the message listed them.
pub(crate) fn nearest<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let mut best: Option<(usize, &str)> = None;
    for c in candidates {
        let d = super::edit_distance(&word.to_lowercase(), &c.to_lowercase());
        let longer = word.chars().count().max(c.chars().count());
        if d <= 2 && d <= longer / 3 + 1 && d < longer && best.is_none_or(|(b, _)| d < b) {
            best = Some((d, c));
        }
    }
    best.map(|(_, c)| c)
}

/// The help for serde's "unknown field `x`, expected one of `a`, `b`" (and "unknown variant"):
/// the nearest expected name first, then the whole list, so a typo reads as its fix.
pub(crate) fn did_you_mean(message: &str) -> Option<String> {
    let (kind, rest) = ["unknown field", "unknown variant"]
        .into_iter()
        .find_map(|k| message.strip_prefix(k).map(|rest| (k, rest)))?;
    let mut quoted = rest.split('`').skip(1).step_by(2);
    let word = quoted.next()?;
    let (_, expected) = rest.split_once("expected")?;
    let candidates: Vec<&str> = expected.split('`').skip(1).step_by(2).collect();
    let near = nearest(word, candidates.iter().copied())?;
    Some(match kind {
        "unknown field" => format!("did you mean `{near}`? (docs/fleet.md lists every key)"),
        _ => format!("did you mean `{near}`?"),
    })
}

/// The sections that are lists of tables, each entry under a `[[name]]` header.
const LISTS: [(&str, &str); 2] = [("drone", "drones"), ("radio", "radios")];

/// One header line of the file: its name, whether it has two brackets, and the byte range
/// from the header to the next header (its table's body).
struct Header<'t> {
    name: &'t str,
    double: bool,
    span: Range<usize>,
    body: Range<usize>,
}

fn headers(text: &str) -> Vec<Header<'_>> {
    let mut out: Vec<Header<'_>> = Vec::new();
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        let start = offset;
        offset += line.len();
        let code = line.split('#').next().unwrap_or("").trim();
        let lead = line.len() - line.trim_start().len();
        let (double, inner) = match code.strip_prefix("[[").and_then(|c| c.strip_suffix("]]")) {
            Some(inner) => (true, inner),
            None => match code.strip_prefix('[').and_then(|c| c.strip_suffix(']')) {
                Some(inner) => (false, inner),
                None => continue,
            },
        };
        if let Some(last) = out.last_mut() {
            last.body.end = start;
        }
        let name = inner.trim();
        let at = start + lead + code.find(name).unwrap_or(0);
        out.push(Header { name, double, span: at..at + name.len(), body: start..text.len() });
    }
    out
}

/// When `[drone]` (or `[radio]`) is written for more than one entry, TOML sees one table
/// defined again and again and reports every key of every later entry as a duplicate. This
/// replaces those reports, in `errors`, with one error naming the fix, pushed to `out`.
pub(crate) fn single_brackets_for_lists(text: &str, errors: &mut Vec<Diagnostic>, out: &mut Vec<Diagnostic>) {
    let headers = headers(text);
    let lines = crate::diagnostic::LineIndex::new(text);
    for (name, plural) in LISTS {
        let singles: Vec<&Header<'_>> = headers.iter().filter(|h| h.name == name && !h.double).collect();
        let doubles = headers.iter().any(|h| h.name == name && h.double);
        if singles.is_empty() || (singles.len() == 1 && !doubles) {
            continue;
        }
        let before = errors.len();
        // Every key of a later `[drone]`, and every later `[[drone]]` header, is "again".
        let again = |at: usize| {
            singles.iter().any(|h| h.body.contains(&at))
                || headers.iter().any(|h| h.name == name && h.span.contains(&at))
        };
        errors.retain(|e| !(e.message.starts_with("duplicate key") && again(e.span.start)));
        if errors.len() == before {
            continue;
        }
        let at: Vec<String> =
            singles.iter().map(|h| lines.line_col(text, h.span.start).line.to_string()).collect();
        let message = if doubles {
            format!("`[{name}]` is written where the other {plural} have `[[{name}]]`")
        } else {
            format!(
                "`[{name}]` is written {} times: several {plural} each need a `[[{name}]]` header",
                singles.len()
            )
        };
        let line_word = if at.len() == 1 { "line" } else { "lines" };
        out.push(Diagnostic::error(singles[0].span.clone(), message).help(format!(
            "write `[[{name}]]` (two brackets) on {line_word} {}: one `[[{name}]]` table per entry",
            at.join(", ")
        )));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn near_misses_are_offered_and_far_words_are_not() {
        let keys = ["name", "uri", "start", "goal", "goals", "takeoff_height", "speed"];
        assert_eq!(nearest("speeed", keys), Some("speed"));
        assert_eq!(nearest("Name", keys), Some("name"));
        assert_eq!(nearest("takeof_height", keys), Some("takeoff_height"));
        assert_eq!(nearest("url", keys), Some("uri"));
        assert_eq!(nearest("colour", keys), None);
        assert_eq!(nearest("x", keys), None);
        assert_eq!(nearest("eta", ["uri"]), None);
    }

    #[test]
    fn serde_messages_become_a_suggestion() {
        let m = "unknown field `speeed`, expected one of `method`, `speed`, `seed`";
        assert_eq!(did_you_mean(m).as_deref(), Some("did you mean `speed`? (docs/fleet.md lists every key)"));
        let m = "unknown variant `multicst`, expected `multicast` or `unicast`";
        assert_eq!(did_you_mean(m).as_deref(), Some("did you mean `multicast`?"));
        assert_eq!(did_you_mean("unknown field `zzz`, expected `a` or `b`"), None);
        assert_eq!(did_you_mean("invalid type: string"), None);
    }

    #[test]
    fn headers_are_found_with_their_bodies() {
        let text = "[a]\nx = 1\n  [[drone]] # one\nname = 2\n";
        let h = headers(text);
        assert_eq!(h.len(), 2);
        assert_eq!((h[0].name, h[0].double, h[0].body.clone()), ("a", false, 0..10));
        assert_eq!((h[1].name, h[1].double), ("drone", true));
        assert_eq!(&text[h[1].span.clone()], "drone");
        assert_eq!(h[1].body.end, text.len());
    }
}
