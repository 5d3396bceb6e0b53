//! The grasps and scores files (`graspmatch_pipeline::files`), and writing JSON to a file
//! or standard output.

use std::path::Path;

use serde::Serialize;

pub use graspmatch_pipeline::files::{Grasp, GraspRecord, GraspsFile, ScoreRecord, ScoresFile};

/// Reads and checks a grasps file.
pub fn read_grasps(path: &Path) -> anyhow::Result<Vec<Grasp>> {
    Ok(graspmatch_pipeline::files::read_grasps(path)?)
}

/// Writes `value` as JSON to `path` atomically, or to standard output when `path` is `None`.
pub fn write_json_out<T: Serialize>(path: Option<&Path>, value: &T) -> anyhow::Result<()> {
    match path {
        Some(p) => graspmatch_sensor::io::write_json(p, value)?,
        None => println!("{}", serde_json::to_string_pretty(value)?),
    }
    Ok(())
}
