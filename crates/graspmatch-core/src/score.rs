//! The neighbour weights (paper eq. 3, and a sharper kernel) and the graspable feature
//! score (eq. 4, 5).

use serde::{Deserialize, Serialize};

/// How a neighbour's distance becomes its weight in the score. The paper calls its own
/// choice "somewhat arbitrary" and leaves other functions to future work.
///
/// In TOML (a field of [`crate::MatchConfig`]):
///
/// ```toml
/// [neighbour_weight]
/// kind = "exponential"   # or "paper"
/// scale = 2.0
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case", tag = "kind", deny_unknown_fields)]
pub enum NeighbourWeight {
    /// The paper's eq. 3, relative to the pool's spread: see [`neighbour_weights`].
    #[default]
    Paper,
    /// `w = exp(−(d − dmin) / scale)`: a neighbour `scale` farther than the nearest (in
    /// the units of the total distance `d`, about a mismatching finest cell inside the
    /// gripper) weighs 1/e of it, however far the pool's farthest is. Sharp scales suit
    /// dense databases, in which a grasp's near duplicates decide its label.
    Exponential {
        /// Distance over which the weight falls by a factor e; finite and > 0.
        scale: f64,
    },
}

impl NeighbourWeight {
    /// The weight of each neighbour of a pool from its distance (same order). The nearest
    /// weighs 1; no weight is negative or above 1.
    pub fn weights(self, distances: &[f64]) -> Vec<f64> {
        match self {
            NeighbourWeight::Paper => neighbour_weights(distances),
            NeighbourWeight::Exponential { scale } => {
                let dmin = distances.iter().copied().fold(f64::INFINITY, f64::min);
                distances
                    .iter()
                    .map(|&d| (-(d - dmin) / scale).exp())
                    .collect()
            }
        }
    }
}

/// Weight of each neighbour from its distance: `w = (1 - (d - dmin) / (dmax - dmin))²`,
/// where `dmin` and `dmax` are the smallest and largest distance in the pool.
///
/// When every distance is the same (`dmax = dmin`, including a pool of one) every neighbour
/// weighs 1: none is nearer than another. The farthest neighbour of a pool with distinct
/// distances weighs 0, the nearest 1.
pub fn neighbour_weights(distances: &[f64]) -> Vec<f64> {
    let dmin = distances.iter().copied().fold(f64::INFINITY, f64::min);
    let dmax = distances.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if dmax.partial_cmp(&dmin) != Some(std::cmp::Ordering::Greater) {
        return vec![1.0; distances.len()];
    }
    let span = dmax - dmin;
    distances
        .iter()
        .map(|&d| {
            let t = 1.0 - (d - dmin) / span;
            t * t
        })
        .collect()
}

/// The graspable feature score `S = Σ q w / Σ w` of a pool of neighbours given as
/// `(weight, label)` pairs, labels being success probabilities in [0, 1] (1 for a good
/// grasp, 0 for a bad one). `None` for an empty pool or one whose weights sum to zero.
pub fn graspable_score(weighted_labels: impl IntoIterator<Item = (f64, f64)>) -> Option<f64> {
    let (mut num, mut den) = (0.0, 0.0);
    for (w, q) in weighted_labels {
        num += w * q;
        den += w;
    }
    (den > 0.0).then(|| (num / den).clamp(0.0, 1.0))
}
