//! The neighbour weights (paper eq. 3) and the graspable feature score (eq. 4, 5).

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
