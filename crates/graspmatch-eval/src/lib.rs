//! # graspmatch-eval
//!
//! The paper's experiments (section IV) and the questions it leaves open, with their metrics
//! and plots: leave-one-out on ideal grids, single-view scans, database size, pruning.

/// The database-free baseline scorer (in the core library, so that queries can use it).
pub use graspmatch_core::baseline;
pub mod crosscheck;
pub mod experiments;
pub mod generalisation;
pub mod labels;
pub mod metrics;
pub mod planning;
pub mod plots;
pub mod report;
pub mod runs;
pub mod scenes;
pub mod tune;
