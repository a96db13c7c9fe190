//! The training logs on disk: `train.jsonl` (one [`EpisodeLog`] per line) and
//! `validation.jsonl` (one [`Validation`](crate::Validation) per line), JSON lines so a run
//! can be followed with `tail -f` and read back line by line, and appended to on resume so
//! one file holds the whole run, however often it was resumed.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::EpisodeLog;

/// Why a training log could not be opened or read back.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LogError {
    /// The log could not be created or opened.
    #[error("opening {}", path.display())]
    Open {
        /// The log.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The log could not be read.
    #[error("reading {}", path.display())]
    Read {
        /// The log.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// A line is not an episode's entry.
    #[error("{}:{line}", path.display())]
    Line {
        /// The log.
        path: PathBuf,
        /// The line, from 1.
        line: usize,
        /// Why it does not parse.
        source: serde_json::Error,
    },
}

/// The log at `path` for writing: appended to when resuming, else new (an old one is
/// emptied).
pub fn open(path: &Path, resume: bool) -> Result<File, LogError> {
    std::fs::OpenOptions::new()
        .create(true)
        .append(resume)
        .write(true)
        .truncate(!resume)
        .open(path)
        .map_err(|source| LogError::Open { path: path.to_owned(), source })
}

/// Appends `entry` as one JSON line. (An entry that does not serialise, which the logs'
/// plain numbers and strings cannot do, is written as an empty line, which [`read`] skips.)
pub fn append(out: &mut impl Write, entry: &impl serde::Serialize) -> std::io::Result<()> {
    let line = serde_json::to_string(entry).unwrap_or_default();
    writeln!(out, "{line}")
}

/// Every episode of the `train.jsonl` at `path`, in order; blank lines are skipped.
pub fn read(path: &Path) -> Result<Vec<EpisodeLog>, LogError> {
    // A log of a million episodes is some 300 MiB.
    let text = rpf_files::read_to_string(path, 2048 * rpf_files::MIB, "a training log")
        .map_err(|source| LogError::Read { path: path.to_owned(), source })?;
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(k, l)| {
            serde_json::from_str(l).map_err(|source| LogError::Line {
                path: path.to_owned(),
                line: k + 1,
                source,
            })
        })
        .collect()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::Terms;

    /// An episode's entry for the tests, with every field set.
    pub(crate) fn entry(episode: usize) -> EpisodeLog {
        EpisodeLog {
            episode,
            scenario: "swap-6-r2".into(),
            return_mean: -1.5,
            terms: Terms::default(),
            success: episode.is_multiple_of(2),
            arrived: 6,
            robots: 6,
            collisions_robot: 0,
            collisions_obstacle: 1,
            steps: 100,
            lr: 3e-4,
            policy_loss: 0.1,
            value_loss: 0.2,
            entropy: 0.3,
            updates: 2,
            env_steps_per_s: 1e5,
            update_ms: 4.0,
            wall_s: 1.0,
        }
    }

    #[test]
    fn a_log_reads_back_what_was_appended_across_a_resume() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("train.jsonl");
        append(&mut open(&path, false).unwrap(), &entry(0)).unwrap();
        let mut f = open(&path, true).unwrap();
        writeln!(f).unwrap();
        append(&mut f, &entry(1)).unwrap();
        drop(f);
        assert_eq!(read(&path).unwrap(), [entry(0), entry(1)]);
        append(&mut open(&path, false).unwrap(), &entry(2)).unwrap();
        assert_eq!(read(&path).unwrap(), [entry(2)], "a new run empties the log");
    }

    #[test]
    fn a_missing_log_or_a_bad_line_says_where() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("train.jsonl");
        let e = read(&path).unwrap_err();
        assert!(matches!(e, LogError::Read { .. }));
        assert_eq!(e.to_string(), format!("reading {}", path.display()));
        std::fs::write(
            &path,
            format!("{}\n\n{{\"episode\": 1}}\n", serde_json::to_string(&entry(0)).unwrap()),
        )
        .unwrap();
        let e = read(&path).unwrap_err();
        assert!(matches!(e, LogError::Line { line: 3, .. }), "{e:?}");
        assert_eq!(e.to_string(), format!("{}:3", path.display()));
        let e = open(&dir.path().join("absent/train.jsonl"), false).unwrap_err();
        assert!(e.to_string().starts_with("opening ") && std::error::Error::source(&e).is_some());
    }
}
