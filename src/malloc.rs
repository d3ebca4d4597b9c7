//! How the process holds memory: the node's, `filament-qc replay`'s and `bench speed`'s
//! per-scan buffers go back to the operating system when freed, and the largest of them are
//! mapped with transparent huge pages.
//!
//! glibc serves allocations above its mmap threshold with mmap and unmaps them on free, but
//! after the first such free it raises the threshold up to 32 MiB, so from then on the scan,
//! raster and message buffers (0.3-80 MB each, several per scan) come from its per-thread
//! arenas, which keep freed memory: the node's RSS then wanders by tens of MB with whichever
//! arena served the last scan, and a scan's peak includes what the one before freed. A fixed
//! threshold ([`return_large_buffers_to_the_os`]) keeps them mmapped. Measured with `bench
//! soak` (BENCHMARKS.md "Soak"): RSS between scans about halves and no longer wanders.
//!
//! A buffer mapped afresh for every scan is paid for in page faults, one per 4 KiB page the
//! first time it is written: 15 000 for a 5 M-point scan's decoded points alone. [`ScanBuffers`]
//! maps buffers of a huge page and more itself and asks for transparent huge pages there (one
//! fault per 2 MiB), which Linux grants where `/sys/kernel/mm/transparent_hugepage/enabled` is
//! `always` or `madvise` (Debian's and Ubuntu's default). Elsewhere it is plain mmap.

use std::alloc::{GlobalAlloc, Layout, System};

/// Buffers at least this large are mmapped by glibc: every per-scan buffer (a 0.2 M point scan
/// is 3.7 MB), while small allocations (messages' strings, tf, DDS bookkeeping) stay in the
/// arenas.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
const MMAP_THRESHOLD: i32 = 256 * 1024;

/// Sets glibc's mmap threshold to a fixed `MMAP_THRESHOLD` (256 KiB) (no-op on other C libraries).
pub fn return_large_buffers_to_the_os() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // SAFETY: mallopt only sets an allocator parameter; it is thread-safe and any value
        // up to HEAP_MAX/2 is valid. It returns 0 on failure, which leaves glibc's default.
        let ok = unsafe { libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD) };
        if ok == 0 {
            tracing::warn!("mallopt(M_MMAP_THRESHOLD) failed; freed scan buffers may stay in the heap");
        }
    }
}

/// Allocations of at least one huge page (x86-64's and most aarch64 kernels' 2 MiB) are mapped
/// by [`ScanBuffers`]; smaller ones could not use a huge page anyway.
pub const LARGE: usize = 2 << 20;

/// Page alignment every mapping has; a larger alignment is left to the system allocator.
#[cfg(target_os = "linux")]
const PAGE: usize = 4096;

/// The global allocator of the `filament-qc` binary: [`System`], except that allocations of
/// [`LARGE`] bytes and more are anonymous mappings of their own, advised to use transparent
/// huge pages, unmapped when freed and grown in place or moved by `mremap` (no copy).
pub struct ScanBuffers;

#[cfg(target_os = "linux")]
fn is_large(layout: Layout) -> bool {
    layout.size() >= LARGE && layout.align() <= PAGE
}

#[cfg(not(target_os = "linux"))]
fn is_large(_: Layout) -> bool {
    false
}

#[cfg(target_os = "linux")]
fn map(size: usize) -> *mut u8 {
    // SAFETY: a fresh private anonymous mapping; nothing else refers to its range.
    let p = unsafe {
        libc::mmap(
            std::ptr::null_mut(),
            size,
            libc::PROT_READ | libc::PROT_WRITE,
            libc::MAP_PRIVATE | libc::MAP_ANONYMOUS,
            -1,
            0,
        )
    };
    if p == libc::MAP_FAILED {
        return std::ptr::null_mut();
    }
    // Only advice: refused (THP disabled, an old kernel), the mapping keeps 4 KiB pages.
    // SAFETY: the range is the mapping just made.
    unsafe { libc::madvise(p, size, libc::MADV_HUGEPAGE) };
    p.cast()
}

#[cfg(not(target_os = "linux"))]
fn map(_: usize) -> *mut u8 {
    unreachable!("is_large is false off Linux")
}

/// # Safety
/// `ptr` and `size` are a mapping made by [`map`] (or [`remap`]) and not used afterwards.
#[cfg(target_os = "linux")]
unsafe fn unmap(ptr: *mut u8, size: usize) {
    // SAFETY: the caller's contract. munmap fails only on a bad range, which it is not.
    unsafe { libc::munmap(ptr.cast(), size) };
}

#[cfg(not(target_os = "linux"))]
unsafe fn unmap(_: *mut u8, _: usize) {
    unreachable!("is_large is false off Linux")
}

/// # Safety
/// As [`unmap`]; on success the old range is not used again, on failure (null) it is unchanged.
#[cfg(target_os = "linux")]
unsafe fn remap(ptr: *mut u8, old: usize, new: usize) -> *mut u8 {
    // SAFETY: the caller's contract; MAYMOVE keeps the contents (and the huge-page advice,
    // which belongs to the mapping).
    let p = unsafe { libc::mremap(ptr.cast(), old, new, libc::MREMAP_MAYMOVE) };
    if p == libc::MAP_FAILED {
        std::ptr::null_mut()
    } else {
        p.cast()
    }
}

#[cfg(not(target_os = "linux"))]
unsafe fn remap(_: *mut u8, _: usize, _: usize) -> *mut u8 {
    unreachable!("is_large is false off Linux")
}

// SAFETY: every pointer is freed by the side that made it, told apart by the layout the caller
// must pass back unchanged (a large layout is always mapped, a small one always the system's);
// mappings are page-aligned, so any alignment up to PAGE holds, and fresh mappings are zeroed.
unsafe impl GlobalAlloc for ScanBuffers {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if is_large(layout) {
            map(layout.size())
        } else {
            // SAFETY: forwarded with the caller's layout.
            unsafe { System.alloc(layout) }
        }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if is_large(layout) {
            map(layout.size())
        } else {
            // SAFETY: forwarded with the caller's layout.
            unsafe { System.alloc_zeroed(layout) }
        }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        if is_large(layout) {
            // SAFETY: a large layout's pointer came from map or remap with this size.
            unsafe { unmap(ptr, layout.size()) }
        } else {
            // SAFETY: a small layout's pointer came from System with this layout.
            unsafe { System.dealloc(ptr, layout) }
        }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: the caller guarantees new_size, rounded to the alignment, does not overflow.
        let new = unsafe { Layout::from_size_align_unchecked(new_size, layout.align()) };
        match (is_large(layout), is_large(new)) {
            // SAFETY: forwarded with the caller's layout and size.
            (false, false) => unsafe { System.realloc(ptr, layout, new_size) },
            // SAFETY: ptr is a mapping of layout.size() bytes.
            (true, true) => unsafe { remap(ptr, layout.size(), new_size) },
            _ => {
                // SAFETY: new has a non-zero size (one side is large, the other was allocated).
                let moved = unsafe { self.alloc(new) };
                if !moved.is_null() {
                    // SAFETY: both blocks hold at least the smaller size and do not overlap.
                    unsafe {
                        std::ptr::copy_nonoverlapping(ptr, moved, layout.size().min(new_size));
                        self.dealloc(ptr, layout);
                    }
                }
                moved
            }
        }
    }
}
