//! Errors of the core library.

use thiserror::Error;

/// What can go wrong when building grids, pyramids, databases or matchers.
///
/// Every variant names the offending quantity so that the binary can print a one-line
/// message without further context.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum CoreError {
    /// A grid specification is not usable (side not positive, levels not decreasing, ...).
    #[error("invalid grid spec: {0}")]
    InvalidSpec(String),
    /// A calibration model is unusable or cannot be fitted.
    #[error("calibration: {0}")]
    InvalidCalibration(String),
    /// Matching parameters are inconsistent or out of range.
    #[error("invalid matching parameters: {0}")]
    InvalidParams(String),
    /// A gripper model is not physically meaningful.
    #[error("invalid gripper '{name}': {reason}")]
    InvalidGripper {
        /// The gripper's name.
        name: String,
        /// Why it is rejected.
        reason: String,
    },
    /// Two things that must have the same shape do not (grid sizes, level counts, word counts).
    #[error("shape mismatch: {0}")]
    ShapeMismatch(String),
    /// Bit-level data violates an invariant (a cell both occupied and empty, padding bits set).
    #[error("corrupt grid data: {0}")]
    CorruptGrid(String),
    /// A database label is not a probability in [0, 1].
    #[error("invalid label {0}: labels are success probabilities in [0, 1]")]
    InvalidLabel(f32),
}
