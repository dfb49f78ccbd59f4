//! The process's allocator: the system's, with every block of 2 MiB or more advised onto
//! transparent huge pages (`madvise(MADV_HUGEPAGE)`, for kernels whose THP mode is
//! `madvise`, as Debian's is).
//!
//! Loading a million-triangle mesh touches about 750 MB of fresh memory (the file, its
//! scan, the mesh, the BVH build's buffers, the tree), and on 4 KiB pages each page is a
//! fault for the kernel to serve and zero: 189 000 faults to the first pixel of the
//! 1.1M-triangle bunny, 71 000 with this allocator (`perf stat -e page-faults`; glibc's
//! `glibc.malloc.hugetlb=1` tunable, which also advises the heap, gets 58 000). System
//! time, on a loaded machine and so only roughly: 0.56-1.03 s before, 0.29-0.68 s after.

use std::alloc::{GlobalAlloc, Layout, System};

/// The system allocator, advising large blocks onto huge pages.
pub struct HugePageAlloc;

/// The huge page size of x86-64 and of most aarch64 kernels, and the smallest block
/// advised.
const HUGE_PAGE: usize = 2 << 20;

/// Pages as `madvise` counts them.
const PAGE: usize = 4096;

/// Advises the pages of the block `p..p + size`. The range starts at the block's own
/// page, not at the next huge page boundary: the kernel places large mappings on huge
/// page boundaries and the allocator's header puts the block just past one, so rounding
/// up would leave out the first 2 MiB of every block. Neighbouring blocks that share the
/// first or last page get the same harmless hint.
fn advise(p: *mut u8, size: usize) {
    if p.is_null() || size < HUGE_PAGE {
        return;
    }
    let start = p as usize / PAGE * PAGE;
    let end = (p as usize).saturating_add(size).next_multiple_of(PAGE);
    // SAFETY: the range covers pages of a block this process owns (and at most parts of
    // its neighbours'); the advice changes how the kernel backs them, never their
    // contents. A failure (an old kernel, THP off) is harmless.
    unsafe {
        libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE);
    }
}

// SAFETY: every call is forwarded to `System` unchanged; `advise` only adds a hint.
unsafe impl GlobalAlloc for HugePageAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's contract is `System`'s.
        let p = unsafe { System.alloc(layout) };
        advise(p, layout.size());
        p
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: as above.
        let p = unsafe { System.alloc_zeroed(layout) };
        advise(p, layout.size());
        p
    }

    unsafe fn dealloc(&self, p: *mut u8, layout: Layout) {
        // SAFETY: as above.
        unsafe { System.dealloc(p, layout) }
    }

    unsafe fn realloc(&self, p: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: as above.
        let q = unsafe { System.realloc(p, layout, new_size) };
        advise(q, new_size);
        q
    }
}

/// Hands the pages of freed blocks back to the kernel (glibc's `malloc_trim`), for a
/// long-lived process after a phase that allocated and freed much: the BVH build's
/// buffers are freed into the heap, where glibc keeps them (blocks below its mmap
/// threshold, which rises to 32 MiB as large blocks are freed). Elsewhere a no-op.
pub fn release_free_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: `malloc_trim` only returns free pages of the heap to the kernel; no block
    // in use moves or changes.
    unsafe {
        libc::malloc_trim(0);
    }
}

/// The size from which glibc serves a block by its own mapping, returned to the kernel
/// when freed. glibc's default starts at 128 KiB and rises, as large blocks are freed, up
/// to 32 MiB; blocks below the risen threshold then live in the per-thread heaps, which
/// keep their pages after the load's buffers are freed. Rendering the 1.1M-triangle bunny,
/// resident memory during the render (VmRSS): 102-116 MB with the default, 81 MB with
/// this; the peak (VmHWM) 396-406 MB, 363 MB.
#[cfg(target_env = "gnu")]
const MMAP_THRESHOLD: libc::c_int = 1 << 20;

/// Sets the allocator's parameters; called once, first thing in `main`.
pub fn configure() {
    #[cfg(target_env = "gnu")]
    // SAFETY: `mallopt` changes a parameter of glibc's allocator; a fixed threshold also
    // stops its dynamic adjustment, which is the point. No block moves.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD);
    }
}
