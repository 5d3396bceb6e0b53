//! Grid databases: the precomputed pyramids of labelled grasps that queries match against.
//!
//! Storage is level-major: for each level one contiguous slice holding every entry's
//! words back to back, so that a level is scanned with no indirection and a memory-mapped
//! file can be viewed without copying ([`DatabaseView::new`]). A grid's words are either
//! `[occupied | empty]` ([`Encoding::Tri`]) or, when every cell of every grid is known (the
//! perfect-information grids of a built database), the occupied bits alone
//! ([`Encoding::Perfect`]): half the memory and half the bytes matching reads.

use crate::distance::{Encoding, EntryWords};
use crate::error::CoreError;
use crate::grid::{TriGrid, fill_bits, words_for};
use crate::index::CoarseIndex;
use crate::pyramid::Pyramid;
use crate::spec::GridSpec;

/// A borrowed database: one word slice per level and one label per entry.
#[derive(Debug, Clone)]
pub struct DatabaseView<'a> {
    spec: GridSpec,
    encoding: Encoding,
    levels: Vec<&'a [u64]>,
    labels: &'a [f32],
    index: Option<&'a CoarseIndex>,
}

impl<'a> DatabaseView<'a> {
    /// A view of `labels.len()` entries whose level `j` words are `levels[j]`
    /// (`2 * words_for(n_j)` words an entry, entry-major: [`Encoding::Tri`]).
    ///
    /// Only sizes are checked here; bit-level integrity is the file layer's job (checksums).
    pub fn new(
        spec: GridSpec,
        levels: Vec<&'a [u64]>,
        labels: &'a [f32],
    ) -> Result<Self, CoreError> {
        Self::with_encoding(spec, Encoding::Tri, levels, labels)
    }

    /// A view whose grids are stored in `encoding` (`encoding.words_per_grid(n_j)` words an
    /// entry at level `j`).
    pub fn with_encoding(
        spec: GridSpec,
        encoding: Encoding,
        levels: Vec<&'a [u64]>,
        labels: &'a [f32],
    ) -> Result<Self, CoreError> {
        if levels.len() != spec.level_count() {
            return Err(CoreError::ShapeMismatch(format!(
                "database has {} levels, the spec {}",
                levels.len(),
                spec.level_count()
            )));
        }
        for (j, words) in levels.iter().enumerate() {
            let want = labels.len() * encoding.words_per_grid(spec.levels()[j]);
            if words.len() != want {
                return Err(CoreError::ShapeMismatch(format!(
                    "level {} of the database has {} words, {} entries need {want}",
                    spec.levels()[j],
                    words.len(),
                    labels.len()
                )));
            }
        }
        if let Some(&bad) = labels.iter().find(|q| !(0.0..=1.0).contains(*q)) {
            return Err(CoreError::InvalidLabel(bad));
        }
        Ok(Self {
            spec,
            encoding,
            levels,
            labels,
            index: None,
        })
    }

    /// The view with `index`, which matchers of it use for their first pruning step (same
    /// results, less work: [`CoarseIndex`]). Fails when the index was made from other grids
    /// (checked grid by grid at the indexed level).
    pub fn with_index(mut self, index: &'a CoarseIndex) -> Result<Self, CoreError> {
        if !index.fits(&self) {
            return Err(CoreError::ShapeMismatch(format!(
                "the index of {} entries was made from another database than this one of {}",
                index.len(),
                self.len()
            )));
        }
        self.index = Some(index);
        Ok(self)
    }

    /// The view without its index (to measure what the index saves).
    pub fn without_index(mut self) -> Self {
        self.index = None;
        self
    }

    /// The index of the coarsest level, if the view has one.
    pub fn index(&self) -> Option<&'a CoarseIndex> {
        self.index
    }

    /// How the grids are stored.
    pub fn encoding(&self) -> Encoding {
        self.encoding
    }

    /// The grid spec of every entry.
    pub fn spec(&self) -> &GridSpec {
        &self.spec
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.labels.len()
    }

    /// True when there is no entry.
    pub fn is_empty(&self) -> bool {
        self.labels.is_empty()
    }

    /// Words of entry `entry` at level `level`.
    #[inline]
    pub fn entry_words(&self, level: usize, entry: usize) -> EntryWords<'a> {
        let stride = self.encoding.words_per_grid(self.spec.levels()[level]);
        EntryWords {
            encoding: self.encoding,
            words: &self.levels[level][entry * stride..(entry + 1) * stride],
        }
    }

    /// The grid of entry `entry` at level `level` (a copy), its bit invariants checked.
    pub fn grid(&self, level: usize, entry: usize) -> Result<TriGrid, CoreError> {
        decode(self.spec.levels()[level], self.entry_words(level, entry))
    }

    /// Success probability of entry `entry` (1 = good grasp, 0 = bad).
    #[inline]
    pub fn label(&self, entry: usize) -> f32 {
        self.labels[entry]
    }

    /// All labels.
    pub fn labels(&self) -> &'a [f32] {
        self.labels
    }

    /// The whole word slice of level `level`, in the view's encoding.
    pub fn level_words(&self, level: usize) -> EntryWords<'a> {
        EntryWords {
            encoding: self.encoding,
            words: self.levels[level],
        }
    }

    /// Bytes of grid data per entry, all levels.
    pub fn grid_bytes_per_entry(&self) -> usize {
        self.spec
            .levels()
            .iter()
            .map(|&n| self.encoding.words_per_grid(n) * 8)
            .sum()
    }

    /// Checks every grid's bit invariants in place, without copying: no cell both occupied
    /// and empty ([`Encoding::Tri`]) and no padding bit past the `n`³ cells set (either
    /// encoding). One pass over the grid words, at memory speed. Fails on the first grid that
    /// breaks one, naming its entry and level.
    pub fn check_grids(&self) -> Result<(), CoreError> {
        for (level, &n) in self.spec.levels().iter().enumerate() {
            let cells = n * n * n;
            let w = words_for(n);
            let pad = if cells.is_multiple_of(64) {
                0
            } else {
                !((1u64 << (cells % 64)) - 1)
            };
            let stride = self.encoding.words_per_grid(n);
            for (entry, words) in self.levels[level].chunks_exact(stride).enumerate() {
                let bad = match self.encoding {
                    Encoding::Tri => {
                        let (occ, emp) = words.split_at(w);
                        if occ.iter().zip(emp).any(|(o, e)| o & e != 0) {
                            Some("cells both occupied and empty")
                        } else if (occ[w - 1] | emp[w - 1]) & pad != 0 {
                            Some("padding bits set")
                        } else {
                            None
                        }
                    }
                    Encoding::Perfect => (words[w - 1] & pad != 0).then_some("padding bits set"),
                };
                if let Some(what) = bad {
                    return Err(CoreError::CorruptGrid(format!(
                        "{what} in entry {entry}, level {level} ({n} cells a side)"
                    )));
                }
            }
        }
        Ok(())
    }

    /// Checks that every entry's coarser levels are the downsampling of its finest grid
    /// ([`Pyramid::from_finest`]): the matcher's coarse-to-fine pruning is exact only when
    /// they are. Decodes and rebuilds every pyramid, so it costs far more than
    /// [`DatabaseView::check_grids`]. Fails on the first entry that differs.
    pub fn check_levels(&self) -> Result<(), CoreError> {
        for entry in 0..self.len() {
            let stored = self.pyramid(entry)?;
            let rebuilt = Pyramid::from_finest(&self.spec, self.grid(0, entry)?)?;
            if let Some(level) =
                (1..self.spec.level_count()).find(|&l| stored.level(l) != rebuilt.level(l))
            {
                return Err(CoreError::CorruptGrid(format!(
                    "entry {entry}: level {level} ({} cells a side) is not the downsampling of its finest grid",
                    self.spec.levels()[level]
                )));
            }
        }
        Ok(())
    }

    /// Entry `entry` as a pyramid (a copy), e.g. to render or to re-match it.
    pub fn pyramid(&self, entry: usize) -> Result<Pyramid, CoreError> {
        let levels = (0..self.spec.level_count())
            .map(|l| self.grid(l, entry))
            .collect::<Result<Vec<_>, _>>()?;
        Pyramid::from_levels(&self.spec, levels)
    }
}

/// The grid of `n`³ cells that `e` encodes, checked.
fn decode(n: usize, e: EntryWords<'_>) -> Result<TriGrid, CoreError> {
    match e.encoding {
        Encoding::Tri => TriGrid::from_words(n, e.words.to_vec()),
        Encoding::Perfect => {
            let mut valid = vec![0u64; e.words.len()];
            fill_bits(&mut valid, n * n * n);
            let mut words = e.words.to_vec();
            words.extend(e.words.iter().zip(&valid).map(|(o, v)| !o & v));
            // A set padding bit shows as a cell both occupied and empty: refused here.
            TriGrid::from_words(n, words)
        }
    }
}

/// True when no cell of `g` is unknown.
fn fully_known(g: &TriGrid) -> bool {
    g.count_unknown() == 0
}

/// An owned, growable database, laid out as [`DatabaseView`] expects.
///
/// Grids are kept in [`Encoding::Perfect`] while every grid pushed is fully known, and
/// switch to [`Encoding::Tri`] (once, for all entries) when one with an unknown cell comes.
#[derive(Debug, Clone, PartialEq)]
pub struct GridDatabase {
    spec: GridSpec,
    encoding: Encoding,
    levels: Vec<Vec<u64>>,
    labels: Vec<f32>,
}

impl GridDatabase {
    /// An empty database for grids of `spec`.
    pub fn new(spec: GridSpec) -> Self {
        let levels = vec![Vec::new(); spec.level_count()];
        Self {
            spec,
            encoding: Encoding::Perfect,
            levels,
            labels: Vec::new(),
        }
    }

    /// A database whose grids stay in [`Encoding::Tri`] whatever is pushed (to compare
    /// the encodings, or to build a file older readers open).
    pub fn new_tri(spec: GridSpec) -> Self {
        Self {
            encoding: Encoding::Tri,
            ..Self::new(spec)
        }
    }

    /// Reserves room for `entries` more grids in the current encoding, so that a large
    /// database grows without the reallocations that briefly double its memory.
    pub fn reserve(&mut self, entries: usize) {
        for (level, words) in self.levels.iter_mut().enumerate() {
            let n = self.spec.levels()[level];
            words.reserve(entries.saturating_mul(self.encoding.words_per_grid(n)));
        }
        self.labels.reserve(entries);
    }

    /// A view of the first `entries` grids (all of them when there are fewer).
    pub fn prefix_view(&self, entries: usize) -> DatabaseView<'_> {
        let n = entries.min(self.len());
        DatabaseView {
            spec: self.spec.clone(),
            encoding: self.encoding,
            levels: self
                .levels
                .iter()
                .enumerate()
                .map(|(level, w)| &w[..n * self.encoding.words_per_grid(self.spec.levels()[level])])
                .collect(),
            labels: &self.labels[..n],
            index: None,
        }
    }

    /// Appends a pyramid with its label (success probability in [0, 1]).
    pub fn push(&mut self, pyramid: &Pyramid, label: f32) -> Result<(), CoreError> {
        if !(0.0..=1.0).contains(&label) {
            return Err(CoreError::InvalidLabel(label));
        }
        if !pyramid.fits(&self.spec) {
            return Err(CoreError::ShapeMismatch(
                "pyramid does not match the database's grid spec".into(),
            ));
        }
        if self.encoding == Encoding::Perfect && !pyramid.levels().iter().all(fully_known) {
            self.reencode_as_tri();
        }
        for (dst, g) in self.levels.iter_mut().zip(pyramid.levels()) {
            match self.encoding {
                Encoding::Tri => dst.extend_from_slice(g.words()),
                Encoding::Perfect => dst.extend_from_slice(g.occupied_words()),
            }
        }
        self.labels.push(label);
        Ok(())
    }

    /// Re-encodes every entry as `[occupied | empty]`.
    fn reencode_as_tri(&mut self) {
        for (level, words) in self.levels.iter_mut().enumerate() {
            *words = perfect_to_tri(self.spec.levels()[level], words);
        }
        self.encoding = Encoding::Tri;
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.labels.len()
    }

    /// True when there is no entry.
    pub fn is_empty(&self) -> bool {
        self.labels.is_empty()
    }

    /// The grid spec.
    pub fn spec(&self) -> &GridSpec {
        &self.spec
    }

    /// How the grids are stored.
    pub fn encoding(&self) -> Encoding {
        self.encoding
    }

    /// The labels.
    pub fn labels(&self) -> &[f32] {
        &self.labels
    }

    /// The words of level `level`, all entries, in [`encoding`](Self::encoding).
    pub fn level_words(&self, level: usize) -> &[u64] {
        &self.levels[level]
    }

    /// A borrowed view for matching.
    pub fn view(&self) -> DatabaseView<'_> {
        DatabaseView {
            spec: self.spec.clone(),
            encoding: self.encoding,
            levels: self.levels.iter().map(Vec::as_slice).collect(),
            labels: &self.labels,
            index: None,
        }
    }
}

/// Grids of `n`³ cells stored as occupied bits alone ([`Encoding::Perfect`], one after the
/// other) as `[occupied | empty]` words ([`Encoding::Tri`]): every cell not occupied is empty.
pub(crate) fn perfect_to_tri(n: usize, occupied: &[u64]) -> Vec<u64> {
    let w = words_for(n);
    let mut valid = vec![0u64; w];
    fill_bits(&mut valid, n * n * n);
    let mut out = Vec::with_capacity(2 * occupied.len());
    for occ in occupied.chunks_exact(w) {
        out.extend_from_slice(occ);
        out.extend(occ.iter().zip(&valid).map(|(o, v)| !o & v));
    }
    out
}
