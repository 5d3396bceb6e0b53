//! An index over the database's coarsest level, so that the first pruning step reads only
//! the entries that can be kept instead of every one.
//!
//! The first step of pruned matching keeps the `keep` `(entry, copy)` pairs of the smallest
//! coarsest-level mismatch counts (ties by entry, then copy). Scanning every entry makes a
//! query's cost grow with the database. The index is a binary tree over the entries, built
//! by splitting each set on the cell whose occupancy divides it most evenly, down to leaves
//! of [`LEAF`] entries. Every node holds the **meet** of its entries' coarsest grids as a
//! tri-state grid: occupied where all of them are occupied, empty where all are empty,
//! unknown where they differ. A query cell known to be occupied where the meet is empty, or
//! empty where it is occupied, mismatches every entry below the node, so the mismatch count
//! of the query against the meet is a **proven lower bound** for each of them (the same
//! kernel as an entry's count: unknown matches anything).
//!
//! A query visits nodes best-first by that bound, counts the leaves' entries exactly, and
//! stops when the smallest bound left exceeds the `keep`-th smallest count found so far:
//! nothing unvisited could enter. The pairs kept are exactly those of the full scan
//! (property-tested against it, `Matcher` with and without the index); only the work
//! changes. How much it saves depends on how the database clusters: on sparse, independent
//! synthetic grids about a third of the entries are counted at 100,000 grids.
//!
//! The index holds a copy of each entry's coarsest grid in leaf order, in the database's
//! encoding (16 bytes an entry at 5³ cells with perfect information), so that a leaf is
//! counted in one batch, and one meet a node: 27-29 bytes an entry in all, under 0.3 % of an
//! entry's 10,108 bytes.

use std::ops::Range;
use std::sync::atomic::{AtomicU64, Ordering};

use crate::database::{DatabaseView, perfect_to_tri};
use crate::distance::{Encoding, EntryWords, Kernel};
use crate::error::CoreError;
use crate::grid::words_for;

/// Entries a leaf holds at most: small leaves bound tightly (on 100,000 synthetic grids 16
/// counted 35 % of the entries against 61 % with 64), and a leaf's entries are counted in
/// one batch.
pub const LEAF: usize = 16;

/// Marks a leaf in [`Node::left`].
const NO_CHILD: u32 = u32::MAX;

/// One node of the tree: the entries at positions `start..end` of the leaf order, and its
/// two children (both [`NO_CHILD`] for a leaf).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Node {
    /// First position (in [`CoarseIndex::order`]) of the node's entries.
    pub start: u32,
    /// One past the last position.
    pub end: u32,
    /// Index of the first child in [`CoarseIndex::nodes`], or `u32::MAX` for a leaf.
    pub left: u32,
    /// Index of the second child, or `u32::MAX` for a leaf.
    pub right: u32,
}

impl Node {
    fn is_leaf(&self) -> bool {
        self.left == NO_CHILD
    }
}

/// The tree index of a database's coarsest level (see the module documentation).
#[derive(Debug)]
pub struct CoarseIndex {
    level: usize,
    n: usize,
    order: Vec<u32>,
    nodes: Vec<Node>,
    /// Each node's meet, `[occupied | empty]`, `2 · words_for(n)` words a node.
    meets: Vec<u64>,
    /// How `codes` holds a grid: the database's encoding.
    encoding: Encoding,
    /// Each entry's coarsest grid in `encoding`, in leaf order.
    codes: Vec<u64>,
    /// How much the searches have counted (for benchmarks).
    stats: Stats,
}

/// Searches made and entries counted, summed over threads (one update a search).
#[derive(Debug, Default)]
struct Stats {
    searches: AtomicU64,
    counted: AtomicU64,
}

impl Stats {
    fn record(&self, counted: usize) {
        self.searches.fetch_add(1, Ordering::Relaxed);
        self.counted.fetch_add(counted as u64, Ordering::Relaxed);
    }
}

impl Clone for CoarseIndex {
    fn clone(&self) -> Self {
        Self {
            level: self.level,
            n: self.n,
            order: self.order.clone(),
            nodes: self.nodes.clone(),
            meets: self.meets.clone(),
            encoding: self.encoding,
            codes: self.codes.clone(),
            stats: Stats::default(),
        }
    }
}

/// Two indexes are equal when they hold the same tree over the same grids (their search
/// counts aside).
impl PartialEq for CoarseIndex {
    fn eq(&self, other: &Self) -> bool {
        (self.level, self.n, self.encoding) == (other.level, other.n, other.encoding)
            && self.order == other.order
            && self.nodes == other.nodes
            && self.meets == other.meets
            && self.codes == other.codes
    }
}

impl Eq for CoarseIndex {}

/// One pair the first pruning step keeps: its coarsest-level mismatch count, the entry
/// and the copy of the query.
pub(crate) type KeptPair = (u32, u32, u8);

impl CoarseIndex {
    /// Builds the index of `db`'s coarsest level with leaves of [`LEAF`] entries.
    /// Deterministic: the same database gives the same index.
    pub fn build(db: &DatabaseView<'_>) -> Self {
        Self::build_with_leaf(db, LEAF)
    }

    /// [`build`](Self::build) with leaves of at most `leaf` entries (at least 1; leaves of
    /// identical grids are not split and may be larger). Small leaves let tests exercise deep
    /// trees on small databases.
    pub fn build_with_leaf(db: &DatabaseView<'_>, leaf: usize) -> Self {
        let leaf = leaf.max(1);
        let level = db.spec().level_count() - 1;
        let n = db.spec().levels()[level];
        let codes_by_entry = tri_codes(db, level);
        let w = words_for(n);
        let cells = n * n * n;
        let mut order: Vec<u32> = (0..db.len() as u32).collect();
        let mut nodes: Vec<Node> = Vec::new();
        let mut ones = vec![0u32; cells];
        // Nodes to split, by id; a split appends both children at once, so that their
        // meets lie side by side (one batch count bounds both). Iterative, so a degenerate
        // database cannot overflow the stack.
        nodes.push(Node {
            start: 0,
            end: order.len() as u32,
            left: NO_CHILD,
            right: NO_CHILD,
        });
        let mut stack: Vec<usize> = vec![0];
        let mut scratch: Vec<u32> = Vec::new();
        while let Some(id) = stack.pop() {
            let (start, end) = (nodes[id].start as usize, nodes[id].end as usize);
            let size = end - start;
            if size <= leaf {
                continue;
            }
            ones.fill(0);
            for &e in &order[start..end] {
                let occ = &codes_by_entry[e as usize * 2 * w..][..w];
                for (wi, &word) in occ.iter().enumerate() {
                    let mut bits = word;
                    while bits != 0 {
                        ones[wi * 64 + bits.trailing_zeros() as usize] += 1;
                        bits &= bits - 1;
                    }
                }
            }
            // The most even split; ties to the lowest cell.
            let Some((cell, _)) = ones
                .iter()
                .enumerate()
                .filter(|&(_, &o)| o > 0 && (o as usize) < size)
                .min_by_key(|&(c, &o)| ((2 * o as usize).abs_diff(size), c))
            else {
                // Every entry has the same occupied cells: one leaf, counted whole.
                continue;
            };
            let set =
                |e: u32| codes_by_entry[e as usize * 2 * w + cell / 64] >> (cell % 64) & 1 == 1;
            scratch.clear();
            scratch.extend(order[start..end].iter().copied().filter(|&e| set(e)));
            let mid = start + scratch.len();
            scratch.extend(order[start..end].iter().copied().filter(|&e| !set(e)));
            order[start..end].copy_from_slice(&scratch);
            let left = nodes.len();
            for (a, b) in [(start, mid), (mid, end)] {
                nodes.push(Node {
                    start: a as u32,
                    end: b as u32,
                    left: NO_CHILD,
                    right: NO_CHILD,
                });
            }
            nodes[id].left = left as u32;
            nodes[id].right = left as u32 + 1;
            stack.push(left + 1);
            stack.push(left);
        }
        Self::assemble(level, n, db.encoding(), order, nodes, &codes_by_entry)
    }

    /// An index from its stored structure (the leaf order and the nodes, as a file holds
    /// them) over `db`, every rule checked: the order is a permutation of the entries, the
    /// root covers them all, and each inner node's two children come after it and split its
    /// range in two. The meets and the copies of the grids are recomputed from `db`, so an
    /// index read from anywhere can never promise a bound the database does not keep: a
    /// wrong tree only costs speed.
    pub fn from_parts(
        db: &DatabaseView<'_>,
        order: Vec<u32>,
        nodes: Vec<Node>,
    ) -> Result<Self, CoreError> {
        let bad = |what: String| Err(CoreError::CorruptGrid(format!("index: {what}")));
        let len = db.len();
        if order.len() != len {
            return bad(format!(
                "orders {} entries, the database holds {len}",
                order.len()
            ));
        }
        let mut seen = vec![false; len];
        for &e in &order {
            match seen.get_mut(e as usize) {
                Some(s) if !*s => *s = true,
                Some(_) => return bad(format!("entry {e} appears twice")),
                None => return bad(format!("entry {e} is past the database's {len}")),
            }
        }
        let Some(root) = nodes.first() else {
            return bad("no node".into());
        };
        if root.start != 0 || root.end as usize != len {
            return bad("the root does not cover every entry".into());
        }
        // Each node reached once, from its parent, with children after it: a tree.
        let mut reached = vec![false; nodes.len()];
        reached[0] = true;
        for (id, node) in nodes.iter().enumerate() {
            if !reached[id] {
                return bad(format!("node {id} has no parent before it"));
            }
            if node.start > node.end || node.end as usize > len {
                return bad(format!(
                    "node {id} has the range {}..{}",
                    node.start, node.end
                ));
            }
            match (node.left, node.right) {
                (NO_CHILD, NO_CHILD) => {}
                (l, r) if r != l.wrapping_add(1) => {
                    return bad(format!("node {id}'s children are not side by side"));
                }
                (l, r) => {
                    let (Some(a), Some(b)) = (nodes.get(l as usize), nodes.get(r as usize)) else {
                        return bad(format!("node {id} has a child past the last node"));
                    };
                    let split = a.start == node.start && a.end == b.start && b.end == node.end;
                    if l as usize <= id || r as usize <= id || l == r || !split {
                        return bad(format!("node {id}'s children do not split its range"));
                    }
                    for c in [l, r] {
                        if std::mem::replace(&mut reached[c as usize], true) {
                            return bad(format!("node {c} has two parents"));
                        }
                    }
                }
            }
        }
        let level = db.spec().level_count() - 1;
        let n = db.spec().levels()[level];
        let codes = tri_codes(db, level);
        Ok(Self::assemble(
            level,
            n,
            db.encoding(),
            order,
            nodes,
            &codes,
        ))
    }

    /// Lays out the codes in leaf order (in `encoding`) and computes every node's meet from
    /// the `[occupied | empty]` codes of each entry.
    fn assemble(
        level: usize,
        n: usize,
        encoding: Encoding,
        order: Vec<u32>,
        nodes: Vec<Node>,
        tri_by_entry: &[u64],
    ) -> Self {
        let stride = 2 * words_for(n);
        let keep = encoding.words_per_grid(n);
        let mut codes = Vec::with_capacity(order.len() * keep);
        for &e in &order {
            codes.extend_from_slice(&tri_by_entry[e as usize * stride..][..keep]);
        }
        let mut meets = vec![0u64; nodes.len() * stride];
        // Children come after their parent: fill from the last node up, a leaf from its
        // entries, an inner node from its two children.
        for id in (0..nodes.len()).rev() {
            let node = nodes[id];
            let mut meet = vec![u64::MAX; stride];
            if node.is_leaf() {
                for &e in &order[node.start as usize..node.end as usize] {
                    let code = &tri_by_entry[e as usize * stride..][..stride];
                    meet.iter_mut().zip(code).for_each(|(m, c)| *m &= c);
                }
                if node.start == node.end {
                    meet.fill(0);
                }
            } else {
                for child in [node.left, node.right] {
                    let c = &meets[child as usize * stride..][..stride];
                    meet.iter_mut().zip(c).for_each(|(m, c)| *m &= c);
                }
            }
            meets[id * stride..][..stride].copy_from_slice(&meet);
        }
        Self {
            level,
            n,
            order,
            nodes,
            meets,
            encoding,
            codes,
            stats: Stats::default(),
        }
    }

    /// The level the index covers (the database's coarsest).
    pub fn level(&self) -> usize {
        self.level
    }

    /// Entries indexed.
    pub fn len(&self) -> usize {
        self.order.len()
    }

    /// True when no entry is indexed.
    pub fn is_empty(&self) -> bool {
        self.order.is_empty()
    }

    /// The entries in leaf order.
    pub fn order(&self) -> &[u32] {
        &self.order
    }

    /// The tree's nodes, the root first, each child after its parent.
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// The share of the indexed entries that the searches since the last call counted, on
    /// average (`None` before any search), and resets the tally: how much of the database
    /// the first pruning step reads.
    pub fn take_counted_share(&self) -> Option<f64> {
        let searches = self.stats.searches.swap(0, Ordering::Relaxed);
        let counted = self.stats.counted.swap(0, Ordering::Relaxed);
        (searches > 0 && !self.order.is_empty())
            .then(|| counted as f64 / searches as f64 / self.order.len() as f64)
    }

    /// Bytes the index holds in memory.
    pub fn bytes(&self) -> usize {
        self.order.len() * 4
            + self.nodes.len() * std::mem::size_of::<Node>()
            + (self.meets.len() + self.codes.len()) * 8
    }

    /// Whether the index was made from a database with the grids of `db` at its level, in
    /// its encoding (checked grid by grid: one pass over `db`'s coarsest level).
    pub fn fits(&self, db: &DatabaseView<'_>) -> bool {
        let level = db.spec().level_count() - 1;
        if level != self.level
            || db.spec().levels()[level] != self.n
            || db.len() != self.len()
            || db.encoding() != self.encoding
        {
            return false;
        }
        let stride = self.encoding.words_per_grid(self.n);
        let theirs = db.level_words(level).words;
        self.order
            .iter()
            .zip(self.codes.chunks_exact(stride))
            .all(|(&e, code)| &theirs[e as usize * stride..][..stride] == code)
    }

    /// The pairs the first pruning step keeps: the `keep` `(entry, copy)` pairs of the
    /// smallest counts between the query copies `qs` (words of the index's level) and the
    /// entries not in `excluded`, counts at most `max_count`, ties by entry then copy; by
    /// count, in no set order within a count.
    pub(crate) fn select(
        &self,
        kernel: Kernel,
        qs: &[&[u64]],
        keep: usize,
        max_count: u32,
        excluded: Range<u32>,
    ) -> Vec<KeptPair> {
        let stride = 2 * words_for(self.n);
        let code_stride = self.encoding.words_per_grid(self.n);
        let mut found: Vec<KeptPair> = Vec::new();
        if keep == 0 || self.order.is_empty() || qs.is_empty() {
            return found;
        }
        // Pairs found of each count up to the current cut, and how many in all.
        let mut hist = vec![0usize; max_count as usize + 1];
        let mut cut = max_count;
        let mut below = 0usize;
        // The bounds of `count` nodes side by side from `first`: the least count over the
        // copies of the query against each node's meet.
        let mut counts = Vec::with_capacity(2 * qs.len());
        let mut least = [u32::MAX; 2];
        let mut bounds = |first: usize, count: usize, least: &mut [u32; 2]| {
            let meets = EntryWords {
                encoding: Encoding::Tri,
                words: &self.meets[first * stride..(first + count) * stride],
            };
            kernel.totals_each_many(qs, meets, &mut counts);
            for (i, l) in least.iter_mut().enumerate().take(count) {
                *l = counts
                    .iter()
                    .skip(i)
                    .step_by(count)
                    .copied()
                    .min()
                    .unwrap_or(u32::MAX);
            }
        };
        // Nodes waiting, by bound: a child's bound is never below its parent's (its meet
        // knows at least the parent's cells), so the bounds popped only grow and a bucket
        // per count is a priority queue.
        let mut queue: Vec<Vec<u32>> = vec![Vec::new(); max_count as usize + 1];
        bounds(0, 1, &mut least);
        if least[0] <= cut {
            queue[least[0] as usize].push(0);
        }
        let mut leaf_counts = Vec::with_capacity(LEAF * qs.len());
        let mut counted = 0usize;
        let mut level = 0usize;
        loop {
            while level <= cut as usize && queue[level].is_empty() {
                level += 1;
            }
            if level > cut as usize {
                break;
            }
            let Some(id) = queue[level].pop() else {
                break;
            };
            let node = self.nodes[id as usize];
            if !node.is_leaf() {
                bounds(node.left as usize, 2, &mut least);
                for (child, &b) in [node.left, node.right].into_iter().zip(&least) {
                    if b <= cut {
                        // Never below `level` (see above); `max` keeps the queue sound
                        // whatever the bound.
                        queue[(b as usize).max(level)].push(child);
                    }
                }
                continue;
            }
            let (s, e) = (node.start as usize, node.end as usize);
            if s == e {
                continue;
            }
            counted += e - s;
            let words = EntryWords {
                encoding: self.encoding,
                words: &self.codes[s * code_stride..e * code_stride],
            };
            kernel.totals_each_many(qs, words, &mut leaf_counts);
            let entries = &self.order[s..e];
            for (copy, counts) in leaf_counts.chunks_exact(entries.len()).enumerate() {
                for (&entry, &t) in entries.iter().zip(counts) {
                    if t <= cut && !excluded.contains(&entry) {
                        hist[t as usize] += 1;
                        below += 1;
                        found.push((t, entry, copy as u8));
                    }
                }
            }
            // Lower the cut while the pairs below it alone fill `keep`.
            while cut > 0 && below - hist[cut as usize] >= keep {
                below -= hist[cut as usize];
                cut -= 1;
            }
        }
        self.stats.record(counted);
        // Every pair of a count below the cut is kept; of the cut's count, the first by
        // (entry, copy) up to `keep`. Laid out by count (a counting sort): the order within
        // a count does not matter to the next level, whose selection is order-free.
        let quota = keep.min(below) - (below - hist[cut as usize]).min(keep);
        let mut start = vec![0usize; cut as usize + 2];
        for t in 0..=cut as usize {
            let h = if t == cut as usize { quota } else { hist[t] };
            start[t + 1] = start[t] + h;
        }
        let mut last: Vec<KeptPair> = Vec::new();
        let mut out = vec![(0, 0, 0); start[cut as usize + 1]];
        let mut next = start.clone();
        for p in found {
            if p.0 < cut {
                out[next[p.0 as usize]] = p;
                next[p.0 as usize] += 1;
            } else if p.0 == cut {
                last.push(p);
            }
        }
        if quota < last.len() && quota > 0 {
            last.select_nth_unstable(quota - 1);
        }
        last.truncate(quota);
        last.sort_unstable();
        let at = start[cut as usize];
        out[at..at + last.len()].copy_from_slice(&last);
        out
    }
}

/// Every entry's grid at `level` as `[occupied | empty]` words, entry by entry.
fn tri_codes(db: &DatabaseView<'_>, level: usize) -> Vec<u64> {
    let all = db.level_words(level);
    match all.encoding {
        Encoding::Tri => all.words.to_vec(),
        Encoding::Perfect => perfect_to_tri(db.spec().levels()[level], all.words),
    }
}
