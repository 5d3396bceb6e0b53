//! # graspmatch-plan
//!
//! Candidate generation from a scene, the step the paper names as its next: find the
//! support plane and the objects on it, try gripper poses around sampled surface points
//! (against the normal and tilted, straight down onto the table, at depths that stop the
//! fingertips just above it), drop those whose open gripper hits what was seen, the table,
//! or unseen space next to or under an observed surface, score the rest by graspable
//! feature matching, rank (calibrated probability where the database has one), and keep
//! the best without near-duplicates. Objects with no grasp are refused with a reason
//! ([`Refusal`]). docs/planning.md has the whole rule.
//!
//! The poses tried at one point of a 1.5 cm-thick bar lying on the table:
//!
//! ```
//! use glam::Vec3;
//! use graspmatch_core::Gripper;
//! use graspmatch_plan::approach::{
//!     Context, DEFAULT_TABLE_CLEARANCE_M, SearchParams, body_corners, poses_at,
//! };
//! use graspmatch_plan::scene::Plane;
//!
//! let table = Plane { normal: Vec3::Z, offset: 0.0 };
//! let corners = body_corners(&Gripper::pr2());
//! let ctx = Context { plane: Some(&table), corners: &corners, half_length_m: 0.021 };
//! let mut poses = Vec::new();
//! // The bar's top (1.5 cm up, normal up); the bar lies along x.
//! poses_at(Vec3::new(0.0, 0.0, 0.015), Vec3::Z, Vec3::X, Vec3::X, &ctx,
//!          &SearchParams::default(), &mut poses);
//! // Every pose keeps the gripper 3 mm above the table.
//! for p in &poses {
//!     let low = DEFAULT_TABLE_CLEARANCE_M - 1e-4;
//!     assert!(corners.iter().all(|&c| p.transform_point(c).z >= low));
//! }
//! assert!(!poses.is_empty());
//! ```

pub mod approach;
pub mod footprint;
pub mod holding;
pub mod hull;
pub mod index;
pub mod nearby;
pub mod planner;
pub mod ranking;
pub mod refusal;
pub mod scene;

pub use approach::SearchParams;
pub use holding::{Holding, HoldingScene};
pub use planner::{
    Candidates, DEFAULT_MIN_PROBABILITY, Plan, PlanError, PlanParams, PlanScore, PlannedGrasp,
    PointTest, candidates, plan,
};
pub use refusal::{ObjectShape, Reason, Refusal, Tally};
