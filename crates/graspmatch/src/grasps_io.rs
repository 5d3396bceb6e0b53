//! The grasps file (input) and the scores file (output) of `INTERFACE.md`.

use std::collections::HashSet;
use std::path::Path;

use anyhow::{Context, bail};
use graspmatch_geometry::Pose;
use graspmatch_sensor::PoseJson;
use serde::{Deserialize, Serialize};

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

/// Reads and checks a grasps file: valid JSON of the right shape, unique ids, finite
/// positions and unit quaternions.
pub fn read_grasps(path: &Path) -> anyhow::Result<Vec<Grasp>> {
    let text = std::fs::read_to_string(path).with_context(|| path.display().to_string())?;
    let file: GraspsFile = serde_json::from_str(&text)
        .map_err(|e| anyhow::anyhow!("{}: not a grasps file: {e}", path.display()))?;
    let mut seen = HashSet::new();
    let mut out = Vec::with_capacity(file.grasps.len());
    for (i, g) in file.grasps.iter().enumerate() {
        if !seen.insert(g.id.as_str()) {
            bail!(
                "{}: grasp id '{}' appears more than once",
                path.display(),
                g.id
            );
        }
        let pose = PoseJson {
            position: g.position,
            orientation: g.orientation,
        }
        .to_pose()
        .map_err(|e| anyhow::anyhow!("{}: grasp {i} ('{}'): {e}", path.display(), g.id))?;
        out.push(Grasp {
            id: g.id.clone(),
            pose,
        });
    }
    if out.is_empty() {
        bail!("{}: the file lists no grasp", path.display());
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
}

/// A scores file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScoresFile {
    /// One per input grasp, in input order.
    pub scores: Vec<ScoreRecord>,
}

/// Writes `value` as JSON to `path` atomically, or to standard output when `path` is `None`.
pub fn write_json_out<T: Serialize>(path: Option<&Path>, value: &T) -> anyhow::Result<()> {
    match path {
        Some(p) => graspmatch_sensor::io::write_json(p, value)?,
        None => println!("{}", serde_json::to_string_pretty(value)?),
    }
    Ok(())
}
