//! Calibration: the graspable feature score and the baseline's turned into a probability
//! that the grasp holds.
//!
//! The graspable feature score is a vote of labelled neighbours, not a probability: on
//! objects the database never held its neighbours are farther, and what holds in physics
//! is not exactly what the quality metric called good. A logistic model of a few features
//! of the evaluation, fitted on physics outcomes of grasps of *training* objects matched
//! with their own object left out, maps the scores to a probability of holding whose
//! reliability curve can be checked (`experiment generalisation`). Two of the features are
//! not of the grid but of the scene around it, which the caller measures
//! (`graspmatch_plan::holding`): the lever of the grasped object's weight about the closing
//! axis and how vertical that axis is ([`Feature::needs_scene`]). One more is the matching
//! score again, at poses perturbed as the physics trial perturbs its grasps
//! ([`Feature::NearbyMatching`]): a grasp that holds only where it was placed, to the
//! millimetre, does not hold on a robot. It costs [`NEARBY_POSES`] more matches, so a model
//! that reads it carries a [`Calibration::screen`] without it for ranking many candidates.

use serde::{Deserialize, Serialize};

use crate::error::CoreError;
use crate::selection::SelectionMap;

/// A feature of an evaluation the calibration model reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Feature {
    /// The graspable feature score, in [0, 1].
    Matching,
    /// The database-free baseline's score, in [0, 1].
    Baseline,
    /// The share of the query grid's cells that were observed, in [0, 1].
    KnownFraction,
    /// The lever of the grasped object's weight about the closing axis, in decimetres
    /// (so that its weight is of the others' order under the fit's penalty); what the
    /// grid, a 12 cm cube, cannot see (`graspmatch_plan::holding`).
    LeverArm,
    /// The grasped object's height above the support plane, in decimetres.
    ObjectHeight,
    /// How vertical the closing axis is, |closing axis · up| in [0, 1].
    ClosingUp,
    /// The mean graspable feature score at [`NEARBY_POSES`] poses around the grasp,
    /// perturbed as the physics trial perturbs (normal deviates of [`NEARBY_SIGMA_M`] per
    /// axis and [`NEARBY_SIGMA_DEG`] about a random axis), in [0, 1]
    /// (`graspmatch_plan::nearby`).
    NearbyMatching,
    /// How squarely the observed surface faces the pads where they first touch it: the mean
    /// `|surface normal · closing axis|` over a side's contact points, the better side's, in
    /// [0, 1] (`graspmatch_plan::holding`).
    ContactAlignment,
    /// The observed extent of the grasped object across the closing axis inside the closing
    /// region, as a share of the opening, in [0, 1] (`graspmatch_plan::holding`): a pinch
    /// at the opening's limit leaves the pads no travel to squeeze.
    ObservedWidth,
}

/// Poses around a grasp whose graspable feature scores [`Feature::NearbyMatching`] averages.
pub const NEARBY_POSES: usize = 8;

/// Standard deviation of those poses' shift along each axis, metres (the physics trial's).
pub const NEARBY_SIGMA_M: f32 = 0.003;

/// Standard deviation of their rotation, degrees (the physics trial's).
pub const NEARBY_SIGMA_DEG: f32 = 3.0;

impl Feature {
    /// Every feature, in the order of [`Features`]' fields.
    pub const ALL: [Feature; 9] = [
        Feature::Matching,
        Feature::Baseline,
        Feature::KnownFraction,
        Feature::LeverArm,
        Feature::ObjectHeight,
        Feature::ClosingUp,
        Feature::NearbyMatching,
        Feature::ContactAlignment,
        Feature::ObservedWidth,
    ];

    /// Its name in a model's formula (and in files: the serde name).
    pub fn name(self) -> &'static str {
        match self {
            Feature::Matching => "matching",
            Feature::Baseline => "baseline",
            Feature::KnownFraction => "known_fraction",
            Feature::LeverArm => "lever_arm",
            Feature::ObjectHeight => "object_height",
            Feature::ClosingUp => "closing_up",
            Feature::NearbyMatching => "nearby_matching",
            Feature::ContactAlignment => "contact_alignment",
            Feature::ObservedWidth => "observed_width",
        }
    }

    /// Whether the feature is read from the observed points under the pads (fitting their
    /// normals is most of what the scene's features cost a grasp).
    pub fn reads_pads(self) -> bool {
        matches!(self, Feature::ContactAlignment | Feature::ObservedWidth)
    }

    /// Whether the feature is measured on the scene around the grid (the grasped object's
    /// extent and weight) rather than on the evaluation.
    pub fn needs_scene(self) -> bool {
        matches!(
            self,
            Feature::LeverArm
                | Feature::ObjectHeight
                | Feature::ClosingUp
                | Feature::ContactAlignment
                | Feature::ObservedWidth
        )
    }
}

/// The features of one evaluation, in the order of [`Feature`]'s variants.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Features {
    /// The graspable feature score.
    pub matching: f64,
    /// The baseline's score.
    pub baseline: f64,
    /// The share of the grid known.
    pub known_fraction: f64,
    /// The lever of the grasped object's weight about the closing axis, metres (0 when not
    /// measured).
    pub lever_arm_m: f64,
    /// The grasped object's height above the support plane, metres (0 when not measured).
    pub object_height_m: f64,
    /// How vertical the closing axis is, |closing axis · up| in [0, 1] (0 when not
    /// measured).
    pub closing_up: f64,
    /// The mean graspable feature score at poses around the grasp, in [0, 1] (0 when not
    /// measured).
    pub nearby_matching: f64,
    /// The contacts' alignment with the closing axis, in [0, 1] (0 when not measured).
    pub contact_alignment: f64,
    /// The observed width across the closing axis as a share of the opening, in [0, 1] (0
    /// when not measured).
    pub observed_width: f64,
}

impl Features {
    /// The value of `f`.
    pub fn get(&self, f: Feature) -> f64 {
        match f {
            Feature::Matching => self.matching,
            Feature::Baseline => self.baseline,
            Feature::KnownFraction => self.known_fraction,
            Feature::LeverArm => 10.0 * self.lever_arm_m,
            Feature::ObjectHeight => 10.0 * self.object_height_m,
            Feature::ClosingUp => self.closing_up,
            Feature::NearbyMatching => self.nearby_matching,
            Feature::ContactAlignment => self.contact_alignment,
            Feature::ObservedWidth => self.observed_width,
        }
    }
}

/// A logistic model: `p = 1 / (1 + exp(-(bias + Σ weight_i · feature_i)))`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    /// The features read, in order.
    pub features: Vec<Feature>,
    /// One weight per feature.
    pub weights: Vec<f64>,
    /// The intercept.
    pub bias: f64,
    /// Grasps it was fitted on.
    pub fitted_on: usize,
    /// When the model reads [`Feature::NearbyMatching`]: a fit without it, which a planner
    /// ranks its many candidates by before it measures the feature on the few it returns
    /// (`db calibrate` also leaves out of it the features a search over candidates
    /// exploits: `graspmatch_eval::generalisation::NOT_SCREENED`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub screen: Option<Box<Calibration>>,
    /// What the [`Self::screening`] model's probability of the grasps a planner returns
    /// (the best of its candidates) is worth: the map to the chance they hold, fitted on
    /// the calibration objects' own plans (`db calibrate` since stop 38; absent before).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub selected: Option<SelectionMap>,
}

impl Calibration {
    /// Checks that there is one finite weight per feature and a finite bias.
    pub fn validated(self) -> Result<Self, CoreError> {
        if self.features.len() != self.weights.len()
            || self.features.is_empty()
            || !self.bias.is_finite()
            || self.weights.iter().any(|w| !w.is_finite())
        {
            return Err(CoreError::InvalidCalibration(
                "a calibration needs one finite weight per feature and a finite bias".into(),
            ));
        }
        if let Some(screen) = &self.screen
            && (screen.needs_nearby() || screen.screen.is_some())
        {
            return Err(CoreError::InvalidCalibration(
                "a calibration's screen must not read the nearby matching score".into(),
            ));
        }
        let screen = self
            .screen
            .map(|s| s.validated().map(Box::new))
            .transpose()?;
        if screen.as_ref().is_some_and(|s| s.selected.is_some()) {
            return Err(CoreError::InvalidCalibration(
                "a calibration's selection map belongs to it, not to its screen".into(),
            ));
        }
        let selected = self.selected.map(SelectionMap::validated).transpose()?;
        Ok(Self {
            screen,
            selected,
            ..self
        })
    }

    /// Whether a feature it reads is measured on the scene around the grid
    /// ([`Feature::needs_scene`]): the caller must then segment the view.
    pub fn needs_scene(&self) -> bool {
        self.features.iter().any(|f| f.needs_scene())
    }

    /// Whether it reads a feature of the points under the pads ([`Feature::reads_pads`]).
    pub fn needs_pads(&self) -> bool {
        self.features.iter().any(|f| f.reads_pads())
    }

    /// Whether it reads [`Feature::NearbyMatching`]: the caller must then match the grasp
    /// at [`NEARBY_POSES`] more poses.
    pub fn needs_nearby(&self) -> bool {
        self.features.contains(&Feature::NearbyMatching)
    }

    /// The model to rank many candidates by before the nearby score is measured: its
    /// [`Calibration::screen`] when it reads that score and has one, else itself.
    pub fn screening(&self) -> &Calibration {
        match &self.screen {
            Some(s) if self.needs_nearby() => s,
            _ => self,
        }
    }

    /// The chance that a grasp a planner returned, which its [`Self::screening`] model
    /// gave probability `p`, holds: `p` through [`Self::selected`] (`p` itself without a
    /// map).
    pub fn selected_probability(&self, p: f64) -> f64 {
        self.selected.map_or(p, |m| m.apply(p))
    }

    /// The screening model's probability whose [`Self::selected_probability`] is `q`: a
    /// least score for returned grasps on the scale the candidates are ranked by.
    pub fn screening_threshold(&self, q: f64) -> f64 {
        self.selected.map_or(q, |m| m.inverse(q))
    }

    /// The probability that a grasp with features `x` holds, in (0, 1).
    pub fn probability(&self, x: &Features) -> f64 {
        let z = self.bias
            + self
                .features
                .iter()
                .zip(&self.weights)
                .map(|(&f, w)| w * x.get(f))
                .sum::<f64>();
        sigmoid(z)
    }

    /// The largest probability a grasp with the features `x` can have whatever its
    /// graspable feature scores (`x.matching` and `x.nearby_matching` are ignored): the
    /// scores lie in [0, 1] (weighted means of labels in [0, 1], the fallback score or 0)
    /// and the model is monotone in each, so the largest of the four corners. What lets a
    /// planner that returns the best few grasps leave unmatched the candidates that cannot
    /// be among them.
    pub fn max_probability_over_matching(&self, x: &Features) -> f64 {
        let at = |matching, nearby_matching| {
            self.probability(&Features {
                matching,
                nearby_matching,
                ..*x
            })
        };
        at(0.0, 0.0)
            .max(at(1.0, 0.0))
            .max(at(0.0, 1.0))
            .max(at(1.0, 1.0))
    }

    /// Fits the model on `samples` of `(features, held)` by Newton's method on the
    /// log-likelihood with an L2 penalty of `ridge` on the weights (not the bias), which
    /// keeps the fit finite when the classes separate. Fails on fewer than 10 samples or a
    /// single class.
    pub fn fit(
        features: &[Feature],
        samples: &[(Features, bool)],
        ridge: f64,
    ) -> Result<Self, CoreError> {
        let positives = samples.iter().filter(|s| s.1).count();
        if samples.len() < 10 || positives == 0 || positives == samples.len() {
            return Err(CoreError::InvalidCalibration(format!(
                "calibration needs at least 10 grasps of both outcomes ({} given, {positives} held)",
                samples.len()
            )));
        }
        let d = features.len() + 1;
        let row = |x: &Features| -> Vec<f64> {
            std::iter::once(1.0)
                .chain(features.iter().map(|&f| x.get(f)))
                .collect()
        };
        let rows: Vec<(Vec<f64>, f64)> = samples
            .iter()
            .map(|(x, y)| (row(x), if *y { 1.0 } else { 0.0 }))
            .collect();
        let mut beta = vec![0.0; d];
        for _ in 0..50 {
            let mut grad = vec![0.0; d];
            let mut hess = vec![vec![0.0; d]; d];
            for (x, y) in &rows {
                let p = sigmoid(dot(&beta, x));
                let w = (p * (1.0 - p)).max(1e-9);
                for i in 0..d {
                    grad[i] += (y - p) * x[i];
                    for j in 0..d {
                        hess[i][j] += w * x[i] * x[j];
                    }
                }
            }
            for i in 1..d {
                grad[i] -= ridge * beta[i];
                hess[i][i] += ridge;
            }
            let Some(step) = solve(hess, grad) else { break };
            let size = step.iter().map(|s| s.abs()).fold(0.0, f64::max);
            for (b, s) in beta.iter_mut().zip(&step) {
                *b += s;
            }
            if size < 1e-10 {
                break;
            }
        }
        Calibration {
            features: features.to_vec(),
            weights: beta[1..].to_vec(),
            bias: beta[0],
            fitted_on: samples.len(),
            screen: None,
            selected: None,
        }
        .validated()
    }
}

/// The model as a formula: `sigmoid(-4.226 + 4.619 matching + ... - 3.490 closing_up)`.
impl std::fmt::Display for Calibration {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "sigmoid({:.3}", self.bias)?;
        for (feature, w) in self.features.iter().zip(&self.weights) {
            let sign = if *w < 0.0 { '-' } else { '+' };
            write!(f, " {sign} {:.3} {}", w.abs(), feature.name())?;
        }
        write!(f, ")")
    }
}

/// The logistic function.
pub fn sigmoid(z: f64) -> f64 {
    1.0 / (1.0 + (-z).exp())
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Solves `a · x = b` by Gaussian elimination with partial pivoting; `None` if singular.
fn solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Option<Vec<f64>> {
    let n = b.len();
    for c in 0..n {
        let p = (c..n).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))?;
        if a[p][c].abs() < 1e-12 {
            return None;
        }
        a.swap(c, p);
        b.swap(c, p);
        let pivot = a[c].clone();
        for r in c + 1..n {
            let f = a[r][c] / pivot[c];
            for (x, p) in a[r][c..].iter_mut().zip(&pivot[c..]) {
                *x -= f * p;
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let s: f64 = (r + 1..n).map(|k| a[r][k] * x[k]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn feat(m: f64, b: f64) -> Features {
        Features {
            matching: m,
            baseline: b,
            known_fraction: 0.5,
            ..Features::default()
        }
    }

    /// The penalised log-likelihood the fit maximises.
    fn objective(c: &Calibration, samples: &[(Features, bool)], ridge: f64) -> f64 {
        let ll: f64 = samples
            .iter()
            .map(|(x, y)| {
                let p = c.probability(x).clamp(1e-15, 1.0 - 1e-15);
                if *y { p.ln() } else { (1.0 - p).ln() }
            })
            .sum();
        ll - 0.5 * ridge * c.weights.iter().map(|w| w * w).sum::<f64>()
    }

    #[test]
    fn scene_features_are_read_in_their_units_and_older_models_need_no_scene() {
        let x = Features {
            matching: 0.5,
            lever_arm_m: 0.04,
            closing_up: 0.25,
            ..Features::default()
        };
        assert!((x.get(Feature::LeverArm) - 0.4).abs() < 1e-12);
        assert_eq!(x.get(Feature::ClosingUp), 0.25);
        // A model written before the scene features: three features, no scene needed.
        let old: Calibration = toml::from_str(
            "features = [\"matching\", \"baseline\", \"known_fraction\"]\n\
             weights = [5.0, 2.0, 1.0]\nbias = -4.0\nfitted_on = 100\n",
        )
        .expect("an older model");
        assert!(!old.needs_scene());
        let new = Calibration {
            features: vec![Feature::Matching, Feature::LeverArm],
            weights: vec![5.0, -2.0],
            bias: -2.0,
            fitted_on: 10,
            screen: None,
            selected: None,
        };
        assert!(new.needs_scene());
        assert_eq!(
            new.to_string(),
            "sigmoid(-2.000 + 5.000 matching - 2.000 lever_arm)"
        );
        for f in Feature::ALL {
            let text = toml::to_string(&Calibration {
                features: vec![f],
                ..new.clone()
            })
            .expect("toml");
            assert!(text.contains(&format!("\"{}\"", f.name())), "{text}");
        }
        // A longer lever, a lower probability.
        let near = new.probability(&Features {
            lever_arm_m: 0.0,
            ..x
        });
        assert!(new.probability(&x) < near);
        let text = toml::to_string(&new).expect("toml");
        assert!(text.contains("\"lever_arm\""), "{text}");
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(32))]
        /// Newton's fit is the maximum: no small step of any parameter does better
        /// (the plain reference is the objective itself, probed coordinate by coordinate).
        #[test]
        fn the_fit_maximises_the_penalised_likelihood(
            data in prop::collection::vec((0.0f64..1.0, 0.0f64..1.0, any::<bool>()), 12..80),
        ) {
            let samples: Vec<(Features, bool)> =
                data.iter().map(|&(m, b, y)| (feat(m, b), y)).collect();
            let held = samples.iter().filter(|s| s.1).count();
            prop_assume!(held > 0 && held < samples.len());
            let feats = [Feature::Matching, Feature::Baseline];
            let c = Calibration::fit(&feats, &samples, 0.1).expect("fit");
            let best = objective(&c, &samples, 0.1);
            for i in 0..3 {
                for h in [-1e-3, 1e-3] {
                    let mut d = c.clone();
                    if i == 0 { d.bias += h } else { d.weights[i - 1] += h }
                    prop_assert!(objective(&d, &samples, 0.1) <= best + 1e-9);
                }
            }
        }

        /// No graspable feature score in [0, 1] gives a probability above the bound, and
        /// one of the ends reaches it, whatever the sign of the matching weight.
        #[test]
        fn the_bound_over_matching_holds_every_score(
            w in prop::collection::vec(-8.0f64..8.0, 9),
            bias in -6.0f64..6.0,
            x in prop::collection::vec(0.0f64..1.0, 9),
            m in 0.0f64..=1.0,
            n in 0.0f64..=1.0,
        ) {
            let c = Calibration {
                features: vec![
                    Feature::Baseline, Feature::Matching, Feature::KnownFraction,
                    Feature::LeverArm, Feature::ObjectHeight, Feature::ClosingUp,
                    Feature::NearbyMatching, Feature::ContactAlignment, Feature::ObservedWidth,
                ],
                weights: w,
                bias,
                fitted_on: 0,
                screen: None,
                selected: None,
            };
            let f = Features {
                matching: m,
                baseline: x[0],
                known_fraction: x[1],
                lever_arm_m: 0.1 * x[2],
                object_height_m: 0.1 * x[3],
                closing_up: x[4],
                nearby_matching: n,
                contact_alignment: x[7],
                observed_width: x[8],
            };
            let bound = c.max_probability_over_matching(
                &Features { matching: x[5], nearby_matching: x[6], ..f },
            );
            prop_assert!(c.probability(&f) <= bound);
            let corners = [(0.0, 0.0), (0.0, 1.0), (1.0, 0.0), (1.0, 1.0)].map(
                |(matching, nearby_matching)| {
                    c.probability(&Features { matching, nearby_matching, ..f })
                },
            );
            prop_assert!(corners.contains(&bound));
        }
    }

    #[test]
    fn a_clear_trend_gets_a_positive_weight_and_calibrated_ends() {
        // Held with probability equal to the matching score.
        let mut samples = Vec::new();
        for i in 0..200 {
            let m = i as f64 / 199.0;
            let y = (i * 37 % 100) as f64 / 100.0 < m;
            samples.push((feat(m, 0.5), y));
        }
        let c = Calibration::fit(&[Feature::Matching], &samples, 0.01).expect("fit");
        assert!(c.weights[0] > 2.0, "{c:?}");
        assert!(c.probability(&feat(0.0, 0.5)) < 0.2);
        assert!(c.probability(&feat(1.0, 0.5)) > 0.8);
    }

    #[test]
    fn one_class_or_bad_weights_are_refused() {
        let samples = vec![(feat(0.5, 0.5), true); 20];
        assert!(Calibration::fit(&[Feature::Matching], &samples, 0.1).is_err());
        let bad = Calibration {
            features: vec![Feature::Matching],
            weights: vec![f64::NAN],
            bias: 0.0,
            fitted_on: 1,
            screen: None,
            selected: None,
        };
        assert!(bad.validated().is_err());
    }

    #[test]
    fn a_model_reading_the_nearby_score_ranks_by_its_screen_which_must_not_read_it() {
        let screen = Calibration {
            features: vec![Feature::Matching],
            weights: vec![4.0],
            bias: -2.0,
            fitted_on: 20,
            screen: None,
            selected: None,
        };
        let full = Calibration {
            features: vec![Feature::Matching, Feature::NearbyMatching],
            weights: vec![2.0, 3.0],
            bias: -2.5,
            fitted_on: 20,
            screen: Some(Box::new(screen.clone())),
            selected: None,
        }
        .validated()
        .expect("a valid model");
        assert!(full.needs_nearby() && !screen.needs_nearby());
        assert_eq!(full.screening(), &screen);
        assert_eq!(screen.screening(), &screen);
        let x = Features {
            matching: 0.8,
            nearby_matching: 0.2,
            ..Features::default()
        };
        assert!((full.probability(&x) - sigmoid(-2.5 + 1.6 + 0.6)).abs() < 1e-12);
        // The screen round-trips through the database's record (TOML).
        let text = toml::to_string(&full).expect("toml");
        let back: Calibration = toml::from_str(&text).expect("read back");
        assert_eq!(back, full);
        // So does a selection map; without one the selected probability is the screen's.
        assert_eq!(full.selected_probability(0.85), 0.85);
        let mapped = Calibration {
            selected: Some(SelectionMap {
                bias: -3.0,
                slope: 2.5,
                fitted_on: 104,
            }),
            ..full.clone()
        };
        let text = toml::to_string(&mapped).expect("toml");
        let back: Calibration = toml::from_str(&text).expect("read back");
        assert_eq!(back, mapped);
        let p = mapped.selected_probability(0.85);
        assert!(p < 0.85, "{p}");
        assert!((mapped.screening_threshold(p) - 0.85).abs() < 1e-9);
        assert!(mapped.clone().validated().is_ok());
        // A map on the screen, or a decreasing one, is refused.
        let bad = Calibration {
            screen: Some(Box::new(Calibration {
                selected: mapped.selected,
                ..screen.clone()
            })),
            ..full.clone()
        };
        assert!(bad.validated().is_err());
        let bad = Calibration {
            selected: Some(SelectionMap {
                slope: 0.0,
                ..SelectionMap::IDENTITY
            }),
            ..full.clone()
        };
        assert!(bad.validated().is_err());
        // A screen that reads the nearby score is refused, as is a bad weight inside it.
        let bad = Calibration {
            screen: Some(Box::new(full.clone())),
            selected: None,
            ..full.clone()
        };
        assert!(bad.validated().is_err());
        let bad = Calibration {
            screen: Some(Box::new(Calibration {
                weights: vec![f64::INFINITY],
                ..screen
            })),
            ..full
        };
        assert!(bad.validated().is_err());
    }
}
