//! The grasps file (input) and the scores file (output) of `INTERFACE.md`, parsed and
//! checked (a library function, so that the fuzz targets and the Python package reach it).

use std::collections::HashSet;
use std::path::Path;

use graspmatch_geometry::Pose;
use graspmatch_sensor::PoseJson;
use serde::{Deserialize, Serialize};

use crate::PipelineError;

/// One grasp as written in a grasps file (extra fields, such as `score`, are allowed).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct GraspRecord {
    /// Unique id.
    pub id: String,
    /// Grasp centre, metres.
    pub position: [f64; 3],
    /// Unit quaternion `[x, y, z, w]` of the gripper frame.
    pub orientation: [f64; 4],
    /// A score, when the file was written by `plan`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub score: Option<f64>,
}

/// A grasps file.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct GraspsFile {
    /// The frame the poses are in (that of the sensor data).
    #[serde(default = "world")]
    pub frame: String,
    /// The grasps.
    pub grasps: Vec<GraspRecord>,
}

fn world() -> String {
    "world".into()
}

/// A grasp ready to use.
#[derive(Debug, Clone)]
pub struct Grasp {
    /// Its id.
    pub id: String,
    /// `world_from_gripper`.
    pub pose: Pose,
}

/// Reads and checks the grasps file at `path` (see [`parse_grasps`]).
pub fn read_grasps(path: &Path) -> Result<Vec<Grasp>, PipelineError> {
    let text = std::fs::read_to_string(path).map_err(|e| PipelineError::Io {
        path: path.to_path_buf(),
        source: e,
    })?;
    parse_grasps(&text, path)
}

/// Parses and checks a grasps file's `text` (`path` names it in errors): valid JSON of the
/// right shape, unique ids, finite positions and unit quaternions, at least one grasp.
pub fn parse_grasps(text: &str, path: &Path) -> Result<Vec<Grasp>, PipelineError> {
    let bad = |m: String| PipelineError::Invalid(format!("{}: {m}", path.display()));
    let file: GraspsFile =
        serde_json::from_str(text).map_err(|e| bad(format!("not a grasps file: {e}")))?;
    let mut seen = HashSet::new();
    let mut out = Vec::with_capacity(file.grasps.len());
    for (i, g) in file.grasps.iter().enumerate() {
        if !seen.insert(g.id.as_str()) {
            return Err(bad(format!("grasp id '{}' appears more than once", g.id)));
        }
        let pose = PoseJson {
            position: g.position,
            orientation: g.orientation,
        }
        .to_pose()
        .map_err(|e| bad(format!("grasp {i} ('{}'): {e}", g.id)))?;
        out.push(Grasp {
            id: g.id.clone(),
            pose,
        });
    }
    if out.is_empty() {
        return Err(bad("the file lists no grasp".into()));
    }
    Ok(out)
}

/// One entry of a scores file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScoreRecord {
    /// The grasp's id.
    pub id: String,
    /// The graspable feature score in [0, 1] (with `--score hybrid`, its mean with
    /// `baseline`).
    pub score: f64,
    /// The database-free baseline's score of the same grid, in [0, 1].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub baseline: Option<f64>,
    /// `matched`, `all_unknown`, `no_match`, or `collides` (only with the collision veto,
    /// e.g. `--preset relaxed-symmetric-sharp`: score 0).
    pub status: graspmatch_core::Status,
    /// Fraction of the grid's finest cells that are known.
    pub known_fraction: f64,
    /// Size of the neighbour pool.
    pub neighbours: usize,
    /// The mean graspable feature score at the grasp's nearby poses, in [0, 1], when the
    /// score (a calibration that reads it) measured it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nearby_matching: Option<f64>,
}

/// A scores file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScoresFile {
    /// One per input grasp, in input order.
    pub scores: Vec<ScoreRecord>,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Vec<Grasp>, String> {
        parse_grasps(text, Path::new("g.json")).map_err(|e| e.to_string())
    }

    #[test]
    fn grasps_files_are_checked_naming_the_file_and_the_grasp() {
        let ok =
            r#"{"grasps": [{"id": "a", "position": [0, 0, 0.1], "orientation": [0, 0, 0, 1]}]}"#;
        let g = parse(ok).expect("valid");
        assert_eq!(g.len(), 1);
        assert_eq!(g[0].id, "a");
        assert!((g[0].pose.translation.z - 0.1).abs() < 1e-7);
        let twice = r#"{"grasps": [{"id": "a", "position": [0, 0, 0], "orientation": [0, 0, 0, 1]},
                                   {"id": "a", "position": [0, 0, 0], "orientation": [0, 0, 0, 1]}]}"#;
        assert_eq!(
            parse(twice).expect_err("duplicate"),
            "g.json: grasp id 'a' appears more than once"
        );
        let q = r#"{"grasps": [{"id": "b", "position": [0, 0, 0], "orientation": [0, 0, 0, 2]}]}"#;
        assert!(
            parse(q)
                .expect_err("norm")
                .starts_with("g.json: grasp 0 ('b'): ")
        );
        assert_eq!(
            parse(r#"{"grasps": []}"#).expect_err("empty"),
            "g.json: the file lists no grasp"
        );
        assert!(
            parse("[")
                .expect_err("json")
                .starts_with("g.json: not a grasps file")
        );
        let huge =
            r#"{"grasps": [{"id": "c", "position": [1e39, 0, 0], "orientation": [0, 0, 0, 1]}]}"#;
        assert!(parse(huge).is_err(), "1e39 is infinite in f32");
    }
}
