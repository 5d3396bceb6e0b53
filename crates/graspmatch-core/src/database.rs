//! Grid databases: the precomputed pyramids of labelled grasps that queries match against.
//!
//! Storage is level-major: for each level one contiguous slice holding every entry's
//! `[occupied | empty]` words back to back, so that a level is scanned with no indirection
//! and a memory-mapped file can be viewed without copying ([`DatabaseView::new`]).

use crate::error::CoreError;
use crate::grid::{TriGrid, words_for};
use crate::pyramid::Pyramid;
use crate::spec::GridSpec;

/// A borrowed database: one word slice per level and one label per entry.
#[derive(Debug, Clone)]
pub struct DatabaseView<'a> {
    spec: GridSpec,
    levels: Vec<&'a [u64]>,
    labels: &'a [f32],
}

impl<'a> DatabaseView<'a> {
    /// A view of `labels.len()` entries whose level `j` words are `levels[j]`
    /// (`2 * words_for(n_j)` words an entry, entry-major).
    ///
    /// Only sizes are checked here; bit-level integrity is the file layer's job (checksums).
    pub fn new(
        spec: GridSpec,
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
            let want = labels.len() * 2 * words_for(spec.levels()[j]);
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
            levels,
            labels,
        })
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
    pub fn entry_words(&self, level: usize, entry: usize) -> &'a [u64] {
        let stride = 2 * words_for(self.spec.levels()[level]);
        &self.levels[level][entry * stride..(entry + 1) * stride]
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

    /// The whole word slice of level `level`.
    pub fn level_words(&self, level: usize) -> &'a [u64] {
        self.levels[level]
    }

    /// Bytes of grid data per entry, all levels.
    pub fn grid_bytes_per_entry(&self) -> usize {
        self.spec
            .levels()
            .iter()
            .map(|&n| 2 * words_for(n) * 8)
            .sum()
    }

    /// Entry `entry` as a pyramid (a copy), e.g. to render or to re-match it.
    pub fn pyramid(&self, entry: usize) -> Result<Pyramid, CoreError> {
        let levels = (0..self.spec.level_count())
            .map(|l| {
                TriGrid::from_words(self.spec.levels()[l], self.entry_words(l, entry).to_vec())
            })
            .collect::<Result<Vec<_>, _>>()?;
        Pyramid::from_levels(&self.spec, levels)
    }
}

/// An owned, growable database, laid out as [`DatabaseView`] expects.
#[derive(Debug, Clone, PartialEq)]
pub struct GridDatabase {
    spec: GridSpec,
    levels: Vec<Vec<u64>>,
    labels: Vec<f32>,
}

impl GridDatabase {
    /// An empty database for grids of `spec`.
    pub fn new(spec: GridSpec) -> Self {
        let levels = vec![Vec::new(); spec.level_count()];
        Self {
            spec,
            levels,
            labels: Vec::new(),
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
        for (dst, g) in self.levels.iter_mut().zip(pyramid.levels()) {
            dst.extend_from_slice(g.words());
        }
        self.labels.push(label);
        Ok(())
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

    /// The labels.
    pub fn labels(&self) -> &[f32] {
        &self.labels
    }

    /// The words of level `level`, all entries.
    pub fn level_words(&self, level: usize) -> &[u64] {
        &self.levels[level]
    }

    /// A borrowed view for matching.
    pub fn view(&self) -> DatabaseView<'_> {
        DatabaseView {
            spec: self.spec.clone(),
            levels: self.levels.iter().map(Vec::as_slice).collect(),
            labels: &self.labels,
        }
    }
}
