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
