//! `replay` writes each scan's outputs as it goes and keeps none of them (issue 12, "Memory
//! bounded"): replaying 60 copies of a scan peaks no higher than replaying 20 (within 10 %),
//! and the live heap when the 60th scan is done is that when the 10th was, give or take what
//! the report keeps per scan (its file names and stage times, about 1.5 kB). Live heap is
//! counted by this test's global allocator, so the figures do not depend on the machine's
//! load or on glibc. With every scan's filaments kept until the end, as before filaments.json
//! was streamed (about 30 kB a scan here), the heap grew 1.5 MB from scan 10 to 60 and the
//! 60-scan peak was 16 % above the 20-scan one: both checks failed.

use filament_qc::bench::soak::{write_recording, Fixture};
use filament_qc::core::config::Config;
use filament_qc::replay::{self, ReplayOptions};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicIsize, Ordering};

/// Bytes allocated now, and the most there have been since the last reset.
static LIVE: AtomicIsize = AtomicIsize::new(0);
static PEAK: AtomicIsize = AtomicIsize::new(0);

struct Counting;

fn grew(by: isize) {
    let now = LIVE.fetch_add(by, Ordering::Relaxed) + by;
    PEAK.fetch_max(now, Ordering::Relaxed);
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        grew(layout.size() as isize);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE.fetch_sub(layout.size() as isize, Ordering::Relaxed);
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        grew(layout.size() as isize);
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        grew(new_size as isize - layout.size() as isize);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn mb(bytes: isize) -> f64 {
    bytes as f64 / 1e6
}

/// Replays `n` copies of the fixture's scan: the peak live heap over the replay, and the live
/// heap as each scan is handed out (its result still alive).
fn replay(f: &Fixture, n: usize) -> (isize, Vec<isize>) {
    let rec = f.dir.path().join(format!("memory_{n}.mcap"));
    write_recording(f, n, &rec).expect("recording");
    let options = ReplayOptions {
        recording: rec,
        design: Some(f.design.clone()),
        out: f.dir.path().join(format!("out_{n}")),
        config: Config::default(),
    };
    let mut live = Vec::with_capacity(n);
    PEAK.store(LIVE.load(Ordering::Relaxed), Ordering::Relaxed);
    let before = LIVE.load(Ordering::Relaxed);
    let report = replay::run_with(&options, &mut |_, _| live.push(LIVE.load(Ordering::Relaxed))).expect("replay");
    let peak = PEAK.load(Ordering::Relaxed) - before;
    assert_eq!((report.processed.len(), report.failed.len()), (n, 0), "{:?}", report.failed);
    (peak, live.iter().map(|l| l - before).collect())
}

#[test]
fn replay_memory_does_not_grow_with_the_number_of_scans() {
    // FQC_REPLAY_MEMORY_POINTS: the scan size (default 20 000 points, a quick run; bench soak
    // uses 229 000).
    let points = std::env::var("FQC_REPLAY_MEMORY_POINTS").ok().and_then(|v| v.parse().ok()).unwrap_or(20_000);
    let fixture = Fixture::build(points, 1).expect("fixture");
    let (peak_20, _) = replay(&fixture, 20);
    let (peak_60, live) = replay(&fixture, 60);
    let (at_10, at_60) = (live[9], live[59]);
    println!(
        "{} points per scan: peak live heap {:.1} MB for 20 scans, {:.1} MB for 60; live heap at scan 10 \
         {:.2} MB, at scan 60 {:.2} MB",
        fixture.points,
        mb(peak_20),
        mb(peak_60),
        mb(at_10),
        mb(at_60)
    );
    assert!(
        at_60 - at_10 < 100_000,
        "live heap grew by {:.2} MB from scan 10 to scan 60: the replay keeps something of every scan",
        mb(at_60 - at_10)
    );
    assert!(
        peak_60 as f64 <= peak_20 as f64 * 1.10,
        "peak live heap {:.1} MB for 60 scans is more than 10 % above {:.1} MB for 20",
        mb(peak_60),
        mb(peak_20)
    );
}
