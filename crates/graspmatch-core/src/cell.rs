//! The three states of a voxel.

use serde::{Deserialize, Serialize};

/// The state of one voxel of a grasp grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Cell {
    /// Never observed: occluded, outside the view, or inside an object. Matches anything.
    Unknown,
    /// Observed free space: a sensor ray passed through it (or, in a database grid, it lies
    /// outside every object).
    Empty,
    /// A surface (or, in a database grid, the object's inside) is there.
    Occupied,
}

impl Cell {
    /// True for [`Cell::Empty`] and [`Cell::Occupied`].
    pub fn is_known(self) -> bool {
        self != Cell::Unknown
    }
}
