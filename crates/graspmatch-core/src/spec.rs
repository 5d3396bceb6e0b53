//! The geometry of a grasp's voxel grid: cube side and resolution levels.

use serde::{Deserialize, Serialize};

use crate::error::CoreError;

/// Largest number of cells a side that a level may have (256³ = 16.8 M cells, 4 MiB a grid).
pub const MAX_CELLS_PER_SIDE: usize = 256;

/// The voxel grid around a grasp: a cube of side [`side_m`](Self::side_m) metres centred on
/// the grasp centre, axes those of the gripper frame, sampled at several resolutions.
///
/// Levels are stored finest first (`levels()[0]` is the finest); each coarser level has
/// strictly fewer cells a side. Cell `(i, j, k)` of a level with `n` cells a side runs along
/// the gripper frame's `x, y, z`, and its centre is at `-L/2 + (index + 0.5) * L / n`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "GridSpecRaw", into = "GridSpecRaw")]
pub struct GridSpec {
    side_m: f32,
    levels: Vec<usize>,
}

#[derive(Serialize, Deserialize)]
struct GridSpecRaw {
    side_m: f32,
    levels: Vec<usize>,
}

impl TryFrom<GridSpecRaw> for GridSpec {
    type Error = CoreError;
    fn try_from(raw: GridSpecRaw) -> Result<Self, CoreError> {
        GridSpec::new(raw.side_m, raw.levels)
    }
}

impl From<GridSpec> for GridSpecRaw {
    fn from(spec: GridSpec) -> Self {
        GridSpecRaw {
            side_m: spec.side_m,
            levels: spec.levels,
        }
    }
}

impl Default for GridSpec {
    fn default() -> Self {
        Self::zhang2011()
    }
}

impl GridSpec {
    /// A spec with cube side `side_m` (metres) and `levels` cells a side, finest first.
    ///
    /// Fails unless the side is finite and positive and the levels are non-empty, each in
    /// `1..=MAX_CELLS_PER_SIDE`, strictly decreasing.
    pub fn new(side_m: f32, levels: Vec<usize>) -> Result<Self, CoreError> {
        if !(side_m.is_finite() && side_m > 0.0) {
            return Err(CoreError::InvalidSpec(format!(
                "cube side must be a positive number of metres, got {side_m}"
            )));
        }
        if levels.is_empty() {
            return Err(CoreError::InvalidSpec(
                "at least one level is needed".into(),
            ));
        }
        for &n in &levels {
            if n == 0 || n > MAX_CELLS_PER_SIDE {
                return Err(CoreError::InvalidSpec(format!(
                    "a level must have 1 to {MAX_CELLS_PER_SIDE} cells a side, got {n}"
                )));
            }
        }
        if levels.windows(2).any(|w| w[1] >= w[0]) {
            return Err(CoreError::InvalidSpec(format!(
                "levels must be strictly decreasing, finest first, got {levels:?}"
            )));
        }
        Ok(Self { side_m, levels })
    }

    /// The paper's grid: a 12 cm cube at 40, 25, 10 and 5 cells a side.
    pub fn zhang2011() -> Self {
        Self {
            side_m: 0.12,
            levels: vec![40, 25, 10, 5],
        }
    }

    /// Side of the cube, metres.
    pub fn side_m(&self) -> f32 {
        self.side_m
    }

    /// Cells a side of every level, finest first.
    pub fn levels(&self) -> &[usize] {
        &self.levels
    }

    /// Number of levels.
    pub fn level_count(&self) -> usize {
        self.levels.len()
    }

    /// Cells a side of the finest level.
    pub fn finest(&self) -> usize {
        self.levels[0]
    }

    /// Cell edge length of level `level` (0 = finest), metres.
    pub fn cell_size_m(&self, level: usize) -> f32 {
        self.side_m / self.levels[level] as f32
    }

    /// Centre of cell `index` of level `level`, in the gripper frame, metres.
    pub fn cell_centre(&self, level: usize, index: [usize; 3]) -> [f32; 3] {
        let n = self.levels[level];
        index.map(|i| cell_centre_1d(self.side_m, n, i))
    }

    /// The cell of level `level` that holds point `p_gripper` (gripper frame, metres), or
    /// `None` when the point lies outside the cube. Points on the cube's faces belong to it.
    pub fn cell_of_point(&self, level: usize, p_gripper: [f32; 3]) -> Option<[usize; 3]> {
        let n = self.levels[level];
        let half = 0.5 * self.side_m;
        let mut out = [0usize; 3];
        for a in 0..3 {
            let t = (p_gripper[a] + half) / self.side_m * n as f32;
            if !(t >= 0.0 && t <= n as f32) {
                return None;
            }
            out[a] = (t as usize).min(n - 1);
        }
        Some(out)
    }
}

/// Centre of cell `i` of `n` along one axis of a cube of side `side_m`, metres.
pub fn cell_centre_1d(side_m: f32, n: usize, i: usize) -> f32 {
    -0.5 * side_m + (i as f32 + 0.5) * side_m / n as f32
}
