//! Errors of sensor input.

use std::path::PathBuf;

use thiserror::Error;

/// What can go wrong reading sensor data or extracting grids. File errors name the file.
#[derive(Debug, Error)]
pub enum SensorError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file's content is not what it should be.
    #[error("{path}: {what}")]
    Bad {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// A value given in memory is unusable (intrinsics, pose, sizes).
    #[error("{0}")]
    Invalid(String),
}

impl SensorError {
    /// A content error for `path`.
    pub fn bad(path: &std::path::Path, what: impl Into<String>) -> Self {
        SensorError::Bad {
            path: path.to_path_buf(),
            what: what.into(),
        }
    }
}
