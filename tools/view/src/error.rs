//! Typed errors; the binary turns them into messages and exit codes.

use std::path::PathBuf;
use vibrobox::record::RecordError;

#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    /// The recording could not be opened or read.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// The scene stored in a recording, or given on the command line, is invalid.
    #[error("{what}: {why}")]
    Scene { what: String, why: String },
    /// A bad command-line value.
    #[error("{0}")]
    Usage(String),
    /// The engine failed during a live run.
    #[error("simulation: {0}")]
    Engine(String),
    /// A live run's MCAP recording failed.
    #[error("recording {path}: {why}")]
    Recording { path: PathBuf, why: String },
    /// The Rerun SDK refused something (sink creation, serialisation, viewer start).
    #[error("rerun: {0}")]
    Rerun(String),
}

impl From<rerun::RecordingStreamError> for ViewError {
    fn from(e: rerun::RecordingStreamError) -> Self {
        ViewError::Rerun(e.to_string())
    }
}

impl From<rerun::SerializationError> for ViewError {
    fn from(e: rerun::SerializationError) -> Self {
        ViewError::Rerun(e.to_string())
    }
}
