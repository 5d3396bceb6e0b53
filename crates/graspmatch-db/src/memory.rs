//! Word buffers in memory that the kernel is asked to back with huge pages.
//!
//! Matching reads database entries in no memory order (candidates best-first), a few KiB
//! of each of thousands a query: with 4 KiB pages nearly every entry costs a TLB miss on
//! top of its cache misses. Transparent huge pages (2 MiB) remove most of those: on this
//! project's benchmark machine `bench match --preset relaxed-symmetric` ran 1.06-1.21×
//! faster with the database in advised memory (docs/matching.md). Linux gives them to regions
//! advised with `madvise(MADV_HUGEPAGE)` where `/sys/kernel/mm/transparent_hugepage/enabled`
//! says `madvise` or `always`; elsewhere the advice is ignored and nothing changes.

/// Bytes of a transparent huge page on x86-64 and most aarch64 kernels.
const HUGE_PAGE: usize = 2 << 20;

/// A zeroed buffer of `len` words whose memory was advised for huge pages before it was
/// first touched (a page fault then maps a huge page where the kernel has one), or `None`
/// when the memory is not there.
pub fn zeroed_words(len: usize) -> Option<Vec<u64>> {
    let mut words: Vec<u64> = Vec::new();
    words.try_reserve_exact(len).ok()?;
    advise_huge_pages(words.as_mut_ptr().cast(), len * 8);
    words.resize(len, 0);
    Some(words)
}

/// A copy of `src` in memory advised for huge pages ([`zeroed_words`]), or `None` when the
/// memory is not there: for a database built in memory that is matched many times.
pub fn copy_words(src: &[u64]) -> Option<Vec<u64>> {
    let mut words = zeroed_words(src.len())?;
    words.copy_from_slice(src);
    Some(words)
}

/// Advises the whole 2 MiB pages inside `[start, start + bytes)` for huge pages. A hint:
/// failure (an old kernel, huge pages disabled) changes nothing but speed.
fn advise_huge_pages(start: *mut u8, bytes: usize) {
    #[cfg(target_os = "linux")]
    {
        let first = (start as usize).div_ceil(HUGE_PAGE) * HUGE_PAGE;
        let end = (start as usize + bytes) / HUGE_PAGE * HUGE_PAGE;
        if end > first {
            // SAFETY: the range lies inside an allocation this process owns (the caller's
            // reserved buffer), and MADV_HUGEPAGE changes no byte of it: it only marks
            // the mapping as eligible for huge pages.
            unsafe {
                libc::madvise(first as *mut libc::c_void, end - first, libc::MADV_HUGEPAGE);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (start, bytes, HUGE_PAGE);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn advised_buffers_hold_what_they_are_given() {
        // Sizes below, at and well above a huge page (the advice covers only whole pages).
        for len in [0, 1, 7, HUGE_PAGE / 8, 3 * HUGE_PAGE / 8 + 5] {
            let z = zeroed_words(len).expect("memory");
            assert_eq!(z.len(), len);
            assert!(z.iter().all(|&w| w == 0));
            let src: Vec<u64> = (0..len as u64)
                .map(|i| i.wrapping_mul(0x9E37_79B9))
                .collect();
            assert_eq!(copy_words(&src).expect("memory"), src);
        }
    }

    #[test]
    fn a_buffer_larger_than_memory_is_none_not_an_abort() {
        assert!(zeroed_words(usize::MAX / 16).is_none());
    }
}
