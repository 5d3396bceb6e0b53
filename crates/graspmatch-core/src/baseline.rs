//! A baseline scorer with no database: a score from what the query grid shows inside and
//! around the gripper, as a geometric check would. Every experiment reports it beside the
//! graspable feature score, so that what matching adds is visible.
//!
//! The score, in [0, 1]:
//! - 0 when an occupied cell lies in a finger or the palm (the open gripper would collide);
//! - otherwise `fill · span`, where `fill` is the occupied share of the closing region's
//!   cells over 20 % (clamped to 1: something to hold), and `span` is 1 when the occupied
//!   cells of the closing region leave at least one free cell between them and each finger
//!   (the object fits the opening), else 0.5;
//! - pulled towards 0.5 by the share of closing-region cells that are unknown (what the
//!   sensor did not see counts as neither good nor bad).

use crate::{Cell, GridSpec, Gripper, TriGrid};

/// The cells the baseline looks at, computed once per grid spec and gripper.
#[derive(Debug, Clone)]
pub struct Baseline {
    closing: Vec<(usize, f32)>,
    body: Vec<usize>,
    half_opening: f32,
    cell: f32,
}

impl Baseline {
    /// The baseline for `gripper` on the finest level of `spec`.
    pub fn new(spec: &GridSpec, gripper: &Gripper) -> Self {
        let n = spec.finest();
        let b = gripper.boxes();
        let (mut closing, mut body) = (Vec::new(), Vec::new());
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let c = spec.cell_centre(0, [i, j, k]);
                    let idx = i + n * (j + n * k);
                    if b.closing_region.contains(c) {
                        closing.push((idx, c[1]));
                    } else if b.body_contains(c) {
                        body.push(idx);
                    }
                }
            }
        }
        Self {
            closing,
            body,
            half_opening: 0.5 * gripper.max_opening_m,
            cell: spec.cell_size_m(0),
        }
    }

    /// The baseline score of `grid` (finest level).
    pub fn score(&self, grid: &TriGrid) -> f64 {
        if self
            .body
            .iter()
            .any(|&i| grid.get_linear(i) == Cell::Occupied)
        {
            return 0.0;
        }
        let (mut occ, mut unknown) = (0usize, 0usize);
        let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
        for &(i, y) in &self.closing {
            match grid.get_linear(i) {
                Cell::Occupied => {
                    occ += 1;
                    lo = lo.min(y);
                    hi = hi.max(y);
                }
                Cell::Unknown => unknown += 1,
                Cell::Empty => {}
            }
        }
        let total = self.closing.len().max(1) as f64;
        let fill = (occ as f64 / total / 0.2).min(1.0);
        let fits =
            occ > 0 && lo > -self.half_opening + self.cell && hi < self.half_opening - self.cell;
        let s = fill * if fits { 1.0 } else { 0.5 };
        let seen = 1.0 - unknown as f64 / total;
        0.5 + (s - 0.5) * seen
    }
}

/// The hybrid score: the mean of the graspable feature score and the baseline's, in [0, 1].
///
/// The two fail in different places (matching on objects unlike the database's, the
/// baseline where the local geometry misleads), and their mean ranks grasps better than
/// either on the YCB experiments (README). The equal weights are fixed, not fitted.
pub fn hybrid_score(matching: f64, baseline: f64) -> f64 {
    (0.5 * (matching + baseline)).clamp(0.0, 1.0)
}
