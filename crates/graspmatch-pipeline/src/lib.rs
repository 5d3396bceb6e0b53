//! # graspmatch-pipeline
//!
//! graspmatch's pipelines as library functions, for the CLI, the Python package and any
//! Rust program: which settings a database records and which the caller asks for
//! ([`settings`]), building a database from meshes ([`build`]), evaluating grasps from observations ([`evaluate`]) and planning grasps
//! on a scene ([`plan`]); the grasps and scores files of INTERFACE.md ([`files`]). No printing,
//! no progress bars, no process exit: errors are [`PipelineError`]s whose messages are one
//! line naming the file or value at fault.
//!
//! ## Example
//!
//! ```no_run
//! use std::sync::Arc;
//! use graspmatch_pipeline::{Evaluator, EvaluatorOptions};
//! use graspmatch_sensor::{Observations, View};
//! use graspmatch_geometry::Pose;
//!
//! let db = Arc::new(graspmatch_db::Database::open(std::path::Path::new("objects.gmdb"))?);
//! let evaluator = Evaluator::new(db, EvaluatorOptions::default())?;
//! let cloud = View::Cloud { points: Vec::new() /* world-frame returns, metres */, origin: Default::default() };
//! let obs = Observations::new(vec![cloud])?;
//! for r in evaluator.evaluate(&obs, &[Pose::IDENTITY])? {
//!     println!("{:.3} {:?} ({} neighbours)", r.score, r.status, r.neighbours.len());
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod build;
pub mod error;
pub mod evaluate;
pub mod files;
pub mod plan;
pub mod progress;
pub mod settings;

pub use build::{BuildReport, BuildRequest, Labels, build_database};
pub use error::PipelineError;
pub use evaluate::{Evaluator, EvaluatorOptions, GraspResult};
pub use plan::{PlanOrPipeline, plan_params};
pub use progress::{Progress, Silent, Stage};
pub use settings::{ScoreKind, ScoreRule};
