//! What is wrong with a fleet file, where, and what to change: a byte span into the text,
//! turned into `file:line:column` and a rustc-style excerpt only when printed.

use std::fmt;
use std::ops::Range;
use std::sync::OnceLock;

/// How bad a finding is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Severity {
    /// The fleet can still fly; the user should know (e.g. the policy file is absent, which
    /// only matters for the commands that load it).
    Warning,
    /// Nothing takes off until it is fixed.
    Error,
}

/// One finding about a fleet file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Diagnostic {
    /// Error or warning.
    pub severity: Severity,
    /// Byte range in the file's text that the finding is about (may be empty: a missing key
    /// points where it should go).
    pub span: Range<usize>,
    /// What is wrong.
    pub message: String,
    /// What to change, when the message does not already say it.
    pub help: Option<String>,
}

impl Diagnostic {
    /// An error at `span`.
    pub fn error(span: Range<usize>, message: impl Into<String>) -> Self {
        Diagnostic { severity: Severity::Error, span, message: message.into(), help: None }
    }

    /// A warning at `span`.
    pub fn warning(span: Range<usize>, message: impl Into<String>) -> Self {
        Diagnostic { severity: Severity::Warning, span, message: message.into(), help: None }
    }

    /// The same finding with what to change.
    pub fn help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }
}

/// Every finding about one file, with the text they point into.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Diagnostics {
    /// The file's name as the user gave it.
    pub origin: String,
    /// The file's text.
    pub text: String,
    /// The findings, in file order.
    pub items: Vec<Diagnostic>,
    /// Where each line of `text` starts, built on the first lookup, so that placing every
    /// finding costs a binary search rather than a scan of the text.
    lines: OnceLock<LineIndex>,
}

/// The byte offset at which each line of a text starts: built in one pass, then any
/// offset's line and column in O(log lines + the column).
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct LineIndex {
    /// Offsets of the lines' first bytes; the first is 0.
    starts: Vec<usize>,
    /// The length of the text indexed.
    len: usize,
}

impl LineIndex {
    /// The index of `text`.
    pub(crate) fn new(text: &str) -> Self {
        let starts = std::iter::once(0).chain(text.match_indices('\n').map(|(i, _)| i + 1)).collect();
        LineIndex { starts, len: text.len() }
    }

    /// The line and column of byte `offset` in `text` (the text this index was built from),
    /// as [`line_col`].
    pub(crate) fn line_col(&self, text: &str, offset: usize) -> LineCol {
        let mut offset = offset.min(text.len());
        while !text.is_char_boundary(offset) {
            offset -= 1;
        }
        // The last line starting at or before `offset`.
        let line = self.starts.partition_point(|&s| s <= offset).max(1);
        let start = self.starts[line - 1];
        LineCol { line, column: text.get(start..offset).map_or(0, |s| s.chars().count()) + 1 }
    }

    /// Line `line` (from 1) of `text`, without its line ending, as `str::lines` gives it.
    pub(crate) fn line<'t>(&self, text: &'t str, line: usize) -> &'t str {
        let Some(&start) = self.starts.get(line.wrapping_sub(1)) else { return "" };
        let end = self.starts.get(line).map_or(text.len(), |next| next - 1);
        let s = text.get(start..end).unwrap_or("");
        s.strip_suffix('\r').unwrap_or(s)
    }
}

/// A position in a text, both counted from 1; the column counts characters, not bytes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct LineCol {
    /// Line, from 1.
    pub line: usize,
    /// Column in characters, from 1.
    pub column: usize,
}

/// The line and column of byte `offset` in `text` (clamped to the text, and moved back to a
/// character boundary, so any offset is safe).
pub fn line_col(text: &str, offset: usize) -> LineCol {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    LineCol { line, column: before[line_start..].chars().count() + 1 }
}

impl Diagnostics {
    /// The findings `items` about `text`, the file the user calls `origin`.
    pub fn new(origin: impl Into<String>, text: impl Into<String>, items: Vec<Diagnostic>) -> Self {
        Diagnostics { origin: origin.into(), text: text.into(), items, lines: OnceLock::new() }
    }

    /// The line index of `text`, built once (and again if `text` was replaced since).
    fn lines(&self) -> std::borrow::Cow<'_, LineIndex> {
        let index = self.lines.get_or_init(|| LineIndex::new(&self.text));
        if index.len == self.text.len() {
            std::borrow::Cow::Borrowed(index)
        } else {
            std::borrow::Cow::Owned(LineIndex::new(&self.text))
        }
    }

    /// Whether any finding is an error.
    pub fn has_errors(&self) -> bool {
        self.items.iter().any(|d| d.severity == Severity::Error)
    }

    /// The number of errors.
    pub fn error_count(&self) -> usize {
        self.items.iter().filter(|d| d.severity == Severity::Error).count()
    }

    /// Where a finding points, as line and column.
    pub fn position(&self, d: &Diagnostic) -> LineCol {
        self.lines().line_col(&self.text, d.span.start)
    }

    fn sort(&mut self) {
        self.items.sort_by_key(|d| (d.span.start, std::cmp::Reverse(d.severity)));
    }

    /// One finding in rustc's layout: the message, `--> file:line:col`, the line, a caret
    /// under the span, and the help.
    pub fn render(&self, d: &Diagnostic) -> String {
        let lines = self.lines();
        let LineCol { line, column } = lines.line_col(&self.text, d.span.start);
        let kind = match d.severity {
            Severity::Error => "error",
            Severity::Warning => "warning",
        };
        // Tabs print as one space so the caret, counted in characters, stays under the span.
        let src_line = lines.line(&self.text, line).replace('\t', " ");
        let gutter = " ".repeat(line.to_string().len());
        let start_char = column - 1;
        let src_chars = src_line.chars().count();
        let span_chars =
            self.text.get(d.span.clone()).map_or(0, |s| s.lines().next().unwrap_or("").chars().count());
        let width = span_chars.clamp(1, src_chars.saturating_sub(start_char).max(1));
        let mut out = format!(
            "{kind}: {}\n{gutter}--> {}:{line}:{column}\n{gutter} |\n{line} | {src_line}\n{gutter} | {}{}\n",
            d.message,
            self.origin,
            " ".repeat(start_char),
            "^".repeat(width)
        );
        if let Some(help) = &d.help {
            out.push_str(&format!("{gutter} = help: {help}\n"));
        }
        out
    }
}

impl fmt::Display for Diagnostics {
    /// Every finding rendered, then a count.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut sorted = self.clone();
        sorted.sort();
        for d in &sorted.items {
            writeln!(f, "{}", sorted.render(d))?;
        }
        let errors = self.error_count();
        let warnings = self.items.len() - errors;
        write!(f, "{}: {errors} error{}", self.origin, if errors == 1 { "" } else { "s" })?;
        if warnings > 0 {
            write!(f, ", {warnings} warning{}", if warnings == 1 { "" } else { "s" })?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_and_column_count_from_one_in_characters() {
        let t = "a = 1\nρ = 2\n";
        assert_eq!(line_col(t, 0), LineCol { line: 1, column: 1 });
        assert_eq!(line_col(t, 6), LineCol { line: 2, column: 1 });
        // After the two-byte ρ and a space: character column 3.
        assert_eq!(line_col(t, 9), LineCol { line: 2, column: 3 });
        // Inside ρ and past the end stay safe.
        assert_eq!(line_col(t, 7), LineCol { line: 2, column: 1 });
        assert_eq!(line_col(t, 999).line, 3);
    }

    #[test]
    fn the_line_index_agrees_with_a_scan() {
        let texts = ["", "a", "a\n", "\n\n", "a = 1\nρ = 2\n", "x\r\ny\r\n\r\nz", "ρρ\nσ"];
        for t in texts {
            let index = LineIndex::new(t);
            for offset in 0..=t.len() + 2 {
                assert_eq!(index.line_col(t, offset), line_col(t, offset), "{t:?} at {offset}");
            }
            for (n, l) in t.lines().enumerate() {
                assert_eq!(index.line(t, n + 1), l, "{t:?} line {}", n + 1);
            }
            assert_eq!(index.line(t, 0), "");
            assert_eq!(index.line(t, 99), "");
        }
    }

    #[test]
    fn renders_like_rustc() {
        let text = "[planner]\nrate_hz = -3\n".to_owned();
        let d = Diagnostic::error(20..22, "rate_hz must be positive").help("set rate_hz = 10");
        let ds = Diagnostics::new("fleet.toml", text, vec![d.clone()]);
        assert_eq!(
            ds.render(&d),
            "error: rate_hz must be positive\n --> fleet.toml:2:11\n  |\n2 | rate_hz = -3\n  |           ^^\n  = help: set rate_hz = 10\n"
        );
        assert!(ds.to_string().ends_with("fleet.toml: 1 error"));
    }
}
