//! Typed errors; the binary turns them into messages and exit codes.

use std::path::PathBuf;
use vibrobox::engine::init::InitError;
use vibrobox::engine::EngineError;
use vibrobox::record::RecordError;
use vibrobox::sink::SinkError;

#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    /// The recording could not be opened or read.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// The scene stored in a recording, or given on the command line, is invalid.
    #[error("{what}: {source}")]
    Scene {
        what: String,
        #[source]
        source: vibrobox::SceneError,
    },
    /// A bad command-line value.
    #[error("{0}")]
    Usage(String),
    /// The initial state of a live run could not be placed.
    #[error("simulation: initial state: {0}")]
    Init(#[source] InitError),
    /// The engine failed during a live run.
    #[error("simulation: {0}")]
    Engine(#[source] EngineError),
    /// A live run's MCAP recording failed (boxed: it is the largest error, and every
    /// `Result` of the crate carries its size).
    #[error("recording {path}: {source}")]
    Recording {
        path: PathBuf,
        #[source]
        source: Box<RecordError>,
    },
    /// The live stream failed during a run (reported by the live sink at the run's end).
    #[error(transparent)]
    Sink(#[from] SinkError),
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
