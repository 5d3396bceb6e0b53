//! Plain reference implementations of the paper's formulas, written for obviousness rather
//! than speed: cell by cell with [`Cell`] values, full sorts at every level.
//!
//! They are the oracle the property tests hold the fast kernels, pyramid and matcher to,
//! and the baseline the benchmarks report speed-ups against. They panic on inconsistent
//! shapes: they are for tests and benchmarks, not for input that users control.

use crate::{Cell, DatabaseView, GridSpec, GripperMask, LimitTarget, MatchConfig, RankBy, TriGrid};

/// `(inside, outside)` mismatch counts, cell by cell.
pub fn mismatches(q: &TriGrid, e: &TriGrid, mask: Option<(&GripperMask, usize)>) -> (u32, u32) {
    assert_eq!(q.n(), e.n());
    let (mut inside, mut outside) = (0, 0);
    for idx in 0..q.cell_count() {
        let p = matches!(
            (q.get_linear(idx), e.get_linear(idx)),
            (Cell::Occupied, Cell::Empty) | (Cell::Empty, Cell::Occupied)
        );
        if p {
            match mask {
                Some((m, level)) if m.contains(level, idx) => inside += 1,
                _ => outside += 1,
            }
        }
    }
    (inside, outside)
}

/// The paper's cell distance `b = Σ_k w_k p_k`, with `w_k` from the config at this level.
pub fn cell_distance(
    config: &MatchConfig,
    mask: &GripperMask,
    level: usize,
    q: &TriGrid,
    e: &TriGrid,
) -> f64 {
    if config.levels[level].gripper_weighted {
        let (i, o) = mismatches(q, e, Some((mask, level)));
        config.gripper_weight_inside * i as f64 + config.gripper_weight_outside * o as f64
    } else {
        let (i, o) = mismatches(q, e, None);
        (i + o) as f64
    }
}

/// A coarse level from the finest by geometry: each fine cell's centre coordinate decides
/// which coarse cell it falls in; then the paper's any-occupied / all-empty rule.
pub fn downsample(spec: &GridSpec, fine: &TriGrid, level: usize) -> TriGrid {
    let n_f = fine.n();
    let n_c = spec.levels()[level];
    let side = spec.side_m() as f64;
    let coarse_of = |f: usize| {
        let centre = -side / 2.0 + (f as f64 + 0.5) * side / n_f as f64;
        (((centre + side / 2.0) / side) * n_c as f64).floor() as usize
    };
    let mut members: Vec<Vec<Cell>> = vec![Vec::new(); n_c * n_c * n_c];
    for k in 0..n_f {
        for j in 0..n_f {
            for i in 0..n_f {
                let c = coarse_of(i) + n_c * (coarse_of(j) + n_c * coarse_of(k));
                members[c].push(fine.get(i, j, k));
            }
        }
    }
    let mut out = TriGrid::unknown(n_c);
    for (idx, cells) in members.iter().enumerate() {
        assert!(!cells.is_empty(), "coarse cell {idx} holds no fine cell");
        let state = if cells.contains(&Cell::Occupied) {
            Cell::Occupied
        } else if cells.iter().all(|&c| c == Cell::Empty) {
            Cell::Empty
        } else {
            Cell::Unknown
        };
        out.set_linear(idx, state);
    }
    out
}

fn entry_grid(db: &DatabaseView<'_>, level: usize, entry: usize) -> TriGrid {
    db.grid(level, entry).expect("valid entry")
}

/// Total distance, summed coarse to fine.
pub fn total_distance(
    config: &MatchConfig,
    mask: &GripperMask,
    db: &DatabaseView<'_>,
    q: &[TriGrid],
    entry: usize,
) -> f64 {
    let mut d = 0.0;
    for level in (0..config.levels.len()).rev() {
        d += config.levels[level].weight
            * cell_distance(
                config,
                mask,
                level,
                &q[level],
                &entry_grid(db, level, entry),
            );
    }
    d
}

/// Exhaustive k nearest: every entry, sorted by `(d, entry)`.
pub fn exhaustive(
    config: &MatchConfig,
    mask: &GripperMask,
    db: &DatabaseView<'_>,
    q: &[TriGrid],
    k: usize,
) -> Vec<(u32, f64)> {
    let mut all: Vec<(u32, f64)> = (0..db.len())
        .map(|e| (e as u32, total_distance(config, mask, db, q, e)))
        .collect();
    all.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    all.truncate(k);
    all
}

/// The paper's hierarchical pruning, level by level with full sorts.
pub fn pruned(
    config: &MatchConfig,
    mask: &GripperMask,
    db: &DatabaseView<'_>,
    q: &[TriGrid],
) -> Vec<(u32, f64)> {
    pruned_copies(config, mask, db, &[q.to_vec()])
}

/// The pruned pool of `q` as the matcher configured by `config` forms it: `q` and the
/// symmetric copies `config.symmetry` names, pruned together ([`pruned_copies`]).
pub fn pruned_symmetric(
    config: &MatchConfig,
    mask: &GripperMask,
    db: &DatabaseView<'_>,
    q: &crate::Pyramid,
) -> Vec<(u32, f64)> {
    let copies: Vec<Vec<TriGrid>> = config
        .symmetry
        .flips()
        .iter()
        .map(|&(y, z)| q.flipped(y, z).levels().to_vec())
        .collect();
    pruned_copies(config, mask, db, &copies)
}

/// Pruning of several copies of one query at once (its symmetric copies, `copies[c]` the
/// levels of copy `c`): every `(entry, copy)` pair is a candidate, the pairs share each
/// level's keep count, except at the finest level, which keeps `keep` times the number of
/// copies; then each entry is kept once, at its best pair, and the pool is cut to `keep`.
/// With one copy this is [`pruned`].
pub fn pruned_copies(
    config: &MatchConfig,
    mask: &GripperMask,
    db: &DatabaseView<'_>,
    copies: &[Vec<TriGrid>],
) -> Vec<(u32, f64)> {
    let mut cands: Vec<(u32, usize, f64)> = (0..copies.len())
        .flat_map(|c| (0..db.len() as u32).map(move |e| (e, c, 0.0)))
        .collect();
    for level in (0..config.levels.len()).rev() {
        let p = &config.levels[level];
        let mut next: Vec<(f64, u32, usize, f64)> = Vec::new();
        for &(entry, copy, running) in &cands {
            let b = cell_distance(
                config,
                mask,
                level,
                &copies[copy][level],
                &entry_grid(db, level, entry as usize),
            );
            let running = running + p.weight * b;
            let over = match config.limit_applies_to {
                LimitTarget::LevelDistance => b > p.limit,
                LimitTarget::RunningDistance => running > p.limit,
            };
            if over {
                continue;
            }
            let key = match config.rank_by {
                RankBy::LevelDistance => b,
                RankBy::RunningDistance => running,
            };
            next.push((key, entry, copy, running));
        }
        next.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
        let keep = if level == 0 {
            p.keep.saturating_mul(copies.len())
        } else {
            p.keep
        };
        next.truncate(keep);
        cands = next.into_iter().map(|(_, e, c, r)| (e, c, r)).collect();
    }
    let mut seen = std::collections::HashSet::new();
    let mut out: Vec<(u32, f64)> = cands
        .into_iter()
        .filter(|&(e, _, _)| seen.insert(e))
        .map(|(e, _, r)| (e, r))
        .collect();
    out.truncate(config.levels.first().map_or(0, |l| l.keep));
    out
}

/// Eq. 3 and 4 as written in the paper.
pub fn score(pool: &[(f64, f32)]) -> f64 {
    let dmin = pool.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
    let dmax = pool.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max);
    let mut num = 0.0;
    let mut den = 0.0;
    for &(d, q) in pool {
        let w = if dmax == dmin {
            1.0
        } else {
            (1.0 - (d - dmin) / (dmax - dmin)).powi(2)
        };
        num += q as f64 * w;
        den += w;
    }
    num / den
}

/// Eq. 4 with the exponential neighbour weight `exp(−(d − dmin) / scale)`, written out.
pub fn score_exponential(pool: &[(f64, f32)], scale: f64) -> f64 {
    let dmin = pool.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
    let mut num = 0.0;
    let mut den = 0.0;
    for &(d, q) in pool {
        let w = (-(d - dmin) / scale).exp();
        num += q as f64 * w;
        den += w;
    }
    num / den
}
