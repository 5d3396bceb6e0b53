//! The bit-packed tri-state voxel grid.

use crate::cell::Cell;
use crate::error::CoreError;

/// Number of `u64` words that hold one bit per cell of an `n`³ grid.
pub fn words_for(n: usize) -> usize {
    (n * n * n).div_ceil(64)
}

/// A cubic grid of `n`³ cells, each occupied, empty or unknown, stored as two bitsets.
///
/// The storage is one `Vec<u64>` of `2 * words_for(n)` words: the first half has a bit set
/// for each occupied cell, the second half for each empty cell; a cell with neither bit is
/// unknown. A cell is never both. Cell `(i, j, k)` has linear index `i + n * (j + n * k)`
/// (x fastest). Padding bits past `n`³ are always zero. This layout is the one the database
/// stores, so a grid's words are compared against a database entry's words without copying.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct TriGrid {
    n: usize,
    words: Vec<u64>,
}

impl TriGrid {
    /// A grid of `n`³ unknown cells.
    pub fn unknown(n: usize) -> Self {
        Self {
            n,
            words: vec![0; 2 * words_for(n)],
        }
    }

    /// A grid of `n`³ empty cells.
    pub fn empty(n: usize) -> Self {
        let mut g = Self::unknown(n);
        let w = words_for(n);
        fill_bits(&mut g.words[w..], n * n * n);
        g
    }

    /// A grid whose cell `(i, j, k)` is `f(i, j, k)`.
    pub fn from_fn(n: usize, mut f: impl FnMut(usize, usize, usize) -> Cell) -> Self {
        let mut g = Self::unknown(n);
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let c = f(i, j, k);
                    if c != Cell::Unknown {
                        g.set(i, j, k, c);
                    }
                }
            }
        }
        g
    }

    /// A grid from its raw words (`[occupied | empty]`, see the type's doc).
    ///
    /// Fails when the word count is wrong, a cell is both occupied and empty, or a padding
    /// bit is set: data read from outside is checked here, never trusted.
    pub fn from_words(n: usize, words: Vec<u64>) -> Result<Self, CoreError> {
        let w = words_for(n);
        if words.len() != 2 * w {
            return Err(CoreError::ShapeMismatch(format!(
                "a {n}-cell grid needs {} words, got {}",
                2 * w,
                words.len()
            )));
        }
        check_words(n, &words)?;
        Ok(Self { n, words })
    }

    /// A grid from words that satisfy the invariants by construction (checked in debug).
    pub(crate) fn from_raw(n: usize, words: Vec<u64>) -> Self {
        debug_assert_eq!(words.len(), 2 * words_for(n));
        debug_assert!(check_words(n, &words).is_ok());
        Self { n, words }
    }

    /// Cells a side.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Total number of cells, `n`³.
    pub fn cell_count(&self) -> usize {
        self.n * self.n * self.n
    }

    /// Linear index of cell `(i, j, k)`.
    #[inline]
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.n * (j + self.n * k)
    }

    /// State of the cell with linear index `idx`.
    #[inline]
    pub fn get_linear(&self, idx: usize) -> Cell {
        let w = self.words.len() / 2;
        let (word, bit) = (idx / 64, idx % 64);
        if self.words[word] >> bit & 1 == 1 {
            Cell::Occupied
        } else if self.words[w + word] >> bit & 1 == 1 {
            Cell::Empty
        } else {
            Cell::Unknown
        }
    }

    /// State of cell `(i, j, k)`.
    #[inline]
    pub fn get(&self, i: usize, j: usize, k: usize) -> Cell {
        self.get_linear(self.index(i, j, k))
    }

    /// Sets the cell with linear index `idx`.
    #[inline]
    pub fn set_linear(&mut self, idx: usize, cell: Cell) {
        let w = self.words.len() / 2;
        let (word, mask) = (idx / 64, 1u64 << (idx % 64));
        self.words[word] &= !mask;
        self.words[w + word] &= !mask;
        match cell {
            Cell::Occupied => self.words[word] |= mask,
            Cell::Empty => self.words[w + word] |= mask,
            Cell::Unknown => {}
        }
    }

    /// Sets cell `(i, j, k)`.
    #[inline]
    pub fn set(&mut self, i: usize, j: usize, k: usize, cell: Cell) {
        let idx = self.index(i, j, k);
        self.set_linear(idx, cell);
    }

    /// All words, `[occupied | empty]`.
    pub fn words(&self) -> &[u64] {
        &self.words
    }

    /// The occupied bitset.
    pub fn occupied_words(&self) -> &[u64] {
        &self.words[..self.words.len() / 2]
    }

    /// The empty bitset.
    pub fn empty_words(&self) -> &[u64] {
        &self.words[self.words.len() / 2..]
    }

    /// Number of occupied cells.
    pub fn count_occupied(&self) -> usize {
        popcount(self.occupied_words())
    }

    /// Number of empty cells.
    pub fn count_empty(&self) -> usize {
        popcount(self.empty_words())
    }

    /// Number of unknown cells.
    pub fn count_unknown(&self) -> usize {
        self.cell_count() - self.count_occupied() - self.count_empty()
    }

    /// Fraction of cells that are known (occupied or empty), in [0, 1].
    pub fn known_fraction(&self) -> f64 {
        (self.count_occupied() + self.count_empty()) as f64 / self.cell_count() as f64
    }

    /// True when no cell is known.
    pub fn is_all_unknown(&self) -> bool {
        self.words.iter().all(|&w| w == 0)
    }

    /// The grid mirrored across the gripper's xz plane (`flip_y`: `j -> n-1-j`) and/or its
    /// xy plane (`flip_z`: `k -> n-1-k`): cell `(i, j, k)` of the result is cell
    /// `(i, j', k')` of `self`. Both flips together are the half turn about the approach
    /// axis x, which maps a parallel-jaw grasp onto itself with the fingers swapped; one
    /// flip alone is the mirror image of the grasp.
    pub fn flipped(&self, flip_y: bool, flip_z: bool) -> TriGrid {
        // A flip of j and k keeps every row of n cells along x whole and only moves it, so
        // rows are copied a word at a time rather than cell by cell.
        let n = self.n;
        let w = words_for(n);
        let mut out = TriGrid::unknown(n);
        for offset in [0, w] {
            let src = &self.words[offset..offset + w];
            let dst = &mut out.words[offset..offset + w];
            for k in 0..n {
                let tk = if flip_z { n - 1 - k } else { k };
                for j in 0..n {
                    let tj = if flip_y { n - 1 - j } else { j };
                    let from = n * (j + n * k);
                    let to = n * (tj + n * tk);
                    let mut done = 0;
                    while done < n {
                        let len = (n - done).min(64);
                        let bits = read_bits(src, from + done, len);
                        if bits != 0 {
                            or_bits(dst, to + done, len, bits);
                        }
                        done += len;
                    }
                }
            }
        }
        out
    }

    /// Merges `other` into `self` by the multi-view fusion rule: occupied in either wins;
    /// otherwise empty in either is empty; otherwise unknown.
    pub fn fuse(&mut self, other: &TriGrid) -> Result<(), CoreError> {
        if other.n != self.n {
            return Err(CoreError::ShapeMismatch(format!(
                "cannot fuse a {}-cell grid into a {}-cell grid",
                other.n, self.n
            )));
        }
        let w = self.words.len() / 2;
        for i in 0..w {
            let occ = self.words[i] | other.words[i];
            let emp = (self.words[w + i] | other.words[w + i]) & !occ;
            self.words[i] = occ;
            self.words[w + i] = emp;
        }
        Ok(())
    }
}

fn popcount(words: &[u64]) -> usize {
    words.iter().map(|w| w.count_ones() as usize).sum()
}

/// Sets the first `bits` bits of `words`.
pub(crate) fn fill_bits(words: &mut [u64], bits: usize) {
    for (i, w) in words.iter_mut().enumerate() {
        let lo = i * 64;
        *w = if lo + 64 <= bits {
            u64::MAX
        } else if lo >= bits {
            0
        } else {
            (1u64 << (bits - lo)) - 1
        };
    }
}

/// Checks the `[occupied | empty]` invariants of one grid's words.
pub(crate) fn check_words(n: usize, words: &[u64]) -> Result<(), CoreError> {
    let w = words.len() / 2;
    let cells = n * n * n;
    for i in 0..w {
        if words[i] & words[w + i] != 0 {
            return Err(CoreError::CorruptGrid(format!(
                "cells both occupied and empty in word {i} of a {n}-cell grid"
            )));
        }
    }
    if !cells.is_multiple_of(64) {
        let valid = (1u64 << (cells % 64)) - 1;
        if (words[w - 1] | words[2 * w - 1]) & !valid != 0 {
            return Err(CoreError::CorruptGrid(format!(
                "padding bits set in a {n}-cell grid"
            )));
        }
    }
    Ok(())
}

/// The `len` (1 to 64) bits of `words` from bit `start` on, lowest first.
#[inline]
fn read_bits(words: &[u64], start: usize, len: usize) -> u64 {
    let (wi, bi) = (start / 64, start % 64);
    let mut v = words[wi] >> bi;
    if bi != 0 && bi + len > 64 {
        v |= words[wi + 1] << (64 - bi);
    }
    if len < 64 { v & ((1u64 << len) - 1) } else { v }
}

/// Sets in `words` the bits of `bits` (its lowest `len`, 1 to 64) from bit `start` on.
#[inline]
fn or_bits(words: &mut [u64], start: usize, len: usize, bits: u64) {
    let (wi, bi) = (start / 64, start % 64);
    words[wi] |= bits << bi;
    if bi != 0 && bi + len > 64 {
        words[wi + 1] |= bits >> (64 - bi);
    }
}
