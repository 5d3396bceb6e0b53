//! Keeping the `k` smallest of a stream: the selection every pruning level and the
//! exhaustive scan end with.
//!
//! A binary heap pays `log k` comparisons on every offer that gets in; with the keep counts
//! of the matching presets (thousands) and tens of thousands of offers a query, that was a
//! third of the matching time. [`TopK`] instead appends to a buffer and, when the buffer
//! holds `k` (the first time) or `k + k/4`, cuts it back to the `k` smallest with a
//! linear-time selection: amortised O(1) an offer. The threshold it reports is the `k`-th smallest key at the last cut, never
//! below the true `k`-th smallest so far, so a caller that stops work on anything above it
//! never stops an item that belongs in the result.

/// An item with a key: ordered by its key first (the `Ord` must agree with the key).
pub(crate) trait Keyed: Ord + Copy {
    /// The key the threshold is on.
    fn key(&self) -> f64;
}

/// The `cap` smallest items offered (by their `Ord`), at amortised O(1) an offer.
pub(crate) struct TopK<T> {
    cap: usize,
    buf: Vec<T>,
    threshold: f64,
}

impl<T: Keyed> TopK<T> {
    /// Keeps the `cap` smallest (`cap` at least 1). A `cap` beyond 2^40 is taken as 2^40,
    /// more items than any database offers, so that a parameter file's `keep = 2^62` keeps
    /// everything without overflowing the buffer arithmetic.
    pub(crate) fn new(cap: usize) -> Self {
        let cap = cap.clamp(1, 1 << 40);
        Self {
            cap,
            buf: Vec::with_capacity((cap + cap / 4 + 8).min(1 << 16)),
            threshold: f64::INFINITY,
        }
    }

    /// An item whose key exceeds this cannot be among the `cap` smallest (infinite until
    /// `cap` items are in).
    pub(crate) fn threshold(&self) -> f64 {
        self.threshold
    }

    /// Offers `item`.
    #[inline]
    pub(crate) fn offer(&mut self, item: T) {
        if item.key() > self.threshold {
            return;
        }
        self.buf.push(item);
        if self.buf.len() >= self.cap + self.slack() {
            self.cut();
        }
    }

    /// Items past `cap` the buffer takes before the next cut. The first cut comes as soon
    /// as `cap` items are in, so the threshold is finite as early as a heap's; then a
    /// quarter of `cap`, so a cut costs O(1) an offer and the threshold is never far behind.
    fn slack(&self) -> usize {
        if self.threshold.is_finite() {
            (self.cap / 4).max(8)
        } else {
            0
        }
    }

    fn cut(&mut self) {
        let k = self.cap;
        if self.buf.len() > k {
            self.buf.select_nth_unstable(k - 1);
            self.buf.truncate(k);
        }
        if self.buf.len() == k {
            // After the selection the (k-1)-th item is the largest of the k.
            self.threshold = self.buf[..k]
                .iter()
                .map(Keyed::key)
                .fold(f64::NEG_INFINITY, f64::max);
        }
    }

    /// The kept items by key, items of equal key in no set order: for callers to whom the
    /// order is only a visiting order (cheaper than the full comparison of `into_sorted`).
    pub(crate) fn into_key_order(mut self) -> Vec<T> {
        self.cut();
        self.buf
            .sort_unstable_by(|a, b| a.key().total_cmp(&b.key()));
        self.buf
    }

    /// The kept items, smallest first.
    pub(crate) fn into_sorted(mut self) -> Vec<T> {
        self.cut();
        self.buf.sort_unstable();
        self.buf
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
    struct Item(u32, u32);

    impl Keyed for Item {
        fn key(&self) -> f64 {
            self.0 as f64
        }
    }

    proptest! {
        #[test]
        fn keeps_the_k_smallest_in_order(
            items in prop::collection::vec((0u32..50, any::<u32>()), 0..400),
            cap in 1usize..60,
        ) {
            let mut top = TopK::new(cap);
            for &(k, v) in &items {
                top.offer(Item(k, v));
            }
            let mut want: Vec<Item> = items.iter().map(|&(k, v)| Item(k, v)).collect();
            want.sort();
            want.truncate(cap);
            prop_assert_eq!(top.into_sorted(), want);
        }

        #[test]
        fn threshold_is_never_below_the_true_kth(
            items in prop::collection::vec(0u32..1000, 1..300),
            cap in 1usize..40,
        ) {
            let mut top = TopK::new(cap);
            let mut seen = Vec::new();
            for (i, &k) in items.iter().enumerate() {
                top.offer(Item(k, i as u32));
                seen.push(k);
                seen.sort();
                let true_kth = if seen.len() >= cap { seen[cap - 1] as f64 } else { f64::INFINITY };
                prop_assert!(top.threshold() >= true_kth);
            }
        }
    }
}
