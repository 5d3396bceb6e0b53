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

    /// Every level flipped as [`TriGrid::flipped`]: with both flips, the same grasp in its
    /// other frame; with one, its mirror image.
    pub fn flipped(&self, flip_y: bool, flip_z: bool) -> Pyramid {
        Pyramid {
            levels: self
                .levels
                .iter()
                .map(|g| g.flipped(flip_y, flip_z))
                .collect(),
        }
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
///
/// Separable and bit-parallel: "any fine cell occupied" and "any fine cell not empty" are
/// OR-reductions, done along x with per-byte lookup tables (eight fine cells of a row at a
/// time), then along y and z over whole coarse rows. Coarse cells are occupied where the
/// first is set, empty where the second is not.
pub fn downsample(fine: &TriGrid, n_c: usize) -> TriGrid {
    let n_f = fine.n();
    if n_c > 64 || n_f > 256 {
        return downsample_cellwise(fine, n_c);
    }
    let map: Vec<usize> = (0..n_f).map(|f| coarse_index(f, n_f, n_c)).collect();
    // lut[b][byte]: coarse x bits touched by the set bits of fine byte `b` of a row.
    let bytes_per_row = n_f.div_ceil(8);
    let mut lut = vec![[0u64; 256]; bytes_per_row];
    for (b, table) in lut.iter_mut().enumerate() {
        for (v, entry) in table.iter_mut().enumerate() {
            let mut m = 0u64;
            for bit in 0..8 {
                let f = 8 * b + bit;
                if f < n_f && v >> bit & 1 == 1 {
                    m |= 1 << map[f];
                }
            }
            *entry = m;
        }
    }
    let occ = fine.occupied_words();
    let emp = fine.empty_words();
    // The n_f bits of fine row (j, k) of `words`, as a u64 / u128 / u256 chunked into bytes.
    let row_bits = |words: &[u64], row: usize, negate: bool, out: &mut [u8]| {
        let start = row * n_f;
        for (b, byte) in out.iter_mut().enumerate() {
            let bit = start + 8 * b;
            let (w, o) = (bit / 64, bit % 64);
            let mut v = words[w] >> o;
            if o > 56 && w + 1 < words.len() {
                v |= words[w + 1] << (64 - o);
            }
            let mut x = (v & 0xff) as u8;
            if negate {
                x = !x;
            }
            let valid = (n_f - 8 * b).min(8);
            if valid < 8 {
                x &= (1u8 << valid) - 1;
            }
            *byte = x;
        }
    };
    // Coarse rows indexed (cj, ck), each a u64 of n_c bits.
    let mut any_occ = vec![0u64; n_c * n_c];
    let mut not_empty = vec![0u64; n_c * n_c];
    let mut buf = vec![0u8; bytes_per_row];
    for k in 0..n_f {
        for j in 0..n_f {
            let row = j + n_f * k;
            let dst = map[j] + n_c * map[k];
            row_bits(occ, row, false, &mut buf);
            any_occ[dst] |= buf
                .iter()
                .enumerate()
                .fold(0, |m, (b, &x)| m | lut[b][x as usize]);
            row_bits(emp, row, true, &mut buf);
            not_empty[dst] |= buf
                .iter()
                .enumerate()
                .fold(0, |m, (b, &x)| m | lut[b][x as usize]);
        }
    }
    let wc = words_for(n_c);
    let mut words = vec![0u64; 2 * wc];
    let full = if n_c == 64 {
        u64::MAX
    } else {
        (1u64 << n_c) - 1
    };
    for r in 0..n_c * n_c {
        let o = any_occ[r];
        let e = !not_empty[r] & full & !o;
        let start = r * n_c;
        for (bits, base) in [(o, 0usize), (e, wc)] {
            if bits == 0 {
                continue;
            }
            let (w, off) = (start / 64, start % 64);
            words[base + w] |= bits << off;
            if off + n_c > 64 {
                words[base + w + 1] |= bits >> (64 - off);
            }
        }
    }
    TriGrid::from_raw(n_c, words)
}

/// [`downsample`] cell by cell (for sizes the bit-parallel path does not cover).
pub fn downsample_cellwise(fine: &TriGrid, n_c: usize) -> TriGrid {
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
