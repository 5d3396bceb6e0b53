//! Matching parameters, with the paper's values as the preset `zhang2011`.
//!
//! A configuration can be written as TOML (the binary reads it; this crate only derives
//! `serde`). Every field has the paper's value as its default, so a file may set only what
//! it changes:
//!
//! ```toml
//! side_m = 0.12
//! gripper_weight_inside = 0.9
//! gripper_weight_outside = 0.1
//! gripper_region = { kind = "volume" }  # or "closing_region", or "grown" with margin_m
//! limit_applies_to = "level_distance"   # or "running_distance"
//! rank_by = "running_distance"          # or "level_distance"
//!
//! [[levels]]      # finest first (any order is accepted and sorted)
//! cells = 40
//! weight = 0.681
//! keep = 100
//! limit = 1000.0
//! gripper_weighted = true
//! # ... one table per level
//! ```

use serde::{Deserialize, Serialize};

use crate::error::CoreError;
use crate::score::NeighbourWeight;
use crate::spec::GridSpec;

/// The parameters of one resolution level.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LevelParams {
    /// Cells a side.
    pub cells: usize,
    /// Weight `w_j` of this level's cell distance in the total distance `d = Σ w_j b_j`.
    pub weight: f64,
    /// How many candidates survive pruning at this level; at the finest level this is the
    /// size of the final neighbour pool (100 in the paper).
    pub keep: usize,
    /// Candidates whose distance exceeds this at this level are dropped (see
    /// [`LimitTarget`] for which distance).
    pub limit: f64,
    /// Whether cells in the gripper volume weigh `gripper_weight_inside` and the others
    /// `gripper_weight_outside` (the paper: the two finest levels); otherwise every cell
    /// weighs 1.
    pub gripper_weighted: bool,
}

/// Which distance a level's `limit` bounds. The paper does not say; see `docs/matching.md`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum LimitTarget {
    /// The level's own cell distance `b_j` (the default: the paper's limits 9 and 27 could
    /// never bind on the running distance at the coarse levels, whose weights are 0.010 and
    /// 0.043).
    #[default]
    LevelDistance,
    /// The running total `Σ w_i b_i` over the levels matched so far.
    RunningDistance,
}

/// Which distance orders the candidates when a level keeps its best `keep`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum RankBy {
    /// The running total `Σ w_i b_i` over the levels matched so far (the default: at the
    /// finest level it is the full distance `d` that the neighbour weights use).
    #[default]
    RunningDistance,
    /// The level's own cell distance `b_j`.
    LevelDistance,
}

/// Everything the matcher needs besides the database and the gripper.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MatchConfig {
    /// Side of the grid cube, metres.
    pub side_m: f32,
    /// The levels, finest first.
    pub levels: Vec<LevelParams>,
    /// Weight of a mismatching cell inside the gripper volume (gripper-weighted levels).
    pub gripper_weight_inside: f64,
    /// Weight of a mismatching cell outside the gripper volume (gripper-weighted levels).
    pub gripper_weight_outside: f64,
    /// Which cells weigh `gripper_weight_inside`: the gripper volume (the paper), or
    /// another region of the gripper frame (`db calibrate --tune` chooses among them on
    /// training objects).
    pub gripper_region: GripperRegion,
    /// Which distance the per-level limits bound.
    pub limit_applies_to: LimitTarget,
    /// Which distance ranks the candidates at each level.
    pub rank_by: RankBy,
    /// Score given when the query is all unknown or nothing is within the limits.
    pub fallback_score: f64,
    /// Which symmetric copies of the query are matched too, each entry at the nearest of
    /// its distances to them. Off in the paper's preset.
    pub symmetry: Symmetry,
    /// How a neighbour's distance becomes its weight in the score (the paper's eq. 3 by
    /// default).
    pub neighbour_weight: NeighbourWeight,
    /// Score 0 without matching ([`crate::Status::Collides`]) a query with occupied finest
    /// cells (`collision_veto_cells` of them) in a finger or the palm: the open gripper would
    /// hit what was seen. The
    /// paper suggests it ("some such grasps can be filtered out based on obvious
    /// collisions between the hand geometry and known points") but did not match so: off
    /// in its presets, on in the `relaxed` ones.
    pub collision_veto: bool,
    /// How many occupied finest cells in a finger or the palm the veto needs (at least 1).
    /// The default, 4, lets a few cells of sensor noise at a surface the palm or a pad
    /// nearly touches pass: on YCB single views it scores better than 1 (closing region
    /// seen 0.857 -> 0.867) and ideal grids are unchanged (docs/experiments.md).
    pub collision_veto_cells: u32,
}

/// The region of the gripper frame whose cells weigh `gripper_weight_inside` in the cell
/// distance (at the gripper-weighted levels); the others weigh `gripper_weight_outside`.
///
/// In TOML: `gripper_region = { kind = "grown", margin_m = 0.01 }`, or `kind = "volume"` or
/// `"closing_region"`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case", tag = "kind", deny_unknown_fields)]
pub enum GripperRegion {
    /// The gripper volume: closing region, fingers and palm (the paper).
    #[default]
    Volume,
    /// The space between the open finger pads only: what the fingers close on.
    ClosingRegion,
    /// The gripper volume grown by a margin on every side: the surface just outside the
    /// fingers and palm (how far the object reaches past them) weighs as much as inside.
    Grown {
        /// The margin, metres, in [0, 0.05].
        margin_m: f32,
    },
}

impl GripperRegion {
    /// A short name for reports: `volume`, `closing-region`, `grown-10mm`.
    pub fn label(self) -> String {
        match self {
            GripperRegion::Volume => "volume".into(),
            GripperRegion::ClosingRegion => "closing-region".into(),
            GripperRegion::Grown { margin_m } => format!("grown-{:.0}mm", margin_m * 1000.0),
        }
    }
}

/// Symmetric copies of a query that match the same database grasps.
///
/// A parallel-jaw grasp has two frames, a half turn about the approach axis apart (the
/// fingers swapped); the database holds each grasp in one of them. Mirroring a grasp
/// across the plane of its closing and approach axes, or across the plane of its approach
/// and pad axes, gives the mirror-image grasp of the mirror-image object, which the quality
/// metric and rigid-body physics judge the same. Matching the copies multiplies the
/// neighbours that can vote by 2 or 4, at as many times the matching cost.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Symmetry {
    /// The query as given (the paper).
    #[default]
    None,
    /// The query and its half turn about the approach axis (2 matches).
    HalfTurn,
    /// The query, its half turn and its two mirror images (4 matches).
    HalfTurnAndMirrors,
}

impl Symmetry {
    /// The `(flip_y, flip_z)` of each copy matched, the query itself first.
    pub fn flips(self) -> &'static [(bool, bool)] {
        match self {
            Symmetry::None => &[(false, false)],
            Symmetry::HalfTurn => &[(false, false), (true, true)],
            Symmetry::HalfTurnAndMirrors => {
                &[(false, false), (true, true), (true, false), (false, true)]
            }
        }
    }
}

/// The preset the commands use when none is named and the database records none: the
/// setting that measures best on objects the database never held (README, "New objects").
/// The paper's is one flag away (`--preset zhang2011`).
pub const DEFAULT_PRESET: &str = "relaxed-symmetric";

/// The paper's parameters: fields a parameter file leaves unset keep the paper's values.
impl Default for MatchConfig {
    fn default() -> Self {
        Self::zhang2011()
    }
}

impl MatchConfig {
    /// The paper's parameters: a 12 cm cube at 40/25/10/5 cells, level weights
    /// 0.681/0.266/0.043/0.010, keep 100/1000/2000/4000, limits 1000/250/27/9 (finest
    /// first), gripper weights 0.9/0.1 at the two finest levels.
    pub fn zhang2011() -> Self {
        let lv = |cells, weight, keep, limit, gripper_weighted| LevelParams {
            cells,
            weight,
            keep,
            limit,
            gripper_weighted,
        };
        Self {
            side_m: 0.12,
            levels: vec![
                lv(40, 0.681, 100, 1000.0, true),
                lv(25, 0.266, 1000, 250.0, true),
                lv(10, 0.043, 2000, 27.0, false),
                lv(5, 0.010, 4000, 9.0, false),
            ],
            gripper_weight_inside: 0.9,
            gripper_weight_outside: 0.1,
            gripper_region: GripperRegion::Volume,
            limit_applies_to: LimitTarget::LevelDistance,
            rank_by: RankBy::RunningDistance,
            fallback_score: 0.5,
            symmetry: Symmetry::None,
            neighbour_weight: NeighbourWeight::Paper,
            collision_veto: false,
            collision_veto_cells: 4,
        }
    }

    /// The paper's parameters on a 20 cm cube, the reading under which its "5 mm to 40 mm"
    /// cells are right (0.2 m / 40 = 5 mm, 0.2 m / 5 = 40 mm).
    pub fn zhang2011_20cm() -> Self {
        Self {
            side_m: 0.2,
            ..Self::zhang2011()
        }
    }

    /// The paper's grid and schedule with every limit 8 times looser and a final pool of
    /// 20: measured on the YCB databases graspmatch builds (a few hundred sampled grasps per
    /// object, far less clustered than the paper's planner output), the paper's limits
    /// leave most queries with no match at all; these keep nearly every query matched and
    /// score best (README, "Experiments"). With the collision veto, which the paper
    /// suggests: a query whose open gripper hits an occupied cell scores 0.
    pub fn relaxed() -> Self {
        let mut c = Self::zhang2011();
        for l in &mut c.levels {
            l.limit *= 8.0;
        }
        c.levels[0].keep = 20;
        c.collision_veto = true;
        c
    }

    /// [`relaxed`](Self::relaxed), matching each query's half turn and two mirror images
    /// too ([`Symmetry::HalfTurnAndMirrors`]), with twice the keep counts at the coarse
    /// levels (which the four copies share): the most accurate setting measured on the YCB
    /// experiments (README), at about twice the matching cost of `relaxed`.
    pub fn relaxed_symmetric() -> Self {
        let mut c = Self {
            symmetry: Symmetry::HalfTurnAndMirrors,
            ..Self::relaxed()
        };
        for l in &mut c.levels[1..] {
            l.keep *= 2;
        }
        c
    }

    /// [`relaxed_symmetric`](Self::relaxed_symmetric) with a sharp neighbour weight,
    /// [`NeighbourWeight::Exponential`] of scale 2.5: a neighbour 2.5 farther than the nearest
    /// (about three mismatching finest cells in the gripper) weighs 1/e of it. For dense,
    /// planner-style databases (`build-db --refine-steps`), whose grasps have near
    /// duplicates that decide their label; on sampled databases the paper's weight is
    /// better on single views and better calibrated at 0.9 (docs/experiments.md).
    pub fn relaxed_symmetric_sharp() -> Self {
        Self {
            neighbour_weight: NeighbourWeight::Exponential { scale: 2.5 },
            ..Self::relaxed_symmetric()
        }
    }

    /// The preset named `name` (`zhang2011`, `zhang2011-20cm`, `relaxed`,
    /// `relaxed-symmetric`, `relaxed-symmetric-sharp`).
    pub fn preset(name: &str) -> Option<Self> {
        match name {
            "zhang2011" => Some(Self::zhang2011()),
            "zhang2011-20cm" => Some(Self::zhang2011_20cm()),
            "relaxed" => Some(Self::relaxed()),
            "relaxed-symmetric" => Some(Self::relaxed_symmetric()),
            "relaxed-symmetric-sharp" => Some(Self::relaxed_symmetric_sharp()),
            _ => None,
        }
    }

    /// Names of the presets.
    pub fn preset_names() -> &'static [&'static str] {
        &[
            "zhang2011",
            "zhang2011-20cm",
            "relaxed",
            "relaxed-symmetric",
            "relaxed-symmetric-sharp",
        ]
    }

    /// Checks every value and sorts the levels finest first.
    pub fn validated(mut self) -> Result<Self, CoreError> {
        let bad = |m: String| Err(CoreError::InvalidParams(m));
        self.levels.sort_by_key(|l| std::cmp::Reverse(l.cells));
        for l in &self.levels {
            if !(l.weight.is_finite() && l.weight >= 0.0) {
                return bad(format!(
                    "level {}: weight must be >= 0, got {}",
                    l.cells, l.weight
                ));
            }
            if l.keep == 0 {
                return bad(format!("level {}: keep must be at least 1", l.cells));
            }
            if l.limit.is_nan() || l.limit < 0.0 {
                return bad(format!(
                    "level {}: limit must be >= 0, got {}",
                    l.cells, l.limit
                ));
            }
        }
        for (what, v) in [
            ("gripper_weight_inside", self.gripper_weight_inside),
            ("gripper_weight_outside", self.gripper_weight_outside),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(format!("{what} must be >= 0, got {v}"));
            }
        }
        if let GripperRegion::Grown { margin_m } = self.gripper_region
            && !(margin_m.is_finite() && (0.0..=0.05).contains(&margin_m))
        {
            return bad(format!(
                "gripper_region: margin_m must be in [0, 0.05] metres, got {margin_m}"
            ));
        }
        if self.collision_veto_cells == 0 {
            return bad("collision_veto_cells must be at least 1".into());
        }
        if let NeighbourWeight::Exponential { scale } = self.neighbour_weight
            && !(scale.is_finite() && scale > 0.0)
        {
            return bad(format!(
                "neighbour_weight: scale must be finite and > 0, got {scale}"
            ));
        }
        if !(0.0..=1.0).contains(&self.fallback_score) {
            return bad(format!(
                "fallback_score must be in [0, 1], got {}",
                self.fallback_score
            ));
        }
        self.spec()?;
        Ok(self)
    }

    /// The grid spec these parameters describe.
    pub fn spec(&self) -> Result<GridSpec, CoreError> {
        GridSpec::new(self.side_m, self.levels.iter().map(|l| l.cells).collect())
    }

    /// Size of the final neighbour pool (the finest level's `keep`).
    pub fn neighbours(&self) -> usize {
        self.levels.first().map_or(0, |l| l.keep)
    }
}
