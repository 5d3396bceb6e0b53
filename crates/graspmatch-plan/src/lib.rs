//! # graspmatch-plan
//!
//! Candidate generation from a scene, the step the paper names as its next: find the
//! support plane and the objects on it, sample candidate grasps on the observed surfaces
//! (approaching along the surface normal, closing across the object's local principal
//! axis, several rotations and depths, as GPD does), reject those whose open gripper hits
//! what was seen or the table, score the rest by graspable feature matching, and keep the
//! best, without near-duplicates.

pub mod approach;
pub mod index;
pub mod planner;
pub mod refusal;
pub mod scene;

pub use approach::SearchParams;
pub use planner::{
    Candidates, DEFAULT_MIN_PROBABILITY, Plan, PlanError, PlanParams, PlanScore, PlannedGrasp,
    PointTest, candidates, plan,
};
pub use refusal::{ObjectShape, Reason, Refusal, Tally};
