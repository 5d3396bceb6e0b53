//! # graspmatch-core
//!
//! The matching core of graspmatch, after Zhang, Ciocarlie and Hsiao, "Grasp Evaluation With
//! Graspable Feature Matching": tri-state voxel grids around a grasp, multi-resolution
//! pyramids, the weighted cell distance in which unknown matches anything, hierarchical
//! coarse-to-fine pruning, and the weighted nearest-neighbour graspable feature score;
//! beside it, a database-free baseline scorer of the same grids and the hybrid of the two.
//!
//! This crate does no I/O. Grids come from meshes (`graspmatch-geometry`) or sensors
//! (`graspmatch-sensor`); databases are stored by `graspmatch-db`.
//!
//! ## Example
//!
//! ```
//! use graspmatch_core::{Cell, GridDatabase, Gripper, MatchConfig, Matcher, Pyramid, Status, TriGrid};
//!
//! let config = MatchConfig::zhang2011();
//! let spec = config.spec()?;
//! let n = spec.finest();
//!
//! // Two database grids: a slab filling the lower half of the cube (good), and nothing (bad).
//! let slab = TriGrid::from_fn(n, |_, _, k| if k < n / 2 { Cell::Occupied } else { Cell::Empty });
//! let mut db = GridDatabase::new(spec.clone());
//! db.push(&Pyramid::from_finest(&spec, slab.clone())?, 1.0)?;
//! db.push(&Pyramid::from_finest(&spec, TriGrid::empty(n))?, 0.0)?;
//!
//! let matcher = Matcher::new(db.view(), config, &Gripper::pr2())?;
//! // A query that saw the slab's top surface and the free space above it, nothing below.
//! let query = TriGrid::from_fn(n, |_, _, k| match k {
//!     k if k < n / 2 - 1 => Cell::Unknown,
//!     k if k == n / 2 - 1 => Cell::Occupied,
//!     _ => Cell::Empty,
//! });
//! let eval = matcher.evaluate(&Pyramid::from_finest(&spec, query)?)?;
//! assert_eq!(eval.status, Status::Matched);
//! assert_eq!(eval.score, 1.0); // only the slab is within the limits
//! # Ok::<(), graspmatch_core::CoreError>(())
//! ```

pub mod baseline;
pub mod calibration;
pub mod cell;
pub mod config;
pub mod database;
pub mod distance;
pub mod error;
pub mod grid;
pub mod gripper;
pub mod index;
pub mod matcher;
pub mod pyramid;
pub mod reference;
pub mod score;
pub mod selection;
pub mod spec;
pub mod synth;
mod topk;

pub use baseline::{Baseline, hybrid_score};
pub use calibration::{Calibration, Feature, Features};
pub use cell::Cell;
pub use config::{
    DEFAULT_PRESET, GripperRegion, LevelParams, LimitTarget, MatchConfig, RankBy, Symmetry,
};
pub use database::{DatabaseView, GridDatabase};
pub use distance::{Encoding, EntryWords, Kernel, LevelCost, MismatchCounts, WordMask};
pub use error::CoreError;
pub use grid::{TriGrid, words_for};
pub use gripper::{Aabb, Gripper, GripperBoxes, GripperMask};
pub use index::CoarseIndex;
pub use matcher::{EXHAUSTIVE_GROUP, Evaluation, MatchMode, Matcher, Neighbour, Status};
pub use pyramid::Pyramid;
pub use score::NeighbourWeight;
pub use selection::SelectionMap;
pub use spec::GridSpec;
