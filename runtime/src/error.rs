//! Why a station run could not start or finish.

use std::path::PathBuf;

/// Why a station run could not start or finish its recording.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RuntimeError {
    /// The recording's directory could not be made.
    #[error("creating {}: {source}", path.display())]
    CreateDir {
        /// The directory.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The recording could not be created, written or finished (it names the file).
    #[error(transparent)]
    Recording(#[from] rpf_record::RecordError),
    /// The recorder thread could not be started.
    #[error("starting the recorder thread: {0}")]
    RecorderThread(std::io::Error),
    /// The recorder thread panicked: the recording may be cut short.
    #[error("the recorder thread panicked: the recording may be cut short")]
    RecorderPanicked,
    /// Waiting for the recorder failed (the runtime is shutting down).
    #[error("waiting for the recorder: {0}")]
    Join(tokio::task::JoinError),
}

/// `e` and its sources, each once: the OS's reason ("No space left on device") is at the
/// bottom of a recording's error, and some layers repeat their source's text in their own.
pub(crate) fn with_sources(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        let own = s.to_string();
        if !text.contains(&own) {
            text = format!("{text}: {own}");
        }
        source = s.source();
    }
    text
}
