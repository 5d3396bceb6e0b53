//! Matching a query pyramid against a database: hierarchical pruning (the paper's method)
//! and an exhaustive k-nearest-neighbour scan (for validation).
//!
//! **Pruned.** Levels are matched coarse to fine. At each level every surviving candidate's
//! cell distance `b_j` is computed; candidates over the level's limit are dropped, the
//! running distance `Σ w_i b_i` is updated, and the best `keep` (by [`RankBy`]) go on. At the
//! finest level the running distance is the full `d` and the survivors are the neighbour
//! pool. Candidates are visited best-first, and a candidate's count stops early once its
//! partial distance can no longer place it within the limit or among the `keep` best so far:
//! this changes no result (mismatch counts only grow) but skips most of the finest level.
//!
//! **Exhaustive.** `d` over every level for every entry, no limits, the `k` smallest.
//!
//! Ties are broken by entry index, so results are a pure function of the inputs: the same
//! for any thread count and for any kernel.

use std::cmp::Ordering;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::config::{LimitTarget, MatchConfig, RankBy};
use crate::database::DatabaseView;
use crate::distance::{EntryWords, Kernel, LevelCost, WordMask};
use crate::error::CoreError;
use crate::gripper::{Gripper, GripperMask};
use crate::pyramid::Pyramid;
use crate::score::graspable_score;
use crate::topk::{Keyed, TopK};

/// How a query is matched.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum MatchMode {
    /// The paper's coarse-to-fine pruning with per-level limits.
    #[default]
    Pruned,
    /// Exact `d` against every entry, no limits, the true `k` nearest (`k` = the finest
    /// level's `keep`).
    Exhaustive,
}

/// What the score of a query rests on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Scored from its neighbour pool.
    Matched,
    /// The query has no known cell: scored `fallback_score` (0.5) without matching.
    AllUnknown,
    /// No database grid was within the limits: scored `fallback_score` (0.5).
    NoMatch,
    /// Occupied cells lie in a finger or the palm, so the open gripper collides with what
    /// was seen: scored 0 without matching (only with `MatchConfig::collision_veto`).
    Collides,
}

/// One database grid in a query's neighbour pool.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Neighbour {
    /// Index of the entry in the database.
    pub entry: u32,
    /// Total distance `d` to the query.
    pub distance: f64,
    /// Weight in the score (eq. 3).
    pub weight: f64,
    /// The entry's label (success probability, 1 = good).
    pub label: f32,
}

/// The evaluation of one query grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// The graspable feature score in [0, 1].
    pub score: f64,
    /// What the score rests on.
    pub status: Status,
    /// Fraction of the query's finest-level cells that are known.
    pub known_fraction: f64,
    /// The neighbour pool, nearest first.
    pub neighbours: Vec<Neighbour>,
}

/// A candidate during pruning: entry index and running distance.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    entry: u32,
    /// Which copy of the query (0: the query itself; see `MatchConfig::symmetry`).
    copy: u8,
    running: f64,
}

/// A heap item ordered by `(key, entry)`, largest on top.
#[derive(Debug, Clone, Copy)]
struct Ranked {
    key: f64,
    cand: Candidate,
}

impl PartialEq for Ranked {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for Ranked {}
impl PartialOrd for Ranked {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Ranked {
    fn cmp(&self, other: &Self) -> Ordering {
        self.key
            .total_cmp(&other.key)
            .then(self.cand.entry.cmp(&other.cand.entry))
            .then(self.cand.copy.cmp(&other.cand.copy))
    }
}

impl Keyed for Ranked {
    fn key(&self) -> f64 {
        self.key
    }
}

/// Slack added to early-exit bounds so that rounding in the bound can never drop a
/// candidate that the exact comparison would keep. Distances are sums of at most 2²⁴ small
/// terms, far above this relative precision.
fn loosen(bound: f64) -> f64 {
    if bound.is_finite() {
        bound + bound.abs() * 1e-9 + 1e-9
    } else {
        bound
    }
}

/// Matches query pyramids against a database.
#[derive(Debug, Clone)]
pub struct Matcher<'a> {
    db: DatabaseView<'a>,
    config: MatchConfig,
    mask: GripperMask,
    /// Finest-level cells in a finger or the palm (one bit per cell), for the collision veto.
    body: Vec<u64>,
    costs: Vec<LevelCost>,
    kernel: Kernel,
}

impl<'a> Matcher<'a> {
    /// A matcher of `db` with parameters `config` (validated here) and the gripper whose
    /// volume weighs more in the distance.
    ///
    /// Fails when the parameters are invalid or describe another grid than the database's.
    pub fn new(
        db: DatabaseView<'a>,
        config: MatchConfig,
        gripper: &Gripper,
    ) -> Result<Self, CoreError> {
        let config = config.validated()?;
        gripper.validate()?;
        let spec = config.spec()?;
        if &spec != db.spec() {
            return Err(CoreError::ShapeMismatch(format!(
                "matching parameters describe a {} m grid at {:?} cells, the database holds {} m at {:?}",
                spec.side_m(),
                spec.levels(),
                db.spec().side_m(),
                db.spec().levels()
            )));
        }
        let mask = GripperMask::for_region(&spec, gripper, config.gripper_region);
        let boxes = gripper.boxes();
        let body = crate::gripper::cell_bits(&spec, 0, |c| boxes.body_contains(c));
        let costs = config
            .levels
            .iter()
            .map(|l| {
                if l.gripper_weighted {
                    LevelCost {
                        inside: config.gripper_weight_inside,
                        outside: config.gripper_weight_outside,
                    }
                } else {
                    LevelCost::UNIFORM
                }
            })
            .collect();
        Ok(Self {
            db,
            config,
            mask,
            body,
            costs,
            kernel: Kernel::detect(),
        })
    }

    /// Uses `kernel` instead of the detected one (for benchmarks and tests).
    pub fn with_kernel(mut self, kernel: Kernel) -> Self {
        self.kernel = kernel;
        self
    }

    /// The kernel in use.
    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    /// The validated parameters.
    pub fn config(&self) -> &MatchConfig {
        &self.config
    }

    /// The database.
    pub fn database(&self) -> &DatabaseView<'a> {
        &self.db
    }

    /// The gripper mask in use.
    pub fn mask(&self) -> &GripperMask {
        &self.mask
    }

    fn check_query(&self, q: &Pyramid) -> Result<(), CoreError> {
        let spec = self.db.spec();
        if !q.fits(spec) {
            return Err(CoreError::ShapeMismatch(format!(
                "query pyramid levels {:?} do not match the database's {:?}",
                q.levels().iter().map(|g| g.n()).collect::<Vec<_>>(),
                spec.levels()
            )));
        }
        Ok(())
    }

    fn mask_for(&self, level: usize) -> Option<&WordMask> {
        self.config.levels[level]
            .gripper_weighted
            .then(|| self.mask.level(level))
    }

    /// Scores one query with the paper's pruning.
    pub fn evaluate(&self, q: &Pyramid) -> Result<Evaluation, CoreError> {
        self.evaluate_with(q, MatchMode::Pruned)
    }

    /// Scores one query in `mode`.
    pub fn evaluate_with(&self, q: &Pyramid, mode: MatchMode) -> Result<Evaluation, CoreError> {
        self.evaluate_excluding(q, mode, 0..0)
    }

    /// Scores one query in `mode` as if the entries `excluded` (a range of indices, e.g. one
    /// grasp, or every grasp of one object) were not in the database: the leave-one-out
    /// protocols of the experiments.
    pub fn evaluate_excluding(
        &self,
        q: &Pyramid,
        mode: MatchMode,
        excluded: std::ops::Range<u32>,
    ) -> Result<Evaluation, CoreError> {
        self.check_query(q)?;
        let known_fraction = q.finest().known_fraction();
        let fallback = |status| Evaluation {
            score: self.config.fallback_score,
            status,
            known_fraction,
            neighbours: Vec::new(),
        };
        match self.unmatched_status(q) {
            Some(Status::Collides) => {
                return Ok(Evaluation {
                    score: 0.0,
                    status: Status::Collides,
                    known_fraction,
                    neighbours: Vec::new(),
                });
            }
            Some(status) => return Ok(fallback(status)),
            None => {}
        }
        let pool = match mode {
            MatchMode::Pruned => self.pruned_pool_excluding(q, excluded),
            MatchMode::Exhaustive => {
                let copies = self.copies(q);
                let qs: Vec<&Pyramid> = std::iter::once(q).chain(copies.iter()).collect();
                self.exhaustive_pool_copies(&qs, &[qs.len()], self.config.neighbours(), excluded)
                    .pop()
                    .unwrap_or_default()
            }
        };
        Ok(self.scored(pool, known_fraction))
    }

    /// The evaluation of a query whose neighbour pool is `pool` (nearest first).
    fn scored(&self, pool: Vec<(u32, f64)>, known_fraction: f64) -> Evaluation {
        if pool.is_empty() {
            return Evaluation {
                score: self.config.fallback_score,
                status: Status::NoMatch,
                known_fraction,
                neighbours: Vec::new(),
            };
        }
        let distances: Vec<f64> = pool.iter().map(|&(_, d)| d).collect();
        let weights = self.config.neighbour_weight.weights(&distances);
        let neighbours: Vec<Neighbour> = pool
            .iter()
            .zip(&weights)
            .map(|(&(entry, distance), &weight)| Neighbour {
                entry,
                distance,
                weight,
                label: self.db.label(entry as usize),
            })
            .collect();
        let score = graspable_score(neighbours.iter().map(|n| (n.weight, n.label as f64)))
            .unwrap_or(self.config.fallback_score);
        Evaluation {
            score,
            status: Status::Matched,
            known_fraction,
            neighbours,
        }
    }

    /// Why `q` is scored without reading the database, if it is:
    /// [`Status::AllUnknown`] when no level knows a cell, [`Status::Collides`] when the
    /// collision veto is on and stops it; `None` when it is matched.
    pub fn unmatched_status(&self, q: &Pyramid) -> Option<Status> {
        // Judged on every level: a pyramid given level by level may know coarse cells only.
        if q.levels().iter().all(|g| g.is_all_unknown()) {
            Some(Status::AllUnknown)
        } else if self.config.collision_veto && self.collides(q) {
            Some(Status::Collides)
        } else {
            None
        }
    }

    /// True when at least `collision_veto_cells` occupied finest cells of `q` lie in a
    /// finger or the palm (the test of
    /// [`MatchConfig::collision_veto`](crate::MatchConfig::collision_veto)).
    pub fn collides(&self, q: &Pyramid) -> bool {
        let need = self.config.collision_veto_cells;
        let mut found = 0u32;
        for (o, b) in q.finest().occupied_words().iter().zip(&self.body) {
            found += (o & b).count_ones();
            if found >= need {
                return true;
            }
        }
        false
    }

    /// Scores many queries in parallel (rayon); each query is matched on one thread, so the
    /// results do not depend on the number of threads.
    pub fn evaluate_many(
        &self,
        queries: &[Pyramid],
        mode: MatchMode,
    ) -> Result<Vec<Evaluation>, CoreError> {
        match mode {
            MatchMode::Pruned => queries
                .par_iter()
                .map(|q| self.evaluate_with(q, mode))
                .collect(),
            // A group of queries shares each pass over the database (as FAISS's flat scan
            // blocks its queries): a block of entries is compared with every query of the
            // group while it is in cache, so the group reads the database once, not once
            // a query. The same sums in the same order: the same results.
            MatchMode::Exhaustive => {
                let groups: Vec<Vec<Evaluation>> = queries
                    .par_chunks(self.exhaustive_group(queries.len()))
                    .map(|group| self.exhaustive_scan_group(group))
                    .collect::<Result<_, _>>()?;
                Ok(groups.into_iter().flatten().collect())
            }
        }
    }

    /// How many of `queries` queries [`evaluate_many`](Self::evaluate_many) scans the
    /// database for together in [`MatchMode::Exhaustive`] on the current rayon pool:
    /// [`EXHAUSTIVE_GROUP`] query pyramids (with their symmetric copies), and no fewer
    /// groups than threads while there are queries to share.
    pub fn exhaustive_group(&self, queries: usize) -> usize {
        let per_query = self.config.symmetry.flips().len();
        let threads = rayon::current_num_threads().max(1);
        (EXHAUSTIVE_GROUP / per_query)
            .min(queries.div_ceil(threads))
            .max(1)
    }

    /// [`evaluate_with`](Self::evaluate_with) in [`MatchMode::Exhaustive`] of every query
    /// of `group`, in one pass over the database.
    fn exhaustive_scan_group(&self, group: &[Pyramid]) -> Result<Vec<Evaluation>, CoreError> {
        let mut out: Vec<Option<Evaluation>> = Vec::with_capacity(group.len());
        let mut copies: Vec<Vec<Pyramid>> = Vec::new();
        let mut scanned: Vec<(usize, f64)> = Vec::new();
        for (i, q) in group.iter().enumerate() {
            self.check_query(q)?;
            let known_fraction = q.finest().known_fraction();
            match self.unmatched_status(q) {
                Some(_) => out.push(Some(self.evaluate_with(q, MatchMode::Exhaustive)?)),
                None => {
                    out.push(None);
                    copies.push(self.copies(q));
                    scanned.push((i, known_fraction));
                }
            }
        }
        let mut qs: Vec<&Pyramid> = Vec::new();
        let mut counts = Vec::with_capacity(scanned.len());
        for (&(i, _), c) in scanned.iter().zip(&copies) {
            qs.push(&group[i]);
            qs.extend(c.iter());
            counts.push(1 + c.len());
        }
        let pools = self.exhaustive_pool_copies(&qs, &counts, self.config.neighbours(), 0..0);
        for ((i, known_fraction), pool) in scanned.into_iter().zip(pools) {
            out[i] = Some(self.scored(pool, known_fraction));
        }
        Ok(out.into_iter().flatten().collect())
    }

    /// The pruned neighbour pool of `q`: `(entry, d)` nearest first. `q` must have the
    /// database's shape.
    pub fn pruned_pool(&self, q: &Pyramid) -> Vec<(u32, f64)> {
        self.pruned_pool_excluding(q, 0..0)
    }

    /// [`pruned_pool`](Self::pruned_pool) without the entries in `excluded`.
    ///
    /// With symmetric copies (`MatchConfig::symmetry`) every `(entry, copy)` pair is a
    /// candidate and the pairs share each level's keep count, so that the copies cost
    /// little more than one query; the finest level keeps `keep` pairs per copy, and each
    /// entry then stands once, at its nearest copy ([`crate::reference::pruned_copies`]).
    pub fn pruned_pool_excluding(
        &self,
        q: &Pyramid,
        excluded: std::ops::Range<u32>,
    ) -> Vec<(u32, f64)> {
        let copies = self.copies(q);
        let qs: Vec<&Pyramid> = std::iter::once(q).chain(copies.iter()).collect();
        let levels = self.config.levels.len();
        let coarsest = levels - 1;
        let mut cands = match self.prune_coarsest_by_count(&qs, excluded.clone()) {
            Some(kept) => kept,
            None => {
                let all: Vec<Candidate> = (0..self.db.len() as u32)
                    .filter(|e| !excluded.contains(e))
                    .flat_map(|entry| {
                        (0..qs.len() as u8).map(move |copy| Candidate {
                            entry,
                            copy,
                            running: 0.0,
                        })
                    })
                    .collect();
                self.prune_level(&qs, coarsest, &all)
            }
        };
        for level in (0..coarsest).rev() {
            if cands.is_empty() {
                break;
            }
            cands = self.prune_level(&qs, level, &cands);
        }
        if qs.len() > 1 {
            let mut seen = std::collections::HashSet::with_capacity(cands.len());
            cands.retain(|c| seen.insert(c.entry));
            cands.truncate(self.config.neighbours());
        }
        cands.iter().map(|c| (c.entry, c.running)).collect()
    }

    /// The query's symmetric copies (`MatchConfig::symmetry`), the query itself not
    /// included.
    fn copies(&self, q: &Pyramid) -> Vec<Pyramid> {
        self.config.symmetry.flips()[1..]
            .iter()
            .map(|&(fy, fz)| q.flipped(fy, fz))
            .collect()
    }

    /// How many `(entry, copy)` pairs level `level` keeps with `copies` copies: the finest
    /// level keeps its count per copy, so that the entries left after each keeps its
    /// nearest copy are still `keep`.
    fn keep_at(&self, level: usize, copies: usize) -> usize {
        let keep = self.config.levels[level].keep;
        if level == 0 {
            keep.saturating_mul(copies)
        } else {
            keep
        }
    }

    /// [`prune_level`](Self::prune_level) at the coarsest level over every `(entry, copy)`
    /// pair, by counting: when that level's distance is a plain mismatch count (no gripper
    /// weighting) and the ranking key grows strictly with it, the kept pairs are those of
    /// the smallest counts, ties in `(entry, copy)` order, so a histogram of counts picks
    /// them and a counting sort orders them, with no comparison sort and no heap: the same
    /// pairs in the same order as `prune_level`. `None` when the level is weighted (the
    /// caller then prunes it the general way).
    fn prune_coarsest_by_count(
        &self,
        qs: &[&Pyramid],
        excluded: std::ops::Range<u32>,
    ) -> Option<Vec<Candidate>> {
        let level = self.config.levels.len() - 1;
        let params = &self.config.levels[level];
        let w = params.weight;
        let plain_count = self.mask_for(level).is_none() && self.costs[level] == LevelCost::UNIFORM;
        let key_grows = match self.config.rank_by {
            RankBy::LevelDistance => true,
            RankBy::RunningDistance => w.is_normal(),
        };
        if !(plain_count && key_grows) {
            return None;
        }
        let keep = self.keep_at(level, qs.len());
        let max_count = self.db.spec().levels()[level].pow(3);
        // Whether a count is within the level's limit: the same arithmetic as
        // `prune_level` with a running distance of 0, once per possible count.
        let admitted: Vec<bool> = (0..=max_count)
            .map(|t| {
                let b = t as f64;
                let running = 0.0 + w * b;
                !match self.config.limit_applies_to {
                    LimitTarget::LevelDistance => b > params.limit,
                    LimitTarget::RunningDistance => running > params.limit,
                }
            })
            .collect();
        // With an index, only the entries whose bound can reach the kept counts are counted;
        // it needs the admitted counts to be those up to a largest (they are: the limit bounds
        // a quantity that grows with the count), else the full count below decides.
        let leading = admitted.iter().take_while(|&&a| a).count();
        if let Some(index) = self.db.index()
            && admitted[leading..].iter().all(|&a| !a)
        {
            let Some(largest) = leading.checked_sub(1) else {
                return Some(Vec::new());
            };
            let words: Vec<&[u64]> = qs.iter().map(|q| q.level(level).words()).collect();
            let mut kept = index.select(self.kernel, &words, keep, largest as u32, excluded);
            if level == 0 {
                // The only level: its order is the pool's, (count, entry, copy) as below.
                kept.sort_unstable();
            }
            return Some(
                kept.into_iter()
                    .map(|(t, entry, copy)| Candidate {
                        entry,
                        copy,
                        running: 0.0 + w * t as f64,
                    })
                    .collect(),
            );
        }
        let n = self.db.len();
        let copies = qs.len();
        let level_words = self.db.level_words(level);
        // Totals of every pair, entry-major (entry * copies + copy).
        let mut totals = vec![0u32; n * copies];
        let mut one = Vec::with_capacity(n);
        for (copy, q) in qs.iter().enumerate() {
            self.kernel
                .totals_each(q.level(level).words(), level_words, &mut one);
            for (slot, &t) in totals.iter_mut().skip(copy).step_by(copies).zip(&one) {
                *slot = t;
            }
        }
        // The pairs outside `excluded`, in (entry, copy) order: two runs of `totals`.
        let cut = |i: u32| (i as usize).min(n) * copies;
        let resume = cut(excluded.end.max(excluded.start));
        let runs = [
            (0, &totals[..cut(excluded.start)]),
            (resume, &totals[resume..]),
        ];
        let mut hist = vec![0usize; max_count + 1];
        for (_, run) in runs {
            for &t in run {
                let t = (t as usize).min(max_count);
                if admitted[t] {
                    hist[t] += 1;
                }
            }
        }
        // The largest count kept, and how many pairs of that count get in.
        let mut taken = 0usize;
        let mut last = None;
        for (t, &h) in hist.iter().enumerate() {
            if h == 0 {
                continue;
            }
            last = Some((t, (keep - taken).min(h)));
            taken += h.min(keep - taken);
            if taken == keep {
                break;
            }
        }
        let Some((last_t, last_quota)) = last else {
            return Some(Vec::new());
        };
        // Counting sort of the kept pairs: each count's pairs in traversal order.
        let mut start = vec![0usize; last_t + 2];
        for t in 0..=last_t {
            let h = if t == last_t { last_quota } else { hist[t] };
            start[t + 1] = start[t] + h;
        }
        let mut out = vec![
            Candidate {
                entry: 0,
                copy: 0,
                running: 0.0,
            };
            start[last_t + 1]
        ];
        let mut next = start.clone();
        for (first, run) in runs {
            for (i, &t) in run.iter().enumerate() {
                let t = t as usize;
                // A full bucket is the last count's, past its quota: later in (entry, copy).
                if t > last_t || !admitted[t] || next[t] == start[t + 1] {
                    continue;
                }
                let pair = first + i;
                out[next[t]] = Candidate {
                    entry: (pair / copies) as u32,
                    copy: (pair % copies) as u8,
                    running: 0.0 + w * t as f64,
                };
                next[t] += 1;
            }
        }
        Some(out)
    }

    fn prune_level(&self, qs: &[&Pyramid], level: usize, cands: &[Candidate]) -> Vec<Candidate> {
        let params = &self.config.levels[level];
        let cost = self.costs[level];
        let w = params.weight;
        let mask = self.mask_for(level);
        let mut top = TopK::new(self.keep_at(level, qs.len()));
        for (i, &c) in cands.iter().enumerate() {
            if let Some(next) = cands.get(i + PREFETCH_AHEAD) {
                prefetch(self.db.entry_words(level, next.entry as usize).words);
            }
            let qw = qs[c.copy as usize].level(level).words();
            // The largest level distance b that can still keep this candidate.
            let by_limit = match self.config.limit_applies_to {
                LimitTarget::LevelDistance => params.limit,
                LimitTarget::RunningDistance => bound_on_b(params.limit, c.running, w),
            };
            let threshold = top.threshold();
            let by_rank = match self.config.rank_by {
                RankBy::LevelDistance => threshold,
                RankBy::RunningDistance => bound_on_b(threshold, c.running, w),
            };
            let bound = loosen(by_limit.min(by_rank));
            let ew = self.db.entry_words(level, c.entry as usize);
            let Some(counts) = self.kernel.counts_bounded(qw, ew, mask, cost, bound) else {
                continue;
            };
            let b = cost.distance(counts);
            let running = c.running + w * b;
            let over = match self.config.limit_applies_to {
                LimitTarget::LevelDistance => b > params.limit,
                LimitTarget::RunningDistance => running > params.limit,
            };
            if over {
                continue;
            }
            let key = match self.config.rank_by {
                RankBy::LevelDistance => b,
                RankBy::RunningDistance => running,
            };
            top.offer(Ranked {
                key,
                cand: Candidate {
                    entry: c.entry,
                    copy: c.copy,
                    running,
                },
            });
        }
        // The finest level's order is the pool's, (key, entry, copy); a coarser level's only
        // the next level's visiting order (best first for its early exit), which changes no
        // result, so ties there may come in any order.
        let kept = if level == 0 {
            top.into_sorted()
        } else {
            top.into_key_order()
        };
        kept.into_iter().map(|r| r.cand).collect()
    }

    /// The exact `k` nearest entries by total distance `d`, no limits: `(entry, d)` nearest
    /// first.
    pub fn exhaustive_pool(&self, q: &Pyramid, k: usize) -> Vec<(u32, f64)> {
        self.exhaustive_pool_excluding(q, k, 0..0)
    }

    /// [`exhaustive_pool`](Self::exhaustive_pool) without the entries in `excluded`.
    pub fn exhaustive_pool_excluding(
        &self,
        q: &Pyramid,
        k: usize,
        excluded: std::ops::Range<u32>,
    ) -> Vec<(u32, f64)> {
        self.exhaustive_pool_copies(&[q], &[1], k, excluded)
            .pop()
            .unwrap_or_default()
    }

    /// The exact `k` nearest entries of each of several queries, in one pass over the
    /// database: `qs` holds each query followed by its symmetric copies, `per_query[j]`
    /// pyramids for query `j`. Each entry is read from memory once and compared with every
    /// pyramid while it is in cache. A query's pool is each of its copies' `k` nearest
    /// merged, each entry at its smallest distance (an entry among the `k` nearest by its
    /// smallest distance is among the `k` nearest of the copy that gives it); the property
    /// tests hold it to the plain minimum over copies of every entry.
    fn exhaustive_pool_copies(
        &self,
        qs: &[&Pyramid],
        per_query: &[usize],
        k: usize,
        excluded: std::ops::Range<u32>,
    ) -> Vec<Vec<(u32, f64)>> {
        let n = self.db.len();
        // d of every (entry, copy), summed coarse to fine like `total_distance`, one level
        // at a time: each level's slice is streamed from memory once, in order, a block of
        // entries at a time that every copy is compared with while it is in cache.
        let copies = qs.len();
        let mut d = vec![0.0f64; n * copies];
        let mut counts = Vec::with_capacity(EXHAUSTIVE_BLOCK);
        for level in (0..self.config.levels.len()).rev() {
            let w = self.config.levels[level].weight;
            let cost = self.costs[level];
            let all = self.db.level_words(level);
            let stride = all.encoding.words_per_grid(self.db.spec().levels()[level]);
            for (b, block) in all.words.chunks(stride * EXHAUSTIVE_BLOCK).enumerate() {
                let first = b * EXHAUSTIVE_BLOCK;
                for (copy, q) in qs.iter().enumerate() {
                    let words = EntryWords {
                        encoding: all.encoding,
                        words: block,
                    };
                    self.kernel.counts_each(
                        q.level(level).words(),
                        words,
                        self.mask_for(level),
                        &mut counts,
                    );
                    for (i, &c) in counts.iter().enumerate() {
                        d[(first + i) * copies + copy] += w * cost.distance(c);
                    }
                }
            }
        }
        let mut pools = Vec::with_capacity(per_query.len());
        let mut start = 0;
        for &m in per_query {
            let mut top = TopK::new(k.max(1));
            for entry in 0..n {
                if excluded.contains(&(entry as u32)) {
                    continue;
                }
                let at = entry * copies + start;
                let d = d[at..at + m].iter().copied().fold(f64::INFINITY, f64::min);
                top.offer(Ranked {
                    key: d,
                    cand: Candidate {
                        entry: entry as u32,
                        copy: 0,
                        running: d,
                    },
                });
            }
            start += m;
            pools.push(match k {
                0 => Vec::new(),
                _ => top
                    .into_sorted()
                    .into_iter()
                    .map(|r| (r.cand.entry, r.key))
                    .collect(),
            });
        }
        pools
    }

    /// The total distance `d = Σ_j w_j b_j` between `q` and entry `entry`, summed coarse to
    /// fine (the order pruning accumulates it in, so both give the same bits).
    pub fn total_distance(&self, q: &Pyramid, entry: usize) -> f64 {
        let mut d = 0.0;
        for level in (0..self.config.levels.len()).rev() {
            d += self.config.levels[level].weight * self.level_distance(q, entry, level);
        }
        d
    }

    /// The cell distance `b_j` between `q` and entry `entry` at level `level`.
    pub fn level_distance(&self, q: &Pyramid, entry: usize, level: usize) -> f64 {
        let counts = self.kernel.counts(
            q.level(level).words(),
            self.db.entry_words(level, entry),
            self.mask_for(level),
        );
        self.costs[level].distance(counts)
    }
}

/// How many candidates ahead of the one being counted the next entry's words are
/// requested from memory.
const PREFETCH_AHEAD: usize = 4;

/// Entries of one level the exhaustive scan compares with every copy of a query before it
/// moves on: 16 finest grids of perfect information are 128 KiB, well inside a core's L2.
const EXHAUSTIVE_BLOCK: usize = 16;

/// Query pyramids (queries times their symmetric copies) [`Matcher::evaluate_many`] scans
/// the database for together in [`MatchMode::Exhaustive`]: a block of entries read once
/// serves them all, so that two threads no longer each stream the whole database once a
/// query (their memory traffic, not the kernel, bounded the scan); 8 finest grids with the
/// block still fit L2 (8 queries of the paper's settings, 2 with four copies each: 8 queries
/// of four copies measured 7.4 against 8.2 GB/s one query a pass).
pub const EXHAUSTIVE_GROUP: usize = 8;

/// Asks the CPU to start loading the first cache lines of `words`: candidates are visited
/// best-first, in no memory order, so each entry's block would otherwise start with a
/// cache miss that no hardware prefetcher predicts. A hint only: no effect on results.
#[inline(always)]
fn prefetch(words: &[u64]) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        // 16 lines (1 KiB): enough for the hardware prefetcher to take over the stream.
        for line in words.chunks(8).take(16) {
            // SAFETY: SSE is part of the x86-64 baseline, and a prefetch never faults or
            // writes, whatever the address; this one is inside a live slice anyway.
            unsafe { _mm_prefetch::<_MM_HINT_T0>(line.as_ptr().cast()) };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = words;
}

/// The largest `b` with `running + w * b <= limit`.
fn bound_on_b(limit: f64, running: f64, w: f64) -> f64 {
    if !limit.is_finite() {
        return limit;
    }
    if w > 0.0 {
        (limit - running) / w
    } else if running <= limit {
        f64::INFINITY
    } else {
        -1.0
    }
}
