//! Learned weights of the cell distance and of the neighbour vote, chosen on training
//! objects by leave-objects-out cross-validation.
//!
//! The paper fixes by hand which cells weigh more (the gripper volume, 0.9 against 0.1)
//! and how neighbours vote (its eq. 3 over a pool of 100); it calls the latter "somewhat
//! arbitrary". [`tune`] measures alternatives on the benchmark's scenes of objects the
//! database holds, each matched with its own object's grasps left out, with the physics
//! trial as the truth:
//! - the region of the gripper frame that weighs more ([`GripperRegion`]) and its weight;
//! - the size of the neighbour pool that votes and the neighbour weight function.
//!
//! Each region and weight is one matching pass (with the largest pool asked for); pool
//! sizes and neighbour weights are then scored from the pool each query kept, since a
//! smaller pool is the nearest part of a larger one. The objective is the mean of the ROC
//! AUC over all grasps and over the planner's candidates (the ranking that decides which
//! grasp a robot tries). Objects are split into folds; for each fold the setting best on
//! the others is scored on it, which estimates what tuning gains on objects it did not
//! see. The setting chosen on all objects is adopted only when that estimate beats the
//! untuned setting's on the same folds.

use graspmatch_core::score::graspable_score;
use graspmatch_core::{GripperRegion, MatchConfig, MatchMode, Matcher, NeighbourWeight, Status};
use graspmatch_db::Database;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::experiments::{ExperimentError, object_ranges};
use crate::generalisation::{Kind, Scenes};
use crate::metrics::{Scored, roc_auc};

/// What [`tune`] tries.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TuneParams {
    /// Regions of the gripper frame that weigh more.
    pub regions: Vec<GripperRegion>,
    /// Weights of a mismatching cell in the region (one minus it outside), in (0, 1].
    pub inside_weights: Vec<f64>,
    /// Neighbour pool sizes (the finest level's `keep`).
    pub pools: Vec<usize>,
    /// Neighbour weight functions.
    pub neighbour_weights: Vec<NeighbourWeight>,
    /// Folds of objects for the cross-validation (at least 2).
    pub folds: usize,
}

impl Default for TuneParams {
    fn default() -> Self {
        Self {
            regions: vec![
                GripperRegion::Volume,
                GripperRegion::ClosingRegion,
                GripperRegion::Grown { margin_m: 0.01 },
                GripperRegion::Grown { margin_m: 0.02 },
            ],
            inside_weights: vec![0.9, 0.97, 0.75, 0.5],
            pools: vec![5, 10, 20, 40],
            neighbour_weights: vec![
                NeighbourWeight::Paper,
                NeighbourWeight::Exponential { scale: 1.0 },
                NeighbourWeight::Exponential { scale: 2.5 },
                NeighbourWeight::Exponential { scale: 5.0 },
                NeighbourWeight::Exponential { scale: 10.0 },
            ],
            folds: 5,
        }
    }
}

/// One setting tried, with its figures on every training grasp.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Setting {
    /// The region that weighs more.
    pub region: GripperRegion,
    /// A mismatch's weight in it (one minus it outside).
    pub inside_weight: f64,
    /// Neighbours that vote.
    pub pool: usize,
    /// How their distance becomes their weight.
    pub neighbour_weight: NeighbourWeight,
    /// ROC AUC over all grasps.
    pub auc_all: Option<f64>,
    /// ROC AUC over the planner's candidates.
    pub auc_planner: Option<f64>,
    /// Share of scenes whose best-scored planner candidate held.
    pub top1: Option<f64>,
    /// The objective: the mean of the two AUCs.
    pub objective: f64,
}

impl Setting {
    /// `base` with this setting.
    pub fn apply(&self, base: &MatchConfig) -> MatchConfig {
        let mut c = base.clone();
        c.gripper_region = self.region;
        c.gripper_weight_inside = self.inside_weight;
        c.gripper_weight_outside = 1.0 - self.inside_weight;
        if let Some(l) = c.levels.first_mut() {
            l.keep = self.pool;
        }
        c.neighbour_weight = self.neighbour_weight;
        c
    }

    /// A one-line description: `volume 0.90, 20 neighbours, paper`.
    pub fn label(&self) -> String {
        let w = match self.neighbour_weight {
            NeighbourWeight::Paper => "paper's weight".to_string(),
            NeighbourWeight::Exponential { scale } => format!("exponential {scale}"),
        };
        format!(
            "{} {:.2}, {} neighbours, {w}",
            self.region.label(),
            self.inside_weight,
            self.pool
        )
    }
}

/// One fold of the cross-validation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Fold {
    /// Test objects of the fold (indices into the scenes' objects).
    pub objects: Vec<u32>,
    /// The setting best on the other folds (index into [`TuneOutcome::tried`]).
    pub chosen: usize,
    /// Its objective on this fold.
    pub tuned: f64,
    /// The untuned setting's objective on this fold.
    pub base: f64,
}

/// What [`tune`] found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TuneOutcome {
    /// Every setting tried, the untuned one first.
    pub tried: Vec<Setting>,
    /// The setting best on all training grasps (index into `tried`).
    pub best: usize,
    /// The cross-validation folds.
    pub folds: Vec<Fold>,
    /// Mean objective of the tuned settings on their held-out folds.
    pub cv_tuned: f64,
    /// Mean objective of the untuned setting on the same folds.
    pub cv_base: f64,
    /// Whether the best setting is adopted (`cv_tuned > cv_base`).
    pub adopted: bool,
    /// The parameters to match with: the best setting when adopted, else the untuned ones.
    pub config: MatchConfig,
}

/// A query's match with the largest pool: its status and its pool, nearest first.
struct Pooled {
    status: Status,
    pool: Vec<(f64, f64)>,
}

fn rescore(p: &Pooled, k: usize, w: NeighbourWeight, fallback: f64) -> f64 {
    match p.status {
        Status::Collides => 0.0,
        Status::AllUnknown | Status::NoMatch => fallback,
        Status::Matched => {
            let pool = &p.pool[..k.min(p.pool.len())];
            let d: Vec<f64> = pool.iter().map(|x| x.0).collect();
            graspable_score(w.weights(&d).into_iter().zip(pool.iter().map(|x| x.1)))
                .unwrap_or(fallback)
        }
    }
}

/// ROC AUC over `which` grasps (all, or the planner's) of the queries in `keep`.
fn auc(
    scenes: &Scenes,
    scores: &[f64],
    keep: &dyn Fn(usize) -> bool,
    planner: bool,
) -> Option<f64> {
    let samples: Vec<Scored> = scenes
        .queries
        .iter()
        .zip(scores)
        .enumerate()
        .filter(|(i, (q, _))| keep(*i) && (!planner || q.kind == Kind::Planner))
        .map(|(_, (q, &score))| Scored {
            score,
            good: q.held >= 0.5,
            quality: 0.0,
        })
        .collect();
    roc_auc(&samples)
}

/// Share of scenes (among those `keep` holds) whose best-scored planner candidate held.
fn top1(scenes: &Scenes, scores: &[f64], keep: &dyn Fn(usize) -> bool) -> Option<f64> {
    let mut best: std::collections::BTreeMap<u32, (f64, bool)> = Default::default();
    for (i, (q, &s)) in scenes.queries.iter().zip(scores).enumerate() {
        if keep(i) && q.kind == Kind::Planner {
            let e = best.entry(q.scene).or_insert((f64::NEG_INFINITY, false));
            if s > e.0 {
                *e = (s, q.held >= 0.5);
            }
        }
    }
    (!best.is_empty()).then(|| best.values().filter(|b| b.1).count() as f64 / best.len() as f64)
}

fn objective(scenes: &Scenes, scores: &[f64], keep: &dyn Fn(usize) -> bool) -> f64 {
    let a = auc(scenes, scores, keep, false).unwrap_or(0.5);
    let p = auc(scenes, scores, keep, true).unwrap_or(0.5);
    0.5 * (a + p)
}

/// Tries `params`' settings on `scenes` (training objects the database holds, each
/// matched with its own grasps left out) against `db`'s label set `labels`, around `base`;
/// see the module documentation. `progress` is called once per matching pass.
pub fn tune(
    db: &Database,
    labels: graspmatch_db::LabelSet,
    base: &MatchConfig,
    scenes: &Scenes,
    params: &TuneParams,
    progress: &(dyn Fn() + Sync),
) -> Result<TuneOutcome, ExperimentError> {
    if params.folds < 2 {
        return Err(ExperimentError::Other(
            "tuning needs at least 2 folds of objects".into(),
        ));
    }
    if scenes.queries.iter().any(|q| q.held_out.is_none()) {
        return Err(ExperimentError::Other(
            "tuning needs training objects the database holds (their grasps are left out)".into(),
        ));
    }
    if let Some(&w) = params
        .inside_weights
        .iter()
        .find(|w| !(w.is_finite() && **w > 0.0 && **w <= 1.0))
    {
        return Err(ExperimentError::Other(format!(
            "an inside weight must be in (0, 1], got {w}"
        )));
    }
    let view = db.view_for(labels)?;
    let gripper = db.metadata().gripper.clone();
    let ranges = object_ranges(db)?;
    let fallback = base.fallback_score;
    let untuned = Setting {
        region: base.gripper_region,
        inside_weight: base.gripper_weight_inside,
        pool: base.neighbours(),
        neighbour_weight: base.neighbour_weight,
        auc_all: None,
        auc_planner: None,
        top1: None,
        objective: 0.0,
    };
    // The untuned region and weight are matched too, at their own pool and weight.
    let mut passes: Vec<(GripperRegion, f64)> = vec![(untuned.region, untuned.inside_weight)];
    for &r in &params.regions {
        for &w in &params.inside_weights {
            if !passes.contains(&(r, w)) {
                passes.push((r, w));
            }
        }
    }
    let mut pools = params.pools.clone();
    pools.push(untuned.pool);
    pools.retain(|&k| k > 0);
    pools.sort_unstable();
    pools.dedup();
    let largest = pools.last().copied().unwrap_or(1);
    let all = |_: usize| true;
    let mut tried: Vec<(Setting, Vec<f64>)> = Vec::new();
    for &(region, inside) in &passes {
        let probe = Setting {
            region,
            inside_weight: inside,
            pool: largest,
            ..untuned.clone()
        };
        // Only the untuned setting's config is held to its own limits' scale; every pass
        // keeps the base's levels, limits and symmetry.
        let matcher = Matcher::new(view.clone(), probe.apply(base), &gripper)?;
        let pooled: Vec<Pooled> = scenes
            .queries
            .par_iter()
            .map(|q| {
                let left_out = q
                    .held_out
                    .and_then(|h| ranges.get(h).cloned())
                    .unwrap_or(0..0);
                let e = matcher.evaluate_excluding(&q.pyramid, MatchMode::Pruned, left_out)?;
                Ok(Pooled {
                    status: e.status,
                    pool: e
                        .neighbours
                        .iter()
                        .map(|n| (n.distance, f64::from(n.label)))
                        .collect(),
                })
            })
            .collect::<Result<_, ExperimentError>>()?;
        progress();
        let mut weights = params.neighbour_weights.clone();
        if !weights.contains(&untuned.neighbour_weight) {
            weights.push(untuned.neighbour_weight);
        }
        for &k in &pools {
            for &w in &weights {
                let scores: Vec<f64> = pooled.iter().map(|p| rescore(p, k, w, fallback)).collect();
                let s = Setting {
                    region,
                    inside_weight: inside,
                    pool: k,
                    neighbour_weight: w,
                    auc_all: auc(scenes, &scores, &all, false),
                    auc_planner: auc(scenes, &scores, &all, true),
                    top1: top1(scenes, &scores, &all),
                    objective: objective(scenes, &scores, &all),
                };
                let is_untuned = region == untuned.region
                    && inside == untuned.inside_weight
                    && k == untuned.pool
                    && w == untuned.neighbour_weight;
                if is_untuned {
                    tried.insert(0, (s, scores));
                } else {
                    tried.push((s, scores));
                }
            }
        }
    }
    let best_by = |keep: &dyn Fn(usize) -> bool| -> usize {
        let mut best = (0, f64::NEG_INFINITY);
        for (i, (_, scores)) in tried.iter().enumerate() {
            let j = objective(scenes, scores, keep);
            if j > best.1 {
                best = (i, j);
            }
        }
        best.0
    };
    // Folds of objects: every `folds`-th object of the sorted object indices.
    let mut objects: Vec<u32> = scenes.queries.iter().map(|q| q.object).collect();
    objects.sort_unstable();
    objects.dedup();
    let folds: Vec<Fold> = (0..params.folds.min(objects.len()))
        .map(|f| {
            let test: Vec<u32> = objects
                .iter()
                .copied()
                .enumerate()
                .filter(|(i, _)| i % params.folds == f)
                .map(|(_, o)| o)
                .collect();
            let in_test = |i: usize| test.contains(&scenes.queries[i].object);
            let chosen = best_by(&|i| !in_test(i));
            Fold {
                tuned: objective(scenes, &tried[chosen].1, &in_test),
                base: objective(scenes, &tried[0].1, &in_test),
                objects: test,
                chosen,
            }
        })
        .collect();
    let n = folds.len().max(1) as f64;
    let cv_tuned = folds.iter().map(|f| f.tuned).sum::<f64>() / n;
    let cv_base = folds.iter().map(|f| f.base).sum::<f64>() / n;
    let best = best_by(&all);
    let adopted = cv_tuned > cv_base && best != 0;
    let config = if adopted {
        tried[best].0.apply(base)
    } else {
        base.clone()
    };
    Ok(TuneOutcome {
        tried: tried.into_iter().map(|(s, _)| s).collect(),
        best,
        folds,
        cv_tuned,
        cv_base,
        adopted,
        config: config.validated()?,
    })
}

/// The tuning's report in Markdown: the cross-validation, the best settings, the untuned.
pub fn markdown(t: &TuneOutcome) -> String {
    let f3 = |x: Option<f64>| x.map_or("n/a".to_string(), |v| format!("{v:.3}"));
    let mut md = String::from("# Tuning the cell distance and the neighbour vote\n\n");
    md.push_str(&format!(
        "{} settings tried. Leave-objects-out cross-validation over {} folds: the setting best \
         on the other folds scores {:.3} on the held-out fold (mean), the untuned one {:.3}; \
         {}.\n\n",
        t.tried.len(),
        t.folds.len(),
        t.cv_tuned,
        t.cv_base,
        if t.adopted {
            format!("adopted: {}", t.tried[t.best].label())
        } else {
            "not adopted: the untuned setting is kept".to_string()
        }
    ));
    md.push_str(
        "| setting | AUC, all | AUC, planner's | top-1 | objective |\n|---|---|---|---|---|\n",
    );
    let mut order: Vec<usize> = (1..t.tried.len()).collect();
    order.sort_by(|&a, &b| t.tried[b].objective.total_cmp(&t.tried[a].objective));
    for &i in std::iter::once(&0).chain(order.iter().take(10)) {
        let s = &t.tried[i];
        md.push_str(&format!(
            "| {}{} | {} | {} | {} | {:.3} |\n",
            if i == 0 { "untuned: " } else { "" },
            s.label(),
            f3(s.auc_all),
            f3(s.auc_planner),
            f3(s.top1),
            s.objective
        ));
    }
    md.push_str(
        "\n| fold | objects | chosen on the others | tuned | untuned |\n|---|---|---|---|---|\n",
    );
    for (i, f) in t.folds.iter().enumerate() {
        md.push_str(&format!(
            "| {} | {} | {} | {:.3} | {:.3} |\n",
            i + 1,
            f.objects.len(),
            t.tried[f.chosen].label(),
            f.tuned,
            f.base
        ));
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rescoring_a_prefix_of_the_pool_is_the_vote_of_its_neighbours() {
        let p = Pooled {
            status: Status::Matched,
            pool: vec![(1.0, 1.0), (2.0, 0.0), (3.0, 0.0)],
        };
        // Pool of one: its label.
        assert_eq!(rescore(&p, 1, NeighbourWeight::Paper, 0.5), 1.0);
        // The paper's weights over two: 1 and 0 (the farthest weighs 0).
        assert_eq!(rescore(&p, 2, NeighbourWeight::Paper, 0.5), 1.0);
        // Over three: weights 1, 1/4, 0 -> 1 / 1.25.
        assert!((rescore(&p, 3, NeighbourWeight::Paper, 0.5) - 0.8).abs() < 1e-12);
        let e = rescore(&p, 3, NeighbourWeight::Exponential { scale: 1.0 }, 0.5);
        let (w1, w2) = ((-1.0f64).exp(), (-2.0f64).exp());
        assert!((e - 1.0 / (1.0 + w1 + w2)).abs() < 1e-12);
        let veto = Pooled {
            status: Status::Collides,
            pool: vec![],
        };
        assert_eq!(rescore(&veto, 5, NeighbourWeight::Paper, 0.5), 0.0);
        let none = Pooled {
            status: Status::NoMatch,
            pool: vec![],
        };
        assert_eq!(rescore(&none, 5, NeighbourWeight::Paper, 0.5), 0.5);
    }
}
