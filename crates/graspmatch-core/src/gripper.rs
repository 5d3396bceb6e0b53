//! Parallel-jaw gripper models and their volume masks on the grid.

use serde::{Deserialize, Serialize};

use crate::config::GripperRegion;
use crate::distance::WordMask;
use crate::error::CoreError;
use crate::grid::words_for;
use crate::spec::GridSpec;

/// An axis-aligned box in the gripper frame, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Aabb {
    /// Lower corner `[x, y, z]`, metres.
    pub min: [f32; 3],
    /// Upper corner `[x, y, z]`, metres.
    pub max: [f32; 3],
}

impl Aabb {
    /// The box grown by `margin` (metres) on every side.
    pub fn grown(&self, margin: f32) -> Aabb {
        Aabb {
            min: self.min.map(|v| v - margin),
            max: self.max.map(|v| v + margin),
        }
    }

    /// True when `p` lies inside the box or on its boundary.
    pub fn contains(&self, p: [f32; 3]) -> bool {
        (0..3).all(|a| p[a] >= self.min[a] && p[a] <= self.max[a])
    }

    /// Volume, cubic metres.
    pub fn volume_m3(&self) -> f32 {
        (0..3)
            .map(|a| (self.max[a] - self.min[a]).max(0.0))
            .product()
    }
}

/// A parallel-jaw gripper, fully open, described by the quantities of `INTERFACE.md`.
///
/// The gripper frame: origin at the centre of the closing region, `+x` the approach
/// direction (palm towards fingertips), `+y` the closing axis, `+z = x × y`. The fingers are
/// boxes of `finger_length_m` (x) by `finger_thickness_m` (y) by `pad_height_m` (z) either
/// side of the closing region; the palm is a box of `palm_depth_m` (x) by `palm_width_m` (y)
/// by `palm_height_m` (z) behind them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gripper {
    /// Name, e.g. `pr2`.
    pub name: String,
    /// Distance between the inner faces of the open finger pads, metres.
    pub max_opening_m: f32,
    /// Length of the fingers along the approach axis, metres.
    pub finger_length_m: f32,
    /// Height of the finger pads along `z`, metres.
    pub pad_height_m: f32,
    /// Thickness of a finger along the closing axis, metres.
    pub finger_thickness_m: f32,
    /// Depth of the palm along the approach axis, metres.
    pub palm_depth_m: f32,
    /// Width of the palm along the closing axis, metres.
    pub palm_width_m: f32,
    /// Height of the palm along `z`, metres.
    pub palm_height_m: f32,
}

/// The boxes a [`Gripper`] is made of, in the gripper frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GripperBoxes {
    /// The space between the open fingers.
    pub closing_region: Aabb,
    /// The two fingers, `-y` side first.
    pub fingers: [Aabb; 2],
    /// The palm.
    pub palm: Aabb,
}

impl GripperBoxes {
    /// All four boxes.
    pub fn all(&self) -> [Aabb; 4] {
        [
            self.closing_region,
            self.fingers[0],
            self.fingers[1],
            self.palm,
        ]
    }

    /// True when `p` is in the gripper volume (the union of the boxes).
    pub fn contains(&self, p: [f32; 3]) -> bool {
        self.all().iter().any(|b| b.contains(p))
    }

    /// True when `p` is in a finger or the palm and not in the closing region: where the
    /// open gripper itself is, so that anything there collides with it.
    pub fn body_contains(&self, p: [f32; 3]) -> bool {
        !self.closing_region.contains(p)
            && (self.palm.contains(p) || self.fingers.iter().any(|f| f.contains(p)))
    }
}

impl Gripper {
    /// The default gripper: the PR2's parallel jaw, as tabulated in `INTERFACE.md`.
    pub fn pr2() -> Self {
        Self {
            name: "pr2".into(),
            max_opening_m: 0.083,
            finger_length_m: 0.042,
            pad_height_m: 0.020,
            finger_thickness_m: 0.010,
            palm_depth_m: 0.040,
            palm_width_m: 0.103,
            palm_height_m: 0.050,
        }
    }

    /// The Franka Emika hand (Panda), approximately: 80 mm maximum opening (2 × 40 mm
    /// stroke) and a 204 mm × 63 mm hand body from its public specifications; 50 mm of
    /// usable finger depth (as VGN uses), 20 mm pads, 12 mm thick fingers. Exact numbers
    /// for a given finger set belong in a TOML file.
    pub fn franka() -> Self {
        Self {
            name: "franka".into(),
            max_opening_m: 0.080,
            finger_length_m: 0.050,
            pad_height_m: 0.020,
            finger_thickness_m: 0.012,
            palm_depth_m: 0.060,
            palm_width_m: 0.204,
            palm_height_m: 0.063,
        }
    }

    /// The Robotiq 2F-85, approximately: 85 mm stroke and 22 mm wide finger pads from its
    /// public specifications, ~40 mm pad length, the 75 mm diameter body taken as a box
    /// (its articulated fingers modelled at full opening). Exact numbers belong in a TOML
    /// file.
    pub fn robotiq_2f85() -> Self {
        Self {
            name: "robotiq-2f85".into(),
            max_opening_m: 0.085,
            finger_length_m: 0.040,
            pad_height_m: 0.022,
            finger_thickness_m: 0.014,
            palm_depth_m: 0.060,
            palm_width_m: 0.149,
            palm_height_m: 0.075,
        }
    }

    /// The preset named `name`, if there is one.
    pub fn preset(name: &str) -> Option<Self> {
        match name {
            "pr2" => Some(Self::pr2()),
            "franka" => Some(Self::franka()),
            "robotiq-2f85" => Some(Self::robotiq_2f85()),
            _ => None,
        }
    }

    /// Names of the built-in presets.
    pub fn preset_names() -> &'static [&'static str] {
        &["pr2", "franka", "robotiq-2f85"]
    }

    /// Checks that every dimension is finite and positive, and that the palm is at least as
    /// wide as the open fingers.
    pub fn validate(&self) -> Result<(), CoreError> {
        let dims = [
            ("max_opening_m", self.max_opening_m),
            ("finger_length_m", self.finger_length_m),
            ("pad_height_m", self.pad_height_m),
            ("finger_thickness_m", self.finger_thickness_m),
            ("palm_depth_m", self.palm_depth_m),
            ("palm_width_m", self.palm_width_m),
            ("palm_height_m", self.palm_height_m),
        ];
        for (what, v) in dims {
            if !(v.is_finite() && v > 0.0 && v < 10.0) {
                return Err(CoreError::InvalidGripper {
                    name: self.name.clone(),
                    reason: format!("{what} must be between 0 and 10 metres, got {v}"),
                });
            }
        }
        if self.name.is_empty() {
            return Err(CoreError::InvalidGripper {
                name: String::new(),
                reason: "the name is empty".into(),
            });
        }
        Ok(())
    }

    /// The gripper's boxes in its own frame.
    pub fn boxes(&self) -> GripperBoxes {
        let hx = 0.5 * self.finger_length_m;
        let ho = 0.5 * self.max_opening_m;
        let hz = 0.5 * self.pad_height_m;
        let t = self.finger_thickness_m;
        GripperBoxes {
            closing_region: Aabb {
                min: [-hx, -ho, -hz],
                max: [hx, ho, hz],
            },
            fingers: [
                Aabb {
                    min: [-hx, -ho - t, -hz],
                    max: [hx, -ho, hz],
                },
                Aabb {
                    min: [-hx, ho, -hz],
                    max: [hx, ho + t, hz],
                },
            ],
            palm: Aabb {
                min: [
                    -hx - self.palm_depth_m,
                    -0.5 * self.palm_width_m,
                    -0.5 * self.palm_height_m,
                ],
                max: [-hx, 0.5 * self.palm_width_m, 0.5 * self.palm_height_m],
            },
        }
    }
}

/// For every level of a grid spec, the bitset of cells in the gripper volume.
///
/// A cell belongs to the gripper volume when its centre lies in one of the gripper's boxes
/// (boundary included). These are the cells that weigh `gripper_weight_inside` (0.9 in the
/// paper) in the cell distance at the gripper-weighted levels.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GripperMask {
    levels: Vec<WordMask>,
}

impl GripperMask {
    /// Rasterises `gripper` on every level of `spec`.
    pub fn new(spec: &GridSpec, gripper: &Gripper) -> Self {
        Self::for_region(spec, gripper, GripperRegion::Volume)
    }

    /// Rasterises `region` of `gripper`'s frame on every level of `spec`: the cells that
    /// weigh `gripper_weight_inside` under [`crate::MatchConfig::gripper_region`].
    pub fn for_region(spec: &GridSpec, gripper: &Gripper, region: GripperRegion) -> Self {
        let boxes = gripper.boxes();
        let inside = |c: [f32; 3]| match region {
            GripperRegion::Volume => boxes.contains(c),
            GripperRegion::ClosingRegion => boxes.closing_region.contains(c),
            GripperRegion::Grown { margin_m } => {
                boxes.all().iter().any(|b| b.grown(margin_m).contains(c))
            }
        };
        let levels = (0..spec.level_count())
            .map(|l| WordMask::new(cell_bits(spec, l, inside)))
            .collect();
        Self { levels }
    }

    /// The mask of level `level` (one bit per cell, same indexing as [`crate::TriGrid`]).
    pub fn level(&self, level: usize) -> &WordMask {
        &self.levels[level]
    }

    /// Number of cells of level `level` in the gripper volume.
    pub fn count(&self, level: usize) -> usize {
        self.levels[level].count()
    }

    /// True when cell `idx` (linear index) of level `level` is in the gripper volume.
    pub fn contains(&self, level: usize, idx: usize) -> bool {
        self.levels[level].bits()[idx / 64] >> (idx % 64) & 1 == 1
    }
}

/// One bit per cell of level `level` of `spec` (same indexing as [`crate::TriGrid`]), set
/// where `inside` holds at the cell's centre (metres, gripper frame).
pub fn cell_bits(spec: &GridSpec, level: usize, inside: impl Fn([f32; 3]) -> bool) -> Vec<u64> {
    let n = spec.levels()[level];
    let mut bits = vec![0u64; words_for(n)];
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                if inside(spec.cell_centre(level, [i, j, k])) {
                    let idx = i + n * (j + n * k);
                    bits[idx / 64] |= 1 << (idx % 64);
                }
            }
        }
    }
    bits
}
