//! The cell distance `b` between two grids, as bit-parallel kernels.
//!
//! A cell mismatches when one grid has it occupied and the other empty; an unknown cell in
//! either grid matches anything. With both grids stored as `[occupied | empty]` bitsets
//! (see [`crate::TriGrid`]), the mismatches of 64 cells are one word:
//! `(q_occ & e_emp) | (q_emp & e_occ)`, and `b` is a population count, split by the gripper
//! mask into cells inside and outside the gripper volume.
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
        let mut segments: Vec<Segment> = Vec::new();
        for (i, &w) in bits.iter().enumerate() {
            let masked = w != 0;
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
    pub fn counts(&self, q: &[u64], e: &[u64], mask: Option<&WordMask>) -> MismatchCounts {
        self.counts_bounded(q, e, mask, LevelCost::UNIFORM, f64::INFINITY)
            .unwrap_or_default()
    }

    /// Like [`counts`](Self::counts), but gives up and returns `None` as soon as the
    /// partial distance `cost.distance(partial)` exceeds `bound`; mismatches only grow, so
    /// the full distance would exceed it too.
    pub fn counts_bounded(
        &self,
        q: &[u64],
        e: &[u64],
        mask: Option<&WordMask>,
        cost: LevelCost,
        bound: f64,
    ) -> Option<MismatchCounts> {
        assert_eq!(q.len(), e.len(), "query and entry word counts differ");
        assert!(q.len().is_multiple_of(2), "word slices hold two bitsets");
        if let Some(m) = mask {
            assert_eq!(m.bits.len() * 2, q.len(), "mask has the wrong word count");
        }
        match self.0 {
            Isa::Portable => counts_impl(q, e, mask, cost, bound),
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `Isa::Avx2` is only constructed by `detect` after checking that the
            // CPU supports AVX2 and POPCNT.
            Isa::Avx2 => unsafe { counts_avx2(q, e, mask, cost, bound) },
        }
    }
    /// Mismatch totals (no mask, every cell counted once) between the query words `q` and
    /// each entry of `entries`, consecutive blocks of `q.len()` words (one level of a
    /// level-major database), written to `out` (one total per entry, replacing its content).
    ///
    /// # Panics
    /// When `entries` is not a whole number of blocks; callers check shapes once, up front.
    pub fn totals_each(&self, q: &[u64], entries: &[u64], out: &mut Vec<u32>) {
        assert!(
            !q.is_empty() && q.len().is_multiple_of(2),
            "word slices hold two bitsets"
        );
        assert!(
            entries.len().is_multiple_of(q.len()),
            "entries are not whole blocks"
        );
        out.clear();
        out.reserve(entries.len() / q.len());
        match self.0 {
            Isa::Portable => totals_impl(q, entries, out),
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as in `counts_bounded`: `Isa::Avx2` exists only on a CPU with AVX2 and
            // POPCNT.
            Isa::Avx2 => unsafe { totals_avx2(q, entries, out) },
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
fn totals_avx2(q: &[u64], entries: &[u64], out: &mut Vec<u32>) {
    totals_impl(q, entries, out)
}

#[inline(always)]
fn totals_impl(q: &[u64], entries: &[u64], out: &mut Vec<u32>) {
    let w = q.len() / 2;
    let (qo, qe) = q.split_at(w);
    for e in entries.chunks_exact(q.len()) {
        let (eo, ee) = e.split_at(w);
        out.push(chunk_plain(qo, qe, eo, ee));
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,popcnt")]
fn counts_avx2(
    q: &[u64],
    e: &[u64],
    mask: Option<&WordMask>,
    cost: LevelCost,
    bound: f64,
) -> Option<MismatchCounts> {
    counts_impl(q, e, mask, cost, bound)
}

#[inline(always)]
fn counts_impl(
    q: &[u64],
    e: &[u64],
    mask: Option<&WordMask>,
    cost: LevelCost,
    bound: f64,
) -> Option<MismatchCounts> {
    let w = q.len() / 2;
    let (qo, qe) = q.split_at(w);
    let (eo, ee) = e.split_at(w);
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
                    let (t, i) = chunk_masked(a, b, c, d, &m.bits[r]);
                    total += t;
                    inside += i;
                } else {
                    total += chunk_plain(a, b, c, d);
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
                total += chunk_plain(&qo[r.clone()], &qe[r.clone()], &eo[r.clone()], &ee[r]);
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

#[inline(always)]
fn chunk_plain(qo: &[u64], qe: &[u64], eo: &[u64], ee: &[u64]) -> u32 {
    // u64 lanes accumulate without the narrowing shuffles a u32 sum costs in vector code.
    let mut t = 0u64;
    for (((a, b), c), d) in qo.iter().zip(qe).zip(eo).zip(ee) {
        t += ((a & d) | (b & c)).count_ones() as u64;
    }
    t as u32
}

#[inline(always)]
fn chunk_masked(qo: &[u64], qe: &[u64], eo: &[u64], ee: &[u64], m: &[u64]) -> (u32, u32) {
    let (mut t, mut i) = (0u64, 0u64);
    for ((((a, b), c), d), k) in qo.iter().zip(qe).zip(eo).zip(ee).zip(m) {
        let x = (a & d) | (b & c);
        t += x.count_ones() as u64;
        i += (x & k).count_ones() as u64;
    }
    (t as u32, i as u32)
}
