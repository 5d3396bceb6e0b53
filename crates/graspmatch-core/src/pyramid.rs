//! Multi-resolution pyramids of tri-state grids.
//!
//! Every coarser level is computed from the finest one by the paper's rule: a coarse cell
//! is **occupied** if any fine cell in it is occupied, **empty** if all of its fine cells are
//! empty, and **unknown** otherwise.
//!
//! Which fine cells a coarse cell holds: because 40 → 25 is not an integer ratio, a fine
//! cell belongs to the one coarse cell that holds its *centre*. Along one axis, fine cell
//! `f` of `n_f` goes to coarse cell `floor((f + 0.5) * n_c / n_f)`. Every coarse cell gets at
//! least one fine cell (a coarse cell is wider than a fine cell, so it holds at least one
//! fine centre) and every fine cell goes to exactly one coarse cell. For integer ratios
//! (40 → 10, 40 → 5) this is the usual block of `r`³ fine cells.

use crate::error::CoreError;
use crate::grid::{TriGrid, words_for};
use crate::spec::GridSpec;

/// The coarse index along one axis of fine index `f` (`n_f` → `n_c` cells a side).
#[inline]
pub fn coarse_index(f: usize, n_f: usize, n_c: usize) -> usize {
    ((2 * f + 1) * n_c) / (2 * n_f)
}

/// A grid at every level of a [`GridSpec`], finest first.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Pyramid {
    levels: Vec<TriGrid>,
}

impl Pyramid {
    /// Builds the coarser levels of `spec` from the finest grid.
    ///
    /// Fails when `finest` does not have `spec.finest()` cells a side.
    pub fn from_finest(spec: &GridSpec, finest: TriGrid) -> Result<Self, CoreError> {
        if finest.n() != spec.finest() {
            return Err(CoreError::ShapeMismatch(format!(
                "finest grid has {} cells a side, the spec wants {}",
                finest.n(),
                spec.finest()
            )));
        }
        let mut levels = Vec::with_capacity(spec.level_count());
        for &n_c in &spec.levels()[1..] {
            levels.push(downsample(&finest, n_c));
        }
        levels.insert(0, finest);
        Ok(Self { levels })
    }

    /// A pyramid from grids already computed for every level (e.g. read from a database).
    /// Only the sizes are checked against `spec`; the levels are trusted to be consistent.
    pub fn from_levels(spec: &GridSpec, levels: Vec<TriGrid>) -> Result<Self, CoreError> {
        if !fits(&levels, spec) {
            return Err(CoreError::ShapeMismatch(format!(
                "pyramid levels {:?} do not match the spec's {:?}",
                levels.iter().map(TriGrid::n).collect::<Vec<_>>(),
                spec.levels()
            )));
        }
        Ok(Self { levels })
    }

    /// True when the pyramid has the levels of `spec` (same count, same cells a side).
    pub fn fits(&self, spec: &GridSpec) -> bool {
        fits(&self.levels, spec)
    }

    /// The grid of level `level` (0 = finest).
    pub fn level(&self, level: usize) -> &TriGrid {
        &self.levels[level]
    }

    /// All levels, finest first.
    pub fn levels(&self) -> &[TriGrid] {
        &self.levels
    }

    /// The finest grid.
    pub fn finest(&self) -> &TriGrid {
        &self.levels[0]
    }

    /// Number of `u64` words the pyramid occupies, all levels.
    pub fn word_count(&self) -> usize {
        self.levels.iter().map(|g| g.words().len()).sum()
    }
}

fn fits(levels: &[TriGrid], spec: &GridSpec) -> bool {
    levels.len() == spec.level_count() && levels.iter().zip(spec.levels()).all(|(g, &n)| g.n() == n)
}

/// Downsamples `fine` to `n_c` cells a side by the paper's rule (see the module doc).
pub fn downsample(fine: &TriGrid, n_c: usize) -> TriGrid {
    let n_f = fine.n();
    let map: Vec<usize> = (0..n_f).map(|f| coarse_index(f, n_f, n_c)).collect();
    let wc = words_for(n_c);
    // any_occ: some fine cell occupied; not_all_empty: some fine cell not empty.
    let mut any_occ = vec![0u64; wc];
    let mut not_all_empty = vec![0u64; wc];
    let occ = fine.occupied_words();
    let emp = fine.empty_words();
    let mut idx = 0usize;
    for &ck in &map {
        for &cj in &map {
            let row = n_c * (cj + n_c * ck);
            for &ci in &map {
                let (w, b) = (idx / 64, idx % 64);
                let c = row + ci;
                let o = (occ[w] >> b) & 1;
                let e = (emp[w] >> b) & 1;
                any_occ[c / 64] |= o << (c % 64);
                not_all_empty[c / 64] |= (e ^ 1) << (c % 64);
                idx += 1;
            }
        }
    }
    let cells = n_c * n_c * n_c;
    let mut words = vec![0u64; 2 * wc];
    let mut valid = vec![0u64; wc];
    crate::grid::fill_bits(&mut valid, cells);
    for i in 0..wc {
        words[i] = any_occ[i];
        words[wc + i] = !not_all_empty[i] & valid[i] & !any_occ[i];
    }
    // The invariants hold by construction: the halves are disjoint and padding is zero.
    TriGrid::from_raw(n_c, words)
}
