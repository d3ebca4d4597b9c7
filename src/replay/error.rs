//! Why a replay cannot run at all.

use crate::core::error::{DesignError, PipelineError};
use crate::recording::RecordingError;
use thiserror::Error;

/// Why a replay could not run at all. Problems with single messages or scans are not errors:
/// they are counted in the replay report and the rest is processed.
#[derive(Debug, Error)]
pub enum ReplayError {
    #[error(transparent)]
    Recording(#[from] RecordingError),
    #[error(transparent)]
    Design(#[from] DesignError),
    #[error(transparent)]
    Pipeline(#[from] PipelineError),
    #[error("no design model: pass --design or set design.path in the params file")]
    NoDesign,
    #[error("cannot write {path}: {source}")]
    Write { path: String, source: std::io::Error },
}
