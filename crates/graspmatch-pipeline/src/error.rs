//! The pipelines' error type.

use thiserror::Error;

/// Why a pipeline failed. Every message is one line that names the file or the value at
/// fault.
#[derive(Debug, Error)]
pub enum PipelineError {
    /// A database could not be read.
    #[error(transparent)]
    Db(#[from] graspmatch_db::DbError),
    /// The matching core refused its input.
    #[error(transparent)]
    Core(#[from] graspmatch_core::CoreError),
    /// Sensor input could not be used.
    #[error(transparent)]
    Sensor(#[from] graspmatch_sensor::SensorError),
    /// A mesh could not be read or used.
    #[error(transparent)]
    Geometry(#[from] graspmatch_geometry::GeometryError),
    /// The physics trial could not be set up.
    #[error(transparent)]
    Physics(#[from] graspmatch_physics::PhysicsError),
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The caller's stop flag was raised; nothing was written.
    #[error("{0}")]
    Interrupted(String),
    /// A value given (a preset, a score, a grasp) cannot be used.
    #[error("{0}")]
    Invalid(String),
}
