//! Big arrays on 2 MiB pages.
//!
//! Event-driven dynamics reads its arrays in event order, which is random in space: at large N
//! nearly every disk, cell and queue record a collision touches is a cache miss, and with 4 KiB
//! pages nearly every one is a TLB miss too (a page walk, itself often a miss). Linux backs a
//! region with transparent huge pages when asked with `madvise(MADV_HUGEPAGE)` (this machine's
//! setting is `madvise`, the common default), but only for pages not yet touched, so the
//! arrays are allocated, advised, then filled. Small arrays are left alone (they sit in cache,
//! and a huge page would waste memory). The advice changes where memory lives, never a value.

use std::sync::atomic::{AtomicBool, Ordering};

static ENABLED: AtomicBool = AtomicBool::new(true);

/// Turn the advice on or off for engines built from now on (on by default; benchmarks switch
/// it off to measure what it gains).
pub fn set_enabled(on: bool) {
    ENABLED.store(on, Ordering::Relaxed);
}

/// Arrays below this size stay on normal pages.
const MIN_BYTES: usize = 4 << 20;
const HUGE: usize = 2 << 20;

/// Advise the kernel to back the (untouched) capacity of `v` with huge pages.
fn advise<T>(v: &Vec<T>) {
    let bytes = v.capacity() * std::mem::size_of::<T>();
    if bytes < MIN_BYTES || !ENABLED.load(Ordering::Relaxed) {
        return;
    }
    #[cfg(target_os = "linux")]
    {
        let start = v.as_ptr() as usize;
        let lo = (start + HUGE - 1) & !(HUGE - 1);
        let hi = (start + bytes) & !(HUGE - 1);
        if hi > lo {
            // SAFETY: [lo, hi) lies inside `v`'s allocation; MADV_HUGEPAGE changes no content
            // and no mapping the program can observe. A refusal (old kernel, THP off) is fine.
            unsafe {
                libc::madvise(lo as *mut libc::c_void, hi - lo, libc::MADV_HUGEPAGE);
            }
        }
    }
}

/// `vec![x; n]` on huge pages where the system allows.
pub fn filled<T: Clone>(n: usize, x: T) -> Vec<T> {
    let mut v = Vec::with_capacity(n);
    advise(&v);
    v.resize(n, x);
    v
}

/// `items.collect()` into a vector of known length `n`, on huge pages where the system allows.
pub fn collected<T>(n: usize, items: impl IntoIterator<Item = T>) -> Vec<T> {
    let mut v = Vec::with_capacity(n);
    advise(&v);
    v.extend(items);
    v
}
