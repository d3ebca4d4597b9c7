//! The binary's allocator (`filament_qc::malloc::ScanBuffers`), installed here as it is in
//! `filament-qc`: a scan-sized buffer goes back to the kernel when freed, even after glibc
//! would have raised its mmap threshold above it; it is advised to use huge pages; growing,
//! shrinking and zeroing across the size where it takes over keep the contents.
//!
//! With `System` as this file's allocator the first test fails (the 16 MB buffer stays
//! resident: 0 MB given back) and the second finds no huge-page advice.

use filament_qc::malloc::{ScanBuffers, LARGE};

#[global_allocator]
static ALLOCATOR: ScanBuffers = ScanBuffers;

const MB: usize = 1 << 20;

/// One test at a time: the tests run on threads of one process, and one's allocations would
/// move the resident size another measures.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn alone() -> std::sync::MutexGuard<'static, ()> {
    ONE_AT_A_TIME.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

fn status_kb(key: &str) -> usize {
    let status = std::fs::read_to_string("/proc/self/status").expect("/proc/self/status");
    let line = status.lines().find(|l| l.starts_with(key)).unwrap_or_else(|| panic!("{key} in /proc/self/status"));
    line.split_whitespace().nth(1).and_then(|v| v.parse().ok()).expect("a number of kB")
}

/// A buffer of `len` bytes, every page written (so that it is resident).
fn touched(len: usize) -> Vec<u8> {
    let mut v = Vec::with_capacity(len);
    v.resize(len, 7u8);
    v
}

#[test]
fn a_freed_scan_buffer_leaves_the_process() {
    let _alone = alone();
    // glibc unmaps a freed 30 MB block and raises its threshold to 30 MB: a 16 MB buffer would
    // then come from its heap and stay resident once freed.
    drop(touched(30 * MB));
    let buffer = touched(16 * MB);
    let with = status_kb("VmRSS:");
    drop(buffer);
    let without = status_kb("VmRSS:");
    let returned_mb = with.saturating_sub(without) as f64 / 1024.0;
    assert!(returned_mb > 15.0, "freeing a 16 MB buffer gave back {returned_mb:.1} MB (RSS {with} -> {without} kB)");
}

/// The smaps entry of the mapping holding `addr`: its lines after the range.
fn smaps_of(addr: usize) -> Option<Vec<String>> {
    let smaps = std::fs::read_to_string("/proc/self/smaps").ok()?;
    let mut lines = smaps.lines();
    while let Some(line) = lines.next() {
        let Some((range, _)) = line.split_once(' ') else { continue };
        let Some((lo, hi)) = range.split_once('-') else { continue };
        let (Ok(lo), Ok(hi)) = (usize::from_str_radix(lo, 16), usize::from_str_radix(hi, 16)) else { continue };
        if (lo..hi).contains(&addr) {
            // The entry's fields (`Name: value`) up to the next mapping's range.
            let field = |l: &&str| l.split_whitespace().next().is_some_and(|t| t.ends_with(':'));
            return Some(lines.take_while(field).map(str::to_string).collect());
        }
    }
    None
}

#[test]
fn a_scan_buffer_is_advised_to_use_huge_pages() {
    let _alone = alone();
    let thp = std::fs::read_to_string("/sys/kernel/mm/transparent_hugepage/enabled").unwrap_or_default();
    if thp.is_empty() || thp.contains("[never]") {
        eprintln!("transparent huge pages are off on this machine ({}): nothing to check", thp.trim());
        return;
    }
    let buffer = touched(8 * MB);
    let entry = smaps_of(buffer.as_ptr() as usize).expect("the buffer's mapping in /proc/self/smaps");
    let flags = entry.iter().find(|l| l.starts_with("VmFlags:")).expect("VmFlags");
    // hg: MADV_HUGEPAGE was given for this mapping.
    assert!(flags.split_whitespace().any(|f| f == "hg"), "no huge-page advice: {flags}");
}

#[test]
fn buffers_keep_their_contents_across_the_threshold() {
    let _alone = alone();
    // Grown from the system allocator's side into a mapping of its own.
    let mut v: Vec<u32> = (0..(LARGE / 8) as u32).collect();
    v.extend((LARGE / 8) as u32..(3 * LARGE / 4) as u32);
    assert!(v.capacity() * 4 >= LARGE);
    // Grown as a mapping (mremap), then shrunk back to the system's side.
    v.reserve_exact(4 * LARGE);
    v.extend((3 * LARGE / 4) as u32..(LARGE as u32));
    assert!(v.iter().enumerate().all(|(i, &x)| x as usize == i), "contents after growing");
    v.truncate(1000);
    v.shrink_to_fit();
    assert!(v.iter().enumerate().all(|(i, &x)| x as usize == i), "contents after shrinking");
    // Zeroed buffers, fresh and after a written one of the same size was freed.
    for _ in 0..2 {
        let mut z = vec![0u64; LARGE / 4];
        assert!(z.iter().all(|&x| x == 0));
        z.iter_mut().for_each(|x| *x = u64::MAX);
    }
    // An alignment beyond a page is the system allocator's, and holds.
    let layout = std::alloc::Layout::from_size_align(2 * LARGE, 1 << 16).expect("layout");
    // SAFETY: a non-zero layout, freed with itself below.
    unsafe {
        let p = std::alloc::alloc(layout);
        assert!(!p.is_null() && (p as usize).is_multiple_of(1 << 16));
        std::alloc::dealloc(p, layout);
    }
}
