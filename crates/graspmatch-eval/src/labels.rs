//! Agreement between the analytic quality metric and the physics trials: a confusion table,
//! the share of grasps held in each quality bin, and the paper's remark that grasps with
//! energy 10 to 20 often succeed, checked.

use std::fmt::Write as _;

use serde::Serialize;

use crate::metrics::{Scored, roc_auc};

/// The confusion table of the metric against physics, as Markdown (four lines).
pub fn confusion_table(c: &Confusion) -> String {
    format!(
        "| metric \\ physics | held | dropped |\n|---|---:|---:|\n| good (energy ≤ 10) | {} | {} |\n| bad (energy > 10) | {} | {} |\n",
        c.good_held, c.good_dropped, c.bad_held, c.bad_dropped
    )
}

/// One grasp with both labels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LabelPair {
    /// Index of the grasp's object.
    pub object: u32,
    /// The quality metric (energy; −1 colliding).
    pub quality: f32,
    /// The share of physics trials that held, in [0, 1].
    pub success: f32,
}

impl LabelPair {
    /// The metric's verdict: energy in [0, 10].
    pub fn metric_good(&self) -> bool {
        (0.0..=10.0).contains(&self.quality)
    }

    /// The physics verdict: more than half the trials held (the rule that makes a share
    /// label "good" everywhere else).
    pub fn held(&self) -> bool {
        self.success > 0.5
    }
}

/// The two verdicts against each other, non-colliding grasps only.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
pub struct Confusion {
    /// Metric good, physics held.
    pub good_held: usize,
    /// Metric good, physics dropped.
    pub good_dropped: usize,
    /// Metric bad, physics held.
    pub bad_held: usize,
    /// Metric bad, physics dropped.
    pub bad_dropped: usize,
}

impl Confusion {
    /// Grasps counted.
    pub fn total(&self) -> usize {
        self.good_held + self.good_dropped + self.bad_held + self.bad_dropped
    }

    /// Share of grasps on which the verdicts agree.
    pub fn agreement(&self) -> f64 {
        (self.good_held + self.bad_dropped) as f64 / self.total().max(1) as f64
    }

    /// Cohen's kappa: agreement beyond what the two verdicts' rates give by chance.
    pub fn kappa(&self) -> f64 {
        let n = self.total().max(1) as f64;
        let po = self.agreement();
        let metric_good = (self.good_held + self.good_dropped) as f64 / n;
        let held = (self.good_held + self.bad_held) as f64 / n;
        let pe = metric_good * held + (1.0 - metric_good) * (1.0 - held);
        if (1.0 - pe).abs() < 1e-12 {
            0.0
        } else {
            (po - pe) / (1.0 - pe)
        }
    }
}

/// The grasps of one quality bin.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct QualityBin {
    /// Lowest energy of the bin (inclusive).
    pub lo: f32,
    /// Highest energy of the bin (exclusive, but for the last bin).
    pub hi: f32,
    /// Grasps in the bin.
    pub count: usize,
    /// Mean share of trials held.
    pub mean_success: f64,
    /// Share of grasps held (more than half the trials).
    pub held_share: f64,
}

/// The metric against physics over a set of grasps.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Agreement {
    /// Grasps in all.
    pub grasps: usize,
    /// Colliding grasps (energy −1): never simulated, label 0.
    pub colliding: usize,
    /// The verdicts against each other.
    pub confusion: Confusion,
    /// Share held per quality bin.
    pub bins: Vec<QualityBin>,
    /// ROC AUC of the metric (lower energy = better) at predicting which grasps held.
    pub metric_auc: Option<f64>,
    /// Share held with energy in [0, 10), [10, 20) and [20, 100].
    pub held_below_10: f64,
    /// See `held_below_10`.
    pub held_10_to_20: f64,
    /// See `held_below_10`.
    pub held_above_20: f64,
}

/// Edges of the quality bins, energy.
pub const BIN_EDGES: [f32; 9] = [0.0, 5.0, 10.0, 15.0, 20.0, 30.0, 50.0, 75.0, 100.0];

fn share_held(pairs: &[&LabelPair]) -> f64 {
    pairs.iter().filter(|p| p.held()).count() as f64 / pairs.len().max(1) as f64
}

/// The agreement figures of `pairs`.
pub fn agreement(pairs: &[LabelPair]) -> Agreement {
    let free: Vec<&LabelPair> = pairs.iter().filter(|p| p.quality >= 0.0).collect();
    let mut confusion = Confusion::default();
    for p in &free {
        match (p.metric_good(), p.held()) {
            (true, true) => confusion.good_held += 1,
            (true, false) => confusion.good_dropped += 1,
            (false, true) => confusion.bad_held += 1,
            (false, false) => confusion.bad_dropped += 1,
        }
    }
    let bins = BIN_EDGES
        .windows(2)
        .enumerate()
        .map(|(i, w)| {
            let last = i + 2 == BIN_EDGES.len();
            let inside: Vec<&LabelPair> = free
                .iter()
                .copied()
                .filter(|p| p.quality >= w[0] && (p.quality < w[1] || (last && p.quality <= w[1])))
                .collect();
            QualityBin {
                lo: w[0],
                hi: w[1],
                count: inside.len(),
                mean_success: inside.iter().map(|p| p.success as f64).sum::<f64>()
                    / inside.len().max(1) as f64,
                held_share: share_held(&inside),
            }
        })
        .collect();
    let scored: Vec<Scored> = free
        .iter()
        .map(|p| Scored {
            score: 1.0 - (p.quality as f64 / 100.0),
            good: p.held(),
            quality: p.quality,
        })
        .collect();
    let range = |lo: f32, hi: f32| -> Vec<&LabelPair> {
        free.iter()
            .copied()
            .filter(|p| p.quality >= lo && p.quality < hi)
            .collect()
    };
    Agreement {
        grasps: pairs.len(),
        colliding: pairs.len() - free.len(),
        confusion,
        bins,
        metric_auc: roc_auc(&scored),
        held_below_10: share_held(&range(0.0, 10.0)),
        held_10_to_20: share_held(&range(10.0, 20.0)),
        held_above_20: share_held(&range(20.0, f32::INFINITY)),
    }
}

fn pct(x: f64) -> String {
    format!("{:.1}%", 100.0 * x)
}

/// A Markdown summary of `a` (`title` as its heading).
pub fn markdown(title: &str, a: &Agreement) -> String {
    let c = &a.confusion;
    let mut s = String::new();
    let _ = writeln!(s, "## {title}\n");
    let _ = writeln!(
        s,
        "{} grasps: {} colliding (never simulated), {} tried in physics. A grasp is *held* when more than half its trials held.\n",
        a.grasps,
        a.colliding,
        c.total()
    );
    let _ = writeln!(s, "{}", confusion_table(c));
    let _ = writeln!(
        s,
        "Agreement {}, Cohen's kappa {:.2}; the metric's ROC AUC at predicting a hold {}.\n",
        pct(c.agreement()),
        c.kappa(),
        a.metric_auc
            .map_or_else(|| "n/a".to_string(), |v| format!("{v:.3}"))
    );
    let _ = writeln!(s, "| energy | grasps | held | mean share of trials held |");
    let _ = writeln!(s, "|---|---:|---:|---:|");
    for b in &a.bins {
        let _ = writeln!(
            s,
            "| {:.0}–{:.0} | {} | {} | {} |",
            b.lo,
            b.hi,
            b.count,
            pct(b.held_share),
            pct(b.mean_success)
        );
    }
    let verdict = if a.held_10_to_20 >= 0.5 {
        "holds: most of them succeed"
    } else if a.held_10_to_20 >= 0.25 {
        "holds in part: a sizeable share succeeds"
    } else {
        "does not hold here: few succeed"
    };
    let _ = writeln!(
        s,
        "\nThe paper's remark that grasps of energy 10–20 often succeed {verdict} ({} held, against {} below 10 and {} above 20).",
        pct(a.held_10_to_20),
        pct(a.held_below_10),
        pct(a.held_above_20)
    );
    s
}
