//! Errors of the database file layer.

use std::path::PathBuf;

use thiserror::Error;

/// What can go wrong reading or writing a database file. Every variant names the file.
#[derive(Debug, Error)]
pub enum DbError {
    /// The operating system refused (missing file, permissions, disk full, ...).
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is not a graspmatch database (wrong magic).
    #[error("{path}: not a graspmatch database (bad magic)")]
    Foreign {
        /// The file.
        path: PathBuf,
    },
    /// The file was written by a newer format version than this build reads.
    #[error(
        "{path}: database format version {found} is newer than this graspmatch reads ({supported})"
    )]
    NewerVersion {
        /// The file.
        path: PathBuf,
        /// The version in the file.
        found: u32,
        /// The newest this build reads.
        supported: u32,
    },
    /// The file is shorter than its own header says.
    #[error("{path}: truncated: {what}")]
    Truncated {
        /// The file.
        path: PathBuf,
        /// Which part is cut off.
        what: String,
    },
    /// A checksum or a structural check failed.
    #[error("{path}: corrupt: {what}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What failed.
        what: String,
    },
    /// The grids are inconsistent with the metadata (or could not be written as given).
    #[error("{path}: {source}")]
    Core {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: graspmatch_core::CoreError,
    },
}
