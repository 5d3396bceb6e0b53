//! What the probability of the grasps a planner *returns* is worth.
//!
//! A calibration's probability is fitted on grasps drawn at random among a scene's
//! candidates, and is reliable for those (`experiment generalisation`). A planner returns
//! the best of hundreds, and the best of many noisy estimates is an optimistic one: on the
//! planning benchmark, first grasps the screen scored 0.8-0.9 held in half their scenes
//! (docs/planning.md, "What the first grasp's score is worth"). A [`SelectionMap`] is a
//! monotone map from that probability to the chance that a grasp selected by it holds,
//! `σ(bias + slope · logit(p))`, fitted on the first grasps of the calibration objects' own
//! plans (`db calibrate`). Monotone, it leaves every ranking as it was; it changes the
//! score a planner reports and what a least score means.

use serde::{Deserialize, Serialize};

use crate::calibration::sigmoid;
use crate::error::CoreError;

/// Probabilities are kept this far inside (0, 1) before their logit is taken.
const EDGE: f64 = 1e-9;

/// A monotone map of a model's probability to the chance that a grasp a planner selected
/// by it holds: `σ(bias + slope · logit(p))`, `slope > 0`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SelectionMap {
    /// The intercept, in logits.
    pub bias: f64,
    /// The factor of the probability's logit (positive: the map is increasing).
    pub slope: f64,
    /// Selected grasps it was fitted on.
    pub fitted_on: usize,
}

fn logit(p: f64) -> f64 {
    let p = p.clamp(EDGE, 1.0 - EDGE);
    (p / (1.0 - p)).ln()
}

impl SelectionMap {
    /// The map that changes nothing.
    pub const IDENTITY: SelectionMap = SelectionMap {
        bias: 0.0,
        slope: 1.0,
        fitted_on: 0,
    };

    /// Checks that the map is finite and increasing.
    pub fn validated(self) -> Result<Self, CoreError> {
        if !self.bias.is_finite() || !self.slope.is_finite() || self.slope <= 0.0 {
            return Err(CoreError::InvalidCalibration(format!(
                "a selection map needs a finite bias and a finite positive slope (got {} and {})",
                self.bias, self.slope
            )));
        }
        Ok(self)
    }

    /// The chance that a grasp selected with probability `p` holds, in [0, 1] (0 and 1 map
    /// to themselves).
    pub fn apply(&self, p: f64) -> f64 {
        if p <= 0.0 {
            return 0.0;
        }
        if p >= 1.0 {
            return 1.0;
        }
        sigmoid(self.bias + self.slope * logit(p))
    }

    /// The probability `p` whose [`Self::apply`] is `q` (0 and 1 map to themselves): what a
    /// least score on the selected grasps' scale is on the model's.
    pub fn inverse(&self, q: f64) -> f64 {
        if q <= 0.0 {
            return 0.0;
        }
        if q >= 1.0 {
            return 1.0;
        }
        sigmoid((logit(q) - self.bias) / self.slope)
    }

    /// Fits the map on `(probability, held)` pairs of selected grasps: the logistic
    /// regression of `held` on `logit(p)`, by Newton's method, with a penalty of `ridge`
    /// on the distance from [`Self::IDENTITY`] (`½·ridge·(bias² + (slope − 1)²)`), which
    /// keeps a fit on few grasps near the model it corrects. Fails on fewer than 10 pairs,
    /// a single outcome, or a fit that is not increasing.
    pub fn fit(pairs: &[(f64, bool)], ridge: f64) -> Result<Self, CoreError> {
        let positives = pairs.iter().filter(|p| p.1).count();
        if pairs.len() < 10 || positives == 0 || positives == pairs.len() {
            return Err(CoreError::InvalidCalibration(format!(
                "a selection map needs at least 10 selected grasps of both outcomes ({} given, \
                 {positives} held)",
                pairs.len()
            )));
        }
        let rows: Vec<(f64, f64)> = pairs
            .iter()
            .map(|&(p, y)| (logit(p), if y { 1.0 } else { 0.0 }))
            .collect();
        let (mut a, mut b) = (0.0f64, 1.0f64);
        for _ in 0..100 {
            // Gradient and Hessian of the penalised negative log-likelihood.
            let (mut ga, mut gb) = (ridge * a, ridge * (b - 1.0));
            let (mut haa, mut hab, mut hbb) = (ridge, 0.0, ridge);
            for &(z, y) in &rows {
                let q = sigmoid(a + b * z);
                let w = (q * (1.0 - q)).max(1e-12);
                ga += q - y;
                gb += (q - y) * z;
                haa += w;
                hab += w * z;
                hbb += w * z * z;
            }
            let det = haa * hbb - hab * hab;
            if !(det.is_finite() && det > 0.0) {
                break;
            }
            let (da, db) = ((hbb * ga - hab * gb) / det, (haa * gb - hab * ga) / det);
            a -= da;
            b -= db;
            if da.abs().max(db.abs()) < 1e-12 {
                break;
            }
        }
        SelectionMap {
            bias: a,
            slope: b,
            fitted_on: pairs.len(),
        }
        .validated()
    }
}

/// The map as a formula: `sigmoid(-1.234 + 2.000 logit(p))`.
impl std::fmt::Display for SelectionMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "sigmoid({:.3} + {:.3} logit(p))", self.bias, self.slope)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The penalised log-likelihood the fit maximises, written out plainly.
    fn objective(bias: f64, slope: f64, pairs: &[(f64, bool)], ridge: f64) -> f64 {
        let ll: f64 = pairs
            .iter()
            .map(|&(p, y)| {
                let z = (p.clamp(EDGE, 1.0 - EDGE) / (1.0 - p.clamp(EDGE, 1.0 - EDGE))).ln();
                let q = (1.0 / (1.0 + (-(bias + slope * z)).exp())).clamp(1e-15, 1.0 - 1e-15);
                if y { q.ln() } else { (1.0 - q).ln() }
            })
            .sum();
        ll - 0.5 * ridge * (bias * bias + (slope - 1.0) * (slope - 1.0))
    }

    #[test]
    fn an_optimistic_score_is_pulled_down_and_the_ends_stay() {
        // Grasps scored 0.85 hold half the time, those scored 0.97 nearly always.
        let mut pairs = Vec::new();
        for i in 0..40 {
            pairs.push((0.85, i % 2 == 0));
            pairs.push((0.97, i % 20 != 0));
        }
        let m = SelectionMap::fit(&pairs, 0.1).expect("a fit");
        assert!(m.slope > 1.0, "{m}");
        assert!((m.apply(0.85) - 0.5).abs() < 0.05, "{}", m.apply(0.85));
        assert!((m.apply(0.97) - 0.95).abs() < 0.05, "{}", m.apply(0.97));
        assert_eq!(m.apply(0.0), 0.0);
        assert_eq!(m.apply(1.0), 1.0);
        assert_eq!(m.inverse(0.0), 0.0);
        assert!((SelectionMap::IDENTITY.apply(0.3) - 0.3).abs() < 1e-12);
    }

    #[test]
    fn too_few_or_one_outcome_or_a_decreasing_map_is_refused() {
        assert!(SelectionMap::fit(&[(0.9, true); 5], 0.1).is_err());
        assert!(SelectionMap::fit(&[(0.9, true); 50], 0.1).is_err());
        // Higher scores holding less: no increasing map fits.
        let pairs: Vec<(f64, bool)> = (0..60)
            .map(|i| {
                if i % 2 == 0 {
                    (0.95, false)
                } else {
                    (0.2, true)
                }
            })
            .collect();
        assert!(SelectionMap::fit(&pairs, 0.0).is_err());
        let bad = SelectionMap {
            slope: -1.0,
            ..SelectionMap::IDENTITY
        };
        assert!(bad.validated().is_err());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// The fit is the maximum of its objective: no nearby map scores higher.
        #[test]
        fn the_fit_maximises_its_objective(
            scores in prop::collection::vec(0.01f64..0.99, 20..80),
            flips in prop::collection::vec(0.0f64..1.0, 80),
            ridge in 0.05f64..2.0,
        ) {
            let pairs: Vec<(f64, bool)> = scores
                .iter()
                .zip(&flips)
                .map(|(&p, &u)| (p, u < p))
                .collect();
            let held = pairs.iter().filter(|p| p.1).count();
            prop_assume!(held > 0 && held < pairs.len());
            if let Ok(m) = SelectionMap::fit(&pairs, ridge) {
                let best = objective(m.bias, m.slope, &pairs, ridge);
                for (da, db) in [(1e-3, 0.0), (-1e-3, 0.0), (0.0, 1e-3), (0.0, -1e-3)] {
                    let other = objective(m.bias + da, m.slope + db, &pairs, ridge);
                    prop_assert!(other <= best + 1e-9, "{other} > {best}");
                }
            }
        }

        /// Increasing, and its inverse undoes it.
        #[test]
        fn the_map_is_increasing_and_inverted(
            bias in -5.0f64..5.0,
            slope in 0.1f64..5.0,
            p in 0.001f64..0.999,
            q in 0.001f64..0.999,
        ) {
            let m = SelectionMap { bias, slope, fitted_on: 0 };
            // Where the map saturates in floating point no inverse can tell p back.
            prop_assume!(m.apply(p) > 1e-9 && m.apply(p) < 1.0 - 1e-9);
            if p < q {
                prop_assert!(m.apply(p) <= m.apply(q));
            }
            let back = m.inverse(m.apply(p));
            prop_assert!((back - p).abs() < 1e-6, "{back} against {p}");
        }
    }
}
