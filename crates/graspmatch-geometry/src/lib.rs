//! # graspmatch-geometry
//!
//! Geometry and simulation for building graspmatch databases: meshes, their stable resting
//! poses, the gripper's collision model, antipodal grasp sampling, the grasp quality
//! metric, and perfect-information voxel grids.

pub mod atomic;
pub mod dataset;
pub mod error;
pub mod generate;
pub mod hull;
pub mod mesh;
pub mod primitives;
pub mod quality;
pub mod refine;
pub mod sampling;
pub mod scene;
pub mod stable;
pub mod voxelize;

pub use error::GeometryError;
pub use mesh::{MassProperties, Mesh};
pub use parry3d::math::Pose;
