//! What a database says about itself and about each entry.

use graspmatch_core::{GridSpec, Gripper};
use serde::{Deserialize, Serialize};

use crate::format::{ENTRY_RECORD_LEN, f32_at, u32_at};

/// A mesh the database was built from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SourceMesh {
    /// File name (no directory), e.g. `006_mustard_bottle.stl`.
    pub name: String,
    /// Hex digest of the file's bytes (the hash function is named in `hash`).
    pub digest: String,
    /// The hash function, e.g. `crc32`.
    pub hash: String,
}

/// The self-description stored in the metadata section (JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DbMetadata {
    /// The grid of every entry.
    pub spec: GridSpec,
    /// The gripper the grasps were simulated with.
    pub gripper: Gripper,
    /// Number of entries (checked against every section).
    pub entries: u64,
    /// What the labels are: e.g. `metric` (quality metric threshold) or `physics`.
    pub label_kind: String,
    /// The meshes the entries come from; [`EntryMeta::object`] indexes this list.
    pub sources: Vec<SourceMesh>,
    /// Parameters of the build (sampling, quality, seed), free-form.
    pub build: serde_json::Value,
    /// The program that wrote the file, e.g. `graspmatch 0.1.0`.
    pub written_by: String,
}

/// The label kinds a database may record.
pub const LABEL_KINDS: [&str; 3] = ["metric", "physics", "both"];

impl DbMetadata {
    /// The format's rules for the metadata of a file that does (`has_physics`) or does not
    /// hold a physics labels section: a valid gripper, a known label kind, and physics
    /// labels wherever the kind needs them. Says which rule failed.
    pub fn check(&self, has_physics: bool) -> Result<(), String> {
        self.gripper
            .validate()
            .map_err(|e| format!("metadata: gripper: {e}"))?;
        if !LABEL_KINDS.contains(&self.label_kind.as_str()) {
            return Err(format!(
                "metadata: label kind {:?} is not one of {LABEL_KINDS:?}",
                self.label_kind
            ));
        }
        if self.label_kind != "metric" && !has_physics {
            return Err(format!(
                "label kind {:?} needs a physics labels section, and there is none",
                self.label_kind
            ));
        }
        Ok(())
    }

    /// Metadata for grids of `spec` and `gripper`, with no sources yet.
    pub fn new(spec: GridSpec, gripper: Gripper) -> Self {
        Self {
            spec,
            gripper,
            entries: 0,
            label_kind: "metric".into(),
            sources: Vec::new(),
            build: serde_json::Value::Null,
            written_by: format!("graspmatch-db {}", env!("CARGO_PKG_VERSION")),
        }
    }
}

impl SourceMesh {
    /// The source of grids that come from no mesh file (synthetic benchmark and test
    /// grids), so that their entries have an object to index.
    pub fn synthetic(name: &str) -> Self {
        Self {
            name: name.into(),
            digest: String::new(),
            hash: "none".into(),
        }
    }
}

/// Per-entry metadata: where the grasp comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EntryMeta {
    /// Index into [`DbMetadata::sources`].
    pub object: u32,
    /// Index of the object's stable resting pose the grasp was computed in.
    pub stable_pose: u32,
    /// Grasp position in the object frame, metres.
    pub position: [f32; 3],
    /// Grasp orientation in the object frame, unit quaternion `[x, y, z, w]`.
    pub orientation: [f32; 4],
    /// The quality metric (lower is better; -1 for a colliding grasp).
    pub quality: f32,
}

impl Default for EntryMeta {
    /// Object 0, stable pose 0, at the origin with the identity orientation, quality 0.
    fn default() -> Self {
        Self {
            object: 0,
            stable_pose: 0,
            position: [0.0; 3],
            orientation: [0.0, 0.0, 0.0, 1.0],
            quality: 0.0,
        }
    }
}

/// How far a stored orientation's norm may be from 1 (a unit quaternion stored as `f32`
/// is within about 1e-7 of it).
const UNIT_TOLERANCE: f32 = 1e-3;

impl EntryMeta {
    /// The format's rules for a record of a database with `objects` source meshes: its
    /// object indexes the source table, its position is finite, its orientation a unit
    /// quaternion, its quality finite. Says which rule failed.
    pub fn check(&self, objects: usize) -> Result<(), String> {
        if self.object as usize >= objects {
            return Err(format!(
                "object index {} is past the {objects} source meshes",
                self.object
            ));
        }
        if !self.position.iter().all(|v| v.is_finite()) {
            return Err(format!("position {:?} is not finite", self.position));
        }
        let norm = self.orientation.iter().map(|v| v * v).sum::<f32>().sqrt();
        // NaN components make the norm NaN, which no comparison accepts.
        if (norm - 1.0).abs().partial_cmp(&UNIT_TOLERANCE) != Some(std::cmp::Ordering::Less) {
            return Err(format!(
                "orientation {:?} is not a unit quaternion",
                self.orientation
            ));
        }
        if !self.quality.is_finite() {
            return Err(format!("quality {} is not finite", self.quality));
        }
        Ok(())
    }

    /// The record's bytes.
    pub fn encode(&self) -> [u8; ENTRY_RECORD_LEN] {
        let mut b = [0u8; ENTRY_RECORD_LEN];
        b[0..4].copy_from_slice(&self.object.to_le_bytes());
        b[4..8].copy_from_slice(&self.stable_pose.to_le_bytes());
        let floats = [
            self.position[0],
            self.position[1],
            self.position[2],
            self.orientation[0],
            self.orientation[1],
            self.orientation[2],
            self.orientation[3],
            self.quality,
        ];
        for (i, f) in floats.iter().enumerate() {
            b[8 + 4 * i..12 + 4 * i].copy_from_slice(&f.to_le_bytes());
        }
        b
    }

    /// A record from its bytes (exactly 40 bytes long).
    pub fn decode(b: &[u8]) -> Self {
        let f = |i: usize| f32_at(b, 8 + 4 * i);
        Self {
            object: u32_at(b, 0),
            stable_pose: u32_at(b, 4),
            position: [f(0), f(1), f(2)],
            orientation: [f(3), f(4), f(5), f(6)],
            quality: f(7),
        }
    }
}
