//! # graspmatch-sensor
//!
//! What the robot sees at run time, turned into grasp grids: depth images and point clouds
//! (readers in [`io`]), registered views fused by free-space carving ([`extract`]), the
//! exact ray traversal the fast path is held to ([`raycast`]), and a simulated depth camera
//! ([`simulate`]).

pub mod camera;
pub mod error;
pub mod extract;
pub mod io;
pub mod project;
pub mod raycast;
pub mod simulate;

pub use camera::{DepthImage, Intrinsics, PoseJson, look_at};
pub use error::SensorError;
pub use extract::{Observations, View};
