//! The global allocator: the system's, asking Linux to back large blocks with transparent huge
//! pages (2 MB) where the kernel grants them only on request.
//!
//! Why: building the BVH of a 1M-triangle mesh writes some 200 MB of fresh memory (the binned
//! boxes, the binary nodes, the wide nodes, the triangles in slot order), and with 4 KB pages every
//! first touch is a page fault, which in a virtual machine is an expensive exit. These machines
//! run transparent huge pages in `madvise` mode (`/sys/kernel/mm/transparent_hugepage/enabled`),
//! so a process gets them only for memory it has advised. Measured on the terrain of
//! `raystep bench` (999,698 triangles), this allocator against the system's, alternating runs:
//! - `raystep render` at 1920 px, depth 5, one thread: 90,379 page faults against 13,874-14,150
//!   (`perf stat`; 14,509 with the system switched to THP `always`), system time 0.22-0.25 s
//!   against 0.12-0.14 s, and a shorter wall time in each of 3 pairs (by 2-5 %);
//! - `World::new` in a fresh process (the bvh_build example with this allocator, 7 pairs):
//!   median 0.444 against 0.388 s per M triangles, best 0.304 against 0.288.
//!
//! The traversal's times did not change: its working set is in the caches and TLB either way.
//!
//! The advice changes how the kernel backs the pages, never their contents: the image is the
//! same with or without it. Where it is refused (another kernel, THP off), nothing changes.
//! This is the program's only `unsafe` code: a global allocator is an `unsafe` trait, and
//! `madvise` a C call; the library forbids `unsafe` altogether.

use std::alloc::{GlobalAlloc, Layout, System};

/// [`System`], with large blocks advised for huge pages.
pub struct HugePages;

/// Blocks from this size are advised: only their 2 MB-aligned interior can be a huge page, and
/// smaller blocks rarely have one.
const MIN_ADVISED: usize = 4 << 20;

/// The huge page size of x86-64 and of most 64-bit Linux targets.
const HUGE_PAGE: usize = 2 << 20;

// SAFETY: every method forwards to `System` under the same contract (same layout, same pointer);
// `advise` neither reads nor writes the block and cannot make it invalid.
unsafe impl GlobalAlloc for HugePages {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's contract for `alloc` is `System.alloc`'s.
        let p = unsafe { System.alloc(layout) };
        advise(p, layout.size());
        p
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: as for `alloc`.
        let p = unsafe { System.alloc_zeroed(layout) };
        advise(p, layout.size());
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System` (every block of this allocator does) with `layout`.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if new_size < MIN_ADVISED {
            // SAFETY: as for `dealloc`; the caller's contract for `realloc` is `System.realloc`'s.
            return unsafe { System.realloc(ptr, layout, new_size) };
        }
        // A large block: a new advised one, then the copy (the trait's default `realloc`).
        // `System.realloc` would copy first, into pages that the advice afterwards comes too
        // late for (measured: 28,000 of the terrain's 41,000 remaining page faults were that
        // copy). Large shrinks take this path too: leaving them to `System.realloc` measured
        // 20,000 faults on the terrain against 12,000-13,000 (the system moves such blocks into
        // fresh pages, presumably: not traced further).
        // SAFETY: the caller guarantees `new_size`, rounded up to `layout.align()`, does not
        // overflow `isize`, which is what `Layout` requires.
        let new_layout = unsafe { Layout::from_size_align_unchecked(new_size, layout.align()) };
        // SAFETY: `new_layout` has a non-zero size (at least `MIN_ADVISED`).
        let p = unsafe { self.alloc(new_layout) };
        if !p.is_null() {
            // SAFETY: both blocks are valid for the smaller of the two sizes and do not overlap
            // (the new one was just allocated); `ptr` was allocated here with `layout`.
            unsafe {
                std::ptr::copy_nonoverlapping(ptr, p, layout.size().min(new_size));
                self.dealloc(ptr, layout);
            }
        }
        p
    }
}

/// Advises the whole 2 MB pages inside a block of `size` bytes at `p` (a no-op for small blocks,
/// null pointers and other systems). The advice is only a hint: its result is ignored.
#[inline]
fn advise(p: *mut u8, size: usize) {
    #[cfg(target_os = "linux")]
    if size >= MIN_ADVISED && !p.is_null() {
        let start = (p as usize).next_multiple_of(HUGE_PAGE);
        let end = (p as usize + size) & !(HUGE_PAGE - 1);
        if end > start {
            // SAFETY: `[start, end)` is page-aligned and inside the block just allocated for the
            // caller; MADV_HUGEPAGE changes only how the kernel backs it (its contents and
            // accessibility stay as they are), so no Rust reference can be affected.
            unsafe {
                libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (p, size);
}

#[cfg(test)]
mod tests {
    /// A 4 KB-aligned element, so that a `Vec` of them reallocates with that alignment.
    #[derive(Clone, Copy)]
    #[repr(C, align(4096))]
    struct Page([u8; 4096]);

    /// Growing across the advised size takes the copying path, shrinking below it the system's:
    /// contents and alignment survive both (the test binary runs on this allocator too).
    #[test]
    fn reallocation_keeps_contents_and_alignment() {
        let page = |i: usize| Page([(i % 251) as u8; 4096]);
        let mut v: Vec<Page> = Vec::with_capacity(256); // 1 MB: below the advised size
        v.extend((0..256).map(page));
        for n in [2048, 5000] {
            // 8 MB, then about 20 MB: advised blocks, reached by `realloc`
            v.reserve_exact(n - v.len());
            assert_eq!(v.as_ptr() as usize % 4096, 0);
            v.extend((v.len()..n).map(page));
        }
        v.truncate(300);
        v.shrink_to_fit(); // back below the advised size
        assert_eq!(v.as_ptr() as usize % 4096, 0);
        assert!(
            v.iter()
                .enumerate()
                .all(|(i, p)| p.0.iter().all(|&b| b == (i % 251) as u8))
        );

        let mut bytes = vec![7u8; 3 << 20];
        bytes.resize(9 << 20, 9);
        assert!(bytes[..3 << 20].iter().all(|&b| b == 7));
        assert!(bytes[3 << 20..].iter().all(|&b| b == 9));
    }
}
