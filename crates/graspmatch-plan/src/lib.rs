//! # graspmatch-plan
//!
//! Candidate generation from a scene, the step the paper names as its next: find the
//! support plane and the objects on it, sample candidate grasps on the observed surfaces
//! (approaching along the surface normal, closing across the object's local principal
//! axis, several rotations and depths, as GPD does), reject those whose open gripper hits
//! what was seen or the table, score the rest by graspable feature matching, and keep the
//! best, without near-duplicates.

pub mod index;
pub mod planner;
pub mod scene;

pub use planner::{
    Candidates, Plan, PlanError, PlanParams, PlanScore, PlannedGrasp, candidates, plan,
};
