//! Ranking the planner's candidates, matching only those that can be among the grasps it
//! returns.
//!
//! Matching is most of a plan's time, and `plan` returns the best `top_k` grasps only. What
//! a candidate is ranked by is known, before matching, up to its graspable feature score,
//! which lies in [0, 1]: the hybrid is the mean of that score and the baseline's, the
//! calibrated probability a logistic model monotone in it. So every candidate has an upper
//! bound of its ranking value; candidates are matched in the order of their bounds, and
//! matching stops when no candidate left can reach the last returned grasp (or the least
//! score). The grasps returned, their order and the refusals are those of matching every
//! candidate (the tests hold them equal); only the count of candidates matched differs.
//!
//! A calibration that reads the score at a grasp's nearby poses
//! ([`graspmatch_core::Feature::NearbyMatching`]) would cost eight more matches a
//! candidate: candidates are ranked by its screen (the same fit without that feature).
//! Scoring the returned grasps by the full model and ordering them by it was measured and
//! not kept: on the planning benchmark the first grasp held in 0.754 of single-object
//! scenes against 0.769, at 0.89 s a scene against 0.63 (docs/planning.md).

use graspmatch_core::{CoreError, Evaluation, MatchMode, Matcher, Pyramid};
use graspmatch_geometry::Pose;
use rayon::prelude::*;

use crate::holding::Holding;
use crate::planner::{PlanParams, PlanScore};

/// Added to a bound before it is compared: the bound and the value are computed along the
/// same monotone floating-point path, and this is far above any rounding difference.
const BOUND_SLACK: f64 = 1e-9;

/// Candidates matched at a time (in parallel); the bound is checked between batches.
const BATCH: usize = 32;

/// A matched candidate: its index among the candidates, its evaluation and the value it is
/// ranked by.
#[derive(Debug, Clone)]
pub struct Ranked {
    /// Index among the planner's candidates.
    pub index: usize,
    /// Its evaluation by the matcher.
    pub evaluation: Evaluation,
    /// The value it is ranked by ([`PlanParams::score`]), in [0, 1].
    pub value: f64,
}

/// The value a candidate is ranked by under `params`, from its graspable feature score
/// `matching`, the baseline's score and its grid's known share.
pub fn rank_value(
    params: &PlanParams,
    matching: f64,
    baseline: f64,
    known: f64,
    h: &Holding,
) -> f64 {
    match (params.score, &params.calibration) {
        (PlanScore::Matching, _) => matching,
        (PlanScore::Probability, Some(c)) => c
            .screening()
            .probability(&h.features(matching, baseline, known)),
        _ => graspmatch_core::hybrid_score(matching, baseline),
    }
}

/// The largest value [`rank_value`] can give whatever the graspable feature score.
pub fn rank_bound(params: &PlanParams, baseline: f64, known: f64, h: &Holding) -> f64 {
    match (params.score, &params.calibration) {
        (PlanScore::Matching, _) => 1.0,
        (PlanScore::Probability, Some(c)) => c
            .screening()
            .max_probability_over_matching(&h.features(0.0, baseline, known)),
        _ => graspmatch_core::hybrid_score(1.0, baseline),
    }
}

/// Matches the candidates whose ranking could place them among the grasps [`select`]
/// returns, or that decide whether their object is refused (an object is refused when its
/// best candidate scores below `params.min_score`; its candidates are matched until one
/// reaches it, or all are), and returns them best first (ties: more neighbours, then the
/// lower index); the candidates matched are exactly those returned. `objects[i]` is
/// candidate `i`'s object, `base[i]` its baseline score.
pub fn match_bounded(
    matcher: &Matcher<'_>,
    pyramids: &[Pyramid],
    objects: &[usize],
    base: &[f64],
    holdings: &[Holding],
    poses: &[Pose],
    params: &PlanParams,
) -> Result<Vec<Ranked>, CoreError> {
    let n = pyramids.len();
    let known: Vec<f64> = pyramids
        .iter()
        .map(|p| p.finest().known_fraction())
        .collect();
    let bound: Vec<f64> = (0..n)
        .map(|i| rank_bound(params, base[i], known[i], &holdings[i]) + BOUND_SLACK)
        .collect();
    let mut by_bound: Vec<usize> = (0..n).collect();
    by_bound.sort_by(|&a, &b| bound[b].total_cmp(&bound[a]).then(a.cmp(&b)));
    let mut done = vec![false; n];
    let mut ranked: Vec<Ranked> = Vec::with_capacity(n);
    let run = |batch: &[usize], ranked: &mut Vec<Ranked>, done: &mut [bool]| {
        // Each query on one thread, as `Matcher::evaluate_many` does.
        let evals: Vec<Evaluation> = batch
            .par_iter()
            .map(|&i| matcher.evaluate_with(&pyramids[i], MatchMode::Pruned))
            .collect::<Result<_, _>>()?;
        for (&i, e) in batch.iter().zip(evals) {
            done[i] = true;
            let value = rank_value(params, e.score, base[i], known[i], &holdings[i]);
            ranked.push(Ranked {
                index: i,
                evaluation: e,
                value,
            });
        }
        sort_ranked(ranked);
        Ok::<(), CoreError>(())
    };
    // The returned grasps first: in the order of the bounds until none left can reach
    // the last one returned.
    let mut next = 0;
    loop {
        let kept = select(&ranked, poses, params);
        let threshold = match kept.last() {
            Some(&k) if kept.len() >= params.top_k => ranked[k].value.max(params.min_score),
            _ => params.min_score,
        };
        let mut batch = Vec::with_capacity(BATCH);
        while next < n && batch.len() < BATCH {
            let i = by_bound[next];
            if bound[i] < threshold {
                break;
            }
            batch.push(i);
            next += 1;
        }
        if batch.is_empty() {
            break;
        }
        run(&batch, &mut ranked, &mut done)?;
    }
    // Then each object that no matched candidate of its own puts at the least score.
    let objects_n = objects.iter().map(|&o| o + 1).max().unwrap_or(0);
    let mut reached = vec![false; objects_n];
    for r in &ranked {
        reached[objects[r.index]] |= r.value >= params.min_score;
    }
    for (o, reached) in reached.iter_mut().enumerate() {
        let rest: Vec<usize> = by_bound
            .iter()
            .copied()
            .filter(|&i| objects[i] == o && !done[i])
            .collect();
        for batch in rest.chunks(BATCH) {
            if *reached {
                break;
            }
            run(batch, &mut ranked, &mut done)?;
            *reached = ranked
                .iter()
                .any(|r| objects[r.index] == o && r.value >= params.min_score);
        }
    }
    Ok(ranked)
}

/// Matches every candidate and returns them best first, in [`match_bounded`]'s order: the
/// plain path it is held to.
pub fn match_all(
    matcher: &Matcher<'_>,
    pyramids: &[Pyramid],
    base: &[f64],
    holdings: &[Holding],
    params: &PlanParams,
) -> Result<Vec<Ranked>, CoreError> {
    let evals = matcher.evaluate_many(pyramids, MatchMode::Pruned)?;
    let mut ranked: Vec<Ranked> = evals
        .into_iter()
        .enumerate()
        .map(|(i, e)| {
            let known = pyramids[i].finest().known_fraction();
            let value = rank_value(params, e.score, base[i], known, &holdings[i]);
            Ranked {
                index: i,
                evaluation: e,
                value,
            }
        })
        .collect();
    sort_ranked(&mut ranked);
    Ok(ranked)
}

fn sort_ranked(ranked: &mut [Ranked]) {
    ranked.sort_by(|a, b| {
        b.value
            .total_cmp(&a.value)
            .then(
                b.evaluation
                    .neighbours
                    .len()
                    .cmp(&a.evaluation.neighbours.len()),
            )
            .then(a.index.cmp(&b.index))
    });
}

/// The grasps returned from `ranked` (best first): at most `params.top_k`, none below
/// `params.min_score`, none within the suppression distance and angle of a better one
/// kept. Positions in `ranked`; `poses[i]` is candidate `i`'s pose.
pub fn select(ranked: &[Ranked], poses: &[Pose], params: &PlanParams) -> Vec<usize> {
    let mut kept: Vec<usize> = Vec::new();
    for (at, r) in ranked.iter().enumerate() {
        if kept.len() >= params.top_k || r.value < params.min_score {
            break;
        }
        let pose = poses[r.index];
        let duplicate = kept.iter().any(|&k| {
            let kp = poses[ranked[k].index];
            kp.translation.distance(pose.translation) < params.nms_distance_m
                && kp.rotation.angle_between(pose.rotation) < params.nms_angle_rad
        });
        if !duplicate {
            kept.push(at);
        }
    }
    kept
}
