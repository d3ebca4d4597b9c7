//! The node's (and `filament-qc replay`'s) per-scan buffers go back to the operating system
//! when freed.
//!
//! glibc serves allocations above its mmap threshold with mmap and unmaps them on free, but
//! after the first such free it raises the threshold up to 32 MiB, so from then on the scan,
//! raster and message buffers (0.3-20 MB each, several per scan) come from its per-thread
//! arenas, which keep freed memory: the node's RSS then wanders by tens of MB with whichever
//! arena served the last scan. A fixed threshold keeps them mmapped. Measured with `bench
//! soak` (BENCHMARKS.md "Soak"): RSS between scans about halves and no longer wanders.

/// Buffers at least this large are mmapped: every per-scan buffer (a 0.2 M point scan is
/// 3.7 MB), while small allocations (messages' strings, tf, DDS bookkeeping) stay in the arenas.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
const MMAP_THRESHOLD: i32 = 256 * 1024;

/// Sets glibc's mmap threshold to a fixed `MMAP_THRESHOLD` (256 KiB) (no-op on other C libraries).
pub fn return_large_buffers_to_the_os() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        use std::ffi::c_int;
        extern "C" {
            fn mallopt(param: c_int, value: c_int) -> c_int;
        }
        // glibc's malloc.h: M_MMAP_THRESHOLD.
        const M_MMAP_THRESHOLD: c_int = -3;
        // SAFETY: mallopt only sets an allocator parameter; it is thread-safe and any value
        // up to HEAP_MAX/2 is valid. It returns 0 on failure, which leaves glibc's default.
        let ok = unsafe { mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD) };
        if ok == 0 {
            tracing::warn!("mallopt(M_MMAP_THRESHOLD) failed; freed scan buffers may stay in the heap");
        }
    }
}
