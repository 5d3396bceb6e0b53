//! The cell distance `b` between two grids, as bit-parallel kernels.
//!
//! A cell mismatches when one grid has it occupied and the other empty; an unknown cell in
//! either grid matches anything. With both grids stored as `[occupied | empty]` bitsets
//! (see [`crate::TriGrid`]), the mismatches of 64 cells are one word:
//! `(q_occ & e_emp) | (q_emp & e_occ)`, and `b` is a population count, split by the gripper
//! mask into cells inside and outside the gripper volume.
//!
//! A database grid with perfect information has no unknown cell, so its empty bits are the
//! complement of its occupied bits and it can be stored as the occupied bits alone
//! ([`Encoding::Perfect`]): the mismatches are then `(q_occ & !e_occ) | (q_emp & e_occ)`,
//! the same count from half the bytes. Matching is bound by memory reads, so this halves
//! its cost.
//!
//! The kernels are compiled twice on x86-64: once for the baseline target and once with
//! AVX2 + POPCNT, chosen at run time ([`Kernel::detect`]), so the binary runs on any x86-64
//! CPU and uses the wide path where the CPU has it.

/// Mismatching cells of one level, split by the gripper mask.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct MismatchCounts {
    /// Mismatches in cells inside the gripper volume.
    pub inside: u32,
    /// Mismatches in cells outside the gripper volume (all of them when no mask is used).
    pub outside: u32,
}

impl MismatchCounts {
    /// All mismatches.
    pub fn total(&self) -> u32 {
        self.inside + self.outside
    }
}

/// How the mismatches of one level turn into its cell distance `b_j`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LevelCost {
    /// Weight of a mismatch inside the gripper volume.
    pub inside: f64,
    /// Weight of a mismatch outside it.
    pub outside: f64,
}

impl LevelCost {
    /// Every cell weighs 1.
    pub const UNIFORM: LevelCost = LevelCost {
        inside: 1.0,
        outside: 1.0,
    };

    /// The cell distance `b = inside_weight * inside + outside_weight * outside`.
    #[inline]
    pub fn distance(&self, c: MismatchCounts) -> f64 {
        self.inside * c.inside as f64 + self.outside * c.outside as f64
    }
}

/// Most words between two checks of the early-exit bound (4096 cells).
const CHUNK: usize = 64;

/// The shortest run of words outside a mask that [`WordMask`] counts apart (shorter gaps
/// between masked words are counted as masked).
const MIN_PLAIN: usize = 8;

/// A cell mask (one bit per cell, same indexing as [`crate::TriGrid`]) prepared for the
/// kernels: the words are split into runs that touch the mask and runs that do not, so
/// that the masked population count is only paid where the mask has bits. The gripper
/// volume covers about a third of the words of a 40³ grid, which makes the weighted
/// distance about 1.4 popcounts a word instead of 2.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WordMask {
    bits: Vec<u64>,
    segments: Vec<Segment>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Segment {
    start: usize,
    end: usize,
    masked: bool,
}

impl WordMask {
    /// A mask from its bits.
    pub fn new(bits: Vec<u64>) -> Self {
        // Words the mask touches; a gap of fewer than `MIN_PLAIN` untouched words between
        // touched ones is counted as masked too (its mask words are zero, so the counts are
        // the same): a run of a few words costs more in loop overhead and in the bound check
        // after it than its second population count saves.
        let mut masked: Vec<bool> = bits.iter().map(|&w| w != 0).collect();
        let mut i = 0;
        while i < masked.len() {
            if masked[i] {
                i += 1;
                continue;
            }
            let gap = masked[i..].iter().take_while(|m| !**m).count();
            let inner = i > 0 && i + gap < masked.len();
            if inner && gap < MIN_PLAIN {
                masked[i..i + gap].fill(true);
            }
            i += gap;
        }
        let mut segments: Vec<Segment> = Vec::new();
        for (i, &masked) in masked.iter().enumerate() {
            match segments.last_mut() {
                Some(s) if s.masked == masked && s.end - s.start < CHUNK => s.end = i + 1,
                _ => segments.push(Segment {
                    start: i,
                    end: i + 1,
                    masked,
                }),
            }
        }
        Self { bits, segments }
    }

    /// The mask bits.
    pub fn bits(&self) -> &[u64] {
        &self.bits
    }

    /// Number of cells in the mask.
    pub fn count(&self) -> usize {
        self.bits.iter().map(|w| w.count_ones() as usize).sum()
    }
}

/// How a database level stores its grids.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Encoding {
    /// `[occupied | empty]`, `2 × ceil(n³/64)` words a grid, as a [`crate::TriGrid`]
    /// stores them: unknown cells allowed.
    #[default]
    Tri,
    /// Occupied bits only, `ceil(n³/64)` words a grid: every cell is known, a cell that is
    /// not occupied is empty (the database grids of perfect information).
    Perfect,
}

impl Encoding {
    /// Words one grid of `n`³ cells takes in this encoding.
    pub fn words_per_grid(self, n: usize) -> usize {
        let w = crate::grid::words_for(n);
        match self {
            Encoding::Tri => 2 * w,
            Encoding::Perfect => w,
        }
    }
}

/// The words of database grids in one [`Encoding`]: one grid's, or (for
/// [`Kernel::totals_each`]) a run of grids back to back.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EntryWords<'a> {
    /// How `words` encode the cells.
    pub encoding: Encoding,
    /// The words.
    pub words: &'a [u64],
}

impl<'a> From<&'a [u64]> for EntryWords<'a> {
    /// Words in the [`Encoding::Tri`] layout of a [`crate::TriGrid`].
    fn from(words: &'a [u64]) -> Self {
        EntryWords {
            encoding: Encoding::Tri,
            words,
        }
    }
}

/// A distance kernel, chosen for the running CPU.
///
/// The value can only be made by [`Kernel::detect`] or [`Kernel::portable`], so the wide
/// variant exists only on a CPU that has its instructions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Kernel(Isa);

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Isa {
    Portable,
    #[cfg(target_arch = "x86_64")]
    Avx2,
}

impl Default for Kernel {
    fn default() -> Self {
        Self::detect()
    }
}

impl Kernel {
    /// The fastest kernel this CPU runs.
    pub fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("popcnt") {
                return Kernel(Isa::Avx2);
            }
        }
        Kernel(Isa::Portable)
    }

    /// The kernel compiled for the baseline target only.
    pub fn portable() -> Self {
        Kernel(Isa::Portable)
    }

    /// A short name: `portable` or `avx2`.
    pub fn name(&self) -> &'static str {
        match self.0 {
            Isa::Portable => "portable",
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => "avx2",
        }
    }

    /// Mismatch counts between query words `q` and entry words `e` (both `[occ | emp]` of
    /// the same length), split by `mask` when given (one bit per cell, half their length).
    ///
    /// # Panics
    /// When the lengths disagree; callers check shapes once, up front.
    pub fn counts<'e>(
        &self,
        q: &[u64],
        e: impl Into<EntryWords<'e>>,
        mask: Option<&WordMask>,
    ) -> MismatchCounts {
        self.counts_bounded(q, e, mask, LevelCost::UNIFORM, f64::INFINITY)
            .unwrap_or_default()
    }

    /// Like [`counts`](Self::counts), but gives up and returns `None` as soon as the
    /// partial distance `cost.distance(partial)` exceeds `bound`; mismatches only grow, so
    /// the full distance would exceed it too.
    pub fn counts_bounded<'e>(
        &self,
        q: &[u64],
        e: impl Into<EntryWords<'e>>,
        mask: Option<&WordMask>,
        cost: LevelCost,
        bound: f64,
    ) -> Option<MismatchCounts> {
        let e = e.into();
        assert!(q.len().is_multiple_of(2), "word slices hold two bitsets");
        let half = q.len() / 2;
        let want = match e.encoding {
            Encoding::Tri => q.len(),
            Encoding::Perfect => half,
        };
        assert_eq!(e.words.len(), want, "query and entry word counts differ");
        if let Some(m) = mask {
            assert_eq!(m.bits.len(), half, "mask has the wrong word count");
        }
        let (eo, ee) = match e.encoding {
            Encoding::Tri => e.words.split_at(half),
            Encoding::Perfect => (e.words, e.words),
        };
        let perfect = e.encoding == Encoding::Perfect;
        match (self.0, perfect) {
            (Isa::Portable, false) => counts_impl::<false>(q, eo, ee, mask, cost, bound),
            (Isa::Portable, true) => counts_impl::<true>(q, eo, ee, mask, cost, bound),
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `Isa::Avx2` is only constructed by `detect` after checking that the
            // CPU supports AVX2 and POPCNT.
            (Isa::Avx2, false) => unsafe { counts_avx2::<false>(q, eo, ee, mask, cost, bound) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as above.
            (Isa::Avx2, true) => unsafe { counts_avx2::<true>(q, eo, ee, mask, cost, bound) },
        }
    }

    /// [`totals_each`](Self::totals_each) for several queries of one shape at once (a
    /// query's symmetric copies): `out` holds query 0's totals for every entry, then query
    /// 1's, and so on. One call for all of them, for callers that count a few entries at a
    /// time (the coarse index's nodes and leaves), where a call per query would cost more
    /// than the counting.
    ///
    /// # Panics
    /// As [`totals_each`](Self::totals_each), for any query.
    pub fn totals_each_many(&self, qs: &[&[u64]], entries: EntryWords<'_>, out: &mut Vec<u32>) {
        out.clear();
        let Some(first) = qs.first() else {
            return;
        };
        let stride = grid_stride(first, entries);
        for q in qs {
            assert_eq!(q.len(), first.len(), "queries of one call have one shape");
        }
        out.reserve(qs.len() * (entries.words.len() / stride));
        let perfect = entries.encoding == Encoding::Perfect;
        let e = entries.words;
        match (self.0, perfect) {
            (Isa::Portable, false) => totals_many_impl::<false>(qs, e, out),
            (Isa::Portable, true) => totals_many_impl::<true>(qs, e, out),
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `Isa::Avx2` is only constructed by `detect` after checking that the
            // CPU supports AVX2 and POPCNT.
            (Isa::Avx2, false) => unsafe { totals_many_avx2::<false>(qs, e, out) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as above.
            (Isa::Avx2, true) => unsafe { totals_many_avx2::<true>(qs, e, out) },
        }
    }

    /// Mismatch totals (no mask, every cell counted once) between the query words `q` and
    /// each entry of `entries`, consecutive blocks of `q.len()` words (one level of a
    /// level-major database), written to `out` (one total per entry, replacing its content).
    ///
    /// # Panics
    /// When `entries` is not a whole number of blocks; callers check shapes once, up front.
    pub fn totals_each(&self, q: &[u64], entries: EntryWords<'_>, out: &mut Vec<u32>) {
        let stride = grid_stride(q, entries);
        out.clear();
        out.reserve(entries.words.len() / stride);
        let perfect = entries.encoding == Encoding::Perfect;
        let e = entries.words;
        match (self.0, perfect) {
            (Isa::Portable, false) => totals_impl::<false>(q, e, out),
            (Isa::Portable, true) => totals_impl::<true>(q, e, out),
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as in `counts_bounded`: `Isa::Avx2` exists only on a CPU with AVX2 and
            // POPCNT.
            (Isa::Avx2, false) => unsafe { totals_avx2::<false>(q, e, out) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as above.
            (Isa::Avx2, true) => unsafe { totals_avx2::<true>(q, e, out) },
        }
    }

    /// Mismatch counts, split by `mask` when given, between the query words `q` and each
    /// entry of `entries` (grids back to back), written to `out` (one per entry, replacing
    /// its content): the exhaustive scan's kernel, one call a level.
    ///
    /// # Panics
    /// When `entries` is not a whole number of grids or the mask has the wrong size.
    pub fn counts_each(
        &self,
        q: &[u64],
        entries: EntryWords<'_>,
        mask: Option<&WordMask>,
        out: &mut Vec<MismatchCounts>,
    ) {
        let stride = grid_stride(q, entries);
        if let Some(m) = mask {
            assert_eq!(m.bits.len(), q.len() / 2, "mask has the wrong word count");
        }
        out.clear();
        out.reserve(entries.words.len() / stride);
        let perfect = entries.encoding == Encoding::Perfect;
        let e = entries.words;
        match (self.0, perfect) {
            (Isa::Portable, false) => counts_each_impl::<false>(q, e, mask, out),
            (Isa::Portable, true) => counts_each_impl::<true>(q, e, mask, out),
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as in `counts_bounded`.
            (Isa::Avx2, false) => unsafe { counts_each_avx2::<false>(q, e, mask, out) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as above.
            (Isa::Avx2, true) => unsafe { counts_each_avx2::<true>(q, e, mask, out) },
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
fn counts_each_avx2<const PERFECT: bool>(
    q: &[u64],
    entries: &[u64],
    mask: Option<&WordMask>,
    out: &mut Vec<MismatchCounts>,
) {
    counts_each_impl::<PERFECT>(q, entries, mask, out)
}

#[inline(always)]
fn counts_each_impl<const PERFECT: bool>(
    q: &[u64],
    entries: &[u64],
    mask: Option<&WordMask>,
    out: &mut Vec<MismatchCounts>,
) {
    let w = q.len() / 2;
    let stride = if PERFECT { w } else { 2 * w };
    for e in entries.chunks_exact(stride) {
        let (eo, ee) = if PERFECT { (e, e) } else { e.split_at(w) };
        let c = counts_impl::<PERFECT>(q, eo, ee, mask, LevelCost::UNIFORM, f64::INFINITY);
        out.push(c.unwrap_or_default());
    }
}

/// Words one grid of `entries` takes, for query words `q`.
///
/// # Panics
/// When `q` is not two bitsets or `entries` is not a whole number of grids.
fn grid_stride(q: &[u64], entries: EntryWords<'_>) -> usize {
    assert!(
        !q.is_empty() && q.len().is_multiple_of(2),
        "word slices hold two bitsets"
    );
    let stride = match entries.encoding {
        Encoding::Tri => q.len(),
        Encoding::Perfect => q.len() / 2,
    };
    assert!(
        entries.words.len().is_multiple_of(stride),
        "entries are not whole blocks"
    );
    stride
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
fn totals_many_avx2<const PERFECT: bool>(qs: &[&[u64]], entries: &[u64], out: &mut Vec<u32>) {
    totals_many_impl::<PERFECT>(qs, entries, out)
}

#[inline(always)]
fn totals_many_impl<const PERFECT: bool>(qs: &[&[u64]], entries: &[u64], out: &mut Vec<u32>) {
    for q in qs {
        totals_impl::<PERFECT>(q, entries, out);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
fn totals_avx2<const PERFECT: bool>(q: &[u64], entries: &[u64], out: &mut Vec<u32>) {
    totals_impl::<PERFECT>(q, entries, out)
}

#[inline(always)]
fn totals_impl<const PERFECT: bool>(q: &[u64], entries: &[u64], out: &mut Vec<u32>) {
    let w = q.len() / 2;
    let (qo, qe) = q.split_at(w);
    let stride = if PERFECT { w } else { 2 * w };
    for e in entries.chunks_exact(stride) {
        let (eo, ee) = if PERFECT { (e, e) } else { e.split_at(w) };
        out.push(chunk_plain::<PERFECT>(qo, qe, eo, ee));
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
fn counts_avx2<const PERFECT: bool>(
    q: &[u64],
    eo: &[u64],
    ee: &[u64],
    mask: Option<&WordMask>,
    cost: LevelCost,
    bound: f64,
) -> Option<MismatchCounts> {
    counts_impl::<PERFECT>(q, eo, ee, mask, cost, bound)
}

/// The counting loop. `eo`, `ee` are the entry's occupied and empty words; with `PERFECT`
/// both are the occupied words and the empty ones are their complement.
#[inline(always)]
fn counts_impl<const PERFECT: bool>(
    q: &[u64],
    eo: &[u64],
    ee: &[u64],
    mask: Option<&WordMask>,
    cost: LevelCost,
    bound: f64,
) -> Option<MismatchCounts> {
    let w = q.len() / 2;
    let (qo, qe) = q.split_at(w);
    let mut total = 0u32;
    let mut inside = 0u32;
    let check = |total: u32, inside: u32, end: usize| {
        let partial = MismatchCounts {
            inside,
            outside: total - inside,
        };
        end < w && cost.distance(partial) > bound
    };
    match mask {
        Some(m) => {
            for s in &m.segments {
                let r = s.start..s.end;
                let (a, b, c, d) = (
                    &qo[r.clone()],
                    &qe[r.clone()],
                    &eo[r.clone()],
                    &ee[r.clone()],
                );
                if s.masked {
                    let (t, i) = chunk_masked::<PERFECT>(a, b, c, d, &m.bits[r]);
                    total += t;
                    inside += i;
                } else {
                    total += chunk_plain::<PERFECT>(a, b, c, d);
                }
                if check(total, inside, s.end) {
                    return None;
                }
            }
        }
        None => {
            let mut start = 0;
            while start < w {
                let end = (start + CHUNK).min(w);
                let r = start..end;
                total +=
                    chunk_plain::<PERFECT>(&qo[r.clone()], &qe[r.clone()], &eo[r.clone()], &ee[r]);
                start = end;
                if check(total, inside, end) {
                    return None;
                }
            }
        }
    }
    let c = MismatchCounts {
        inside,
        outside: total - inside,
    };
    (cost.distance(c) <= bound).then_some(c)
}

/// The mismatch word of 64 cells: query occupied and entry empty, or query empty and
/// entry occupied. Padding bits are zero in the query, so the complement's padding never
/// counts.
#[inline(always)]
fn mismatch<const PERFECT: bool>(qo: u64, qe: u64, eo: u64, ee: u64) -> u64 {
    let e_emp = if PERFECT { !eo } else { ee };
    (qo & e_emp) | (qe & eo)
}

#[inline(always)]
fn chunk_plain<const PERFECT: bool>(qo: &[u64], qe: &[u64], eo: &[u64], ee: &[u64]) -> u32 {
    // u64 lanes accumulate without the narrowing shuffles a u32 sum costs in vector code.
    let mut t = 0u64;
    for (((a, b), c), d) in qo.iter().zip(qe).zip(eo).zip(ee) {
        t += mismatch::<PERFECT>(*a, *b, *c, *d).count_ones() as u64;
    }
    t as u32
}

#[inline(always)]
fn chunk_masked<const PERFECT: bool>(
    qo: &[u64],
    qe: &[u64],
    eo: &[u64],
    ee: &[u64],
    m: &[u64],
) -> (u32, u32) {
    let (mut t, mut i) = (0u64, 0u64);
    for ((((a, b), c), d), k) in qo.iter().zip(qe).zip(eo).zip(ee).zip(m) {
        let x = mismatch::<PERFECT>(*a, *b, *c, *d);
        t += x.count_ones() as u64;
        i += (x & k).count_ones() as u64;
    }
    (t as u32, i as u32)
}
