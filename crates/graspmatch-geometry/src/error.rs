//! Errors of the geometry crate.

use std::path::PathBuf;

use thiserror::Error;

/// What can go wrong loading or using a mesh. Variants that concern a file name it.
#[derive(Debug, Error)]
pub enum GeometryError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is not a mesh this crate reads, or is malformed.
    #[error("{path}: {what}")]
    BadMesh {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// The caller asked the work to stop.
    #[error("interrupted")]
    Interrupted,
    /// A mesh given in memory is unusable.
    #[error("invalid mesh: {0}")]
    InvalidMesh(String),
    /// A parameter is out of its range (`DatasetParams::validated`).
    #[error("{0}")]
    InvalidParams(String),
}
