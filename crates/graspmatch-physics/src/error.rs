//! Errors of the physics crate.

use thiserror::Error;

/// What can go wrong setting up a physics trial.
#[derive(Debug, Error)]
pub enum PhysicsError {
    /// The object mesh cannot be simulated (empty convex decomposition, no volume).
    #[error("cannot simulate the object: {0}")]
    BadObject(String),
    /// A trial parameter is out of range.
    #[error("invalid physics parameter: {0}")]
    BadParams(String),
    /// The geometry crate refused the mesh.
    #[error(transparent)]
    Geometry(#[from] graspmatch_geometry::GeometryError),
}
