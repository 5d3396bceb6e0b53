//! Accuracy figures of scored grasps: ROC AUC, average precision, the paper's "percentage
//! above threshold" curves, and false positives / negatives at chosen thresholds.

use serde::{Deserialize, Serialize};

/// One scored grasp of an experiment.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Scored {
    /// The graspable feature score in [0, 1] (or the baseline's).
    pub score: f64,
    /// The label: a good grasp (quality 0 to 10).
    pub good: bool,
    /// The quality metric (energy; −1 colliding).
    pub quality: f32,
}

/// The 95 % Wilson score interval of a share of `successes` in `n` trials: the shares `p`
/// whose normal approximation puts the observed share within 1.96 standard deviations
/// (`|k/n - p| ≤ z √(p(1-p)/n)`). Unlike `k/n ± z √(k/n (1 - k/n)/n)` it stays in [0, 1]
/// and is not empty at 0 or n successes: what a benchmark's top-1 on 65 scenes is worth.
/// `None` when `n` is 0 or `successes` exceeds it.
pub fn wilson_interval(successes: usize, n: usize) -> Option<(f64, f64)> {
    if n == 0 || successes > n {
        return None;
    }
    const Z: f64 = 1.959_963_984_540_054;
    let (k, n) = (successes as f64, n as f64);
    let p = k / n;
    let z2 = Z * Z;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = Z / (1.0 + z2 / n) * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    // At 0 or n successes one end is the share itself; rounding must not move it past.
    Some(((centre - half).clamp(0.0, p), (centre + half).clamp(p, 1.0)))
}

/// Area under the ROC curve of `score` separating good from bad: the probability that a
/// random good grasp scores above a random bad one, ties counting one half (the
/// Mann–Whitney statistic). `None` without both classes.
pub fn roc_auc(samples: &[Scored]) -> Option<f64> {
    let mut v: Vec<(f64, bool)> = samples.iter().map(|s| (s.score, s.good)).collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    let pos = v.iter().filter(|x| x.1).count() as f64;
    let neg = v.len() as f64 - pos;
    if pos == 0.0 || neg == 0.0 {
        return None;
    }
    // Sum of the (average) ranks of the positives.
    let mut rank_sum = 0.0;
    let mut i = 0;
    while i < v.len() {
        let mut j = i;
        while j < v.len() && v[j].0 == v[i].0 {
            j += 1;
        }
        let avg_rank = (i + j + 1) as f64 / 2.0; // ranks i+1 ..= j
        rank_sum += avg_rank * v[i..j].iter().filter(|x| x.1).count() as f64;
        i = j;
    }
    Some((rank_sum - pos * (pos + 1.0) / 2.0) / (pos * neg))
}

/// Average precision of ranking by score (good = relevant), ties broken pessimistically
/// (bad first). `None` without a good grasp.
pub fn average_precision(samples: &[Scored]) -> Option<f64> {
    let mut v: Vec<(f64, bool)> = samples.iter().map(|s| (s.score, s.good)).collect();
    v.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    let pos = v.iter().filter(|x| x.1).count();
    if pos == 0 {
        return None;
    }
    let (mut hits, mut sum) = (0usize, 0.0);
    for (k, &(_, good)) in v.iter().enumerate() {
        if good {
            hits += 1;
            sum += hits as f64 / (k + 1) as f64;
        }
    }
    Some(sum / pos as f64)
}

/// Errors at one threshold: grasps kept are those scoring at least the threshold.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ThresholdRow {
    /// The threshold.
    pub threshold: f64,
    /// Share of bad grasps kept (false positives), in [0, 1].
    pub false_positive_rate: f64,
    /// Share of good grasps discarded (false negatives), in [0, 1].
    pub false_negative_rate: f64,
}

/// The row at `threshold`.
pub fn at_threshold(samples: &[Scored], threshold: f64) -> ThresholdRow {
    let (mut good, mut bad, mut fp, mut fneg) = (0usize, 0usize, 0usize, 0usize);
    for s in samples {
        if s.good {
            good += 1;
            fneg += (s.score < threshold) as usize;
        } else {
            bad += 1;
            fp += (s.score >= threshold) as usize;
        }
    }
    ThresholdRow {
        threshold,
        false_positive_rate: fp as f64 / bad.max(1) as f64,
        false_negative_rate: fneg as f64 / good.max(1) as f64,
    }
}

/// The paper's curves: for thresholds 0, 0.01, ..., 1, the share of bad and of good grasps
/// scoring at least the threshold, `(threshold, bad share, good share)`.
pub fn above_threshold_curves(samples: &[Scored]) -> Vec<(f64, f64, f64)> {
    (0..=100)
        .map(|i| {
            let t = i as f64 / 100.0;
            let r = at_threshold(samples, t);
            (t, r.false_positive_rate, 1.0 - r.false_negative_rate)
        })
        .collect()
}

/// Every figure of one set of scored grasps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Grasps scored.
    pub grasps: usize,
    /// Of which good.
    pub good: usize,
    /// ROC AUC (`None` without both classes).
    pub roc_auc: Option<f64>,
    /// Average precision.
    pub average_precision: Option<f64>,
    /// Errors at 0.5, 0.7 and 0.9.
    pub thresholds: Vec<ThresholdRow>,
}

/// The summary of `samples`.
pub fn summarise(samples: &[Scored]) -> Summary {
    Summary {
        grasps: samples.len(),
        good: samples.iter().filter(|s| s.good).count(),
        roc_auc: roc_auc(samples),
        average_precision: average_precision(samples),
        thresholds: [0.5, 0.7, 0.9]
            .iter()
            .map(|&t| at_threshold(samples, t))
            .collect(),
    }
}
