use super::stats::{median_f64, Spread};
use super::*;

fn ms_(v: u64) -> Duration {
    Duration::from_millis(v)
}

fn run(total: u64, stages: &[(&'static str, u64)], peak: Option<u64>) -> Run {
    let stages = stages.iter().map(|&(n, d)| (n, ms_(d))).collect();
    Run { end_to_end: ms_(total), stages, peak_rss: peak, floor: ms_(total / 4) }
}

#[test]
fn spread_takes_median_and_range() {
    let s = Spread::of(&[ms_(30), ms_(10), ms_(20)]).unwrap();
    assert_eq!((s.median, s.min, s.max), (ms_(20), ms_(10), ms_(30)));
    let even = Spread::of(&[ms_(40), ms_(10), ms_(20), ms_(30)]).unwrap();
    assert_eq!(even.median, ms_(25));
    assert_eq!(Spread::of(&[]), None);
    assert_eq!(even.format_ms(), "25 (10-40)");
    assert_eq!(median_f64(&[3.0, 1.0]), Some(2.0));
    assert_eq!(median_f64(&[]), None);
}

#[test]
fn measure_medians_per_stage_and_memory() {
    let m = Measure {
        points: 1_000_000,
        runs: vec![
            run(700, &[("decode", 30), ("c2m", 100)], Some(80_000_000)),
            run(500, &[("decode", 50), ("c2m", 90)], Some(64_000_000)),
            run(600, &[("decode", 40), ("c2m", 300)], Some(96_000_000)),
        ],
    };
    assert_eq!(m.end_to_end().unwrap().median, ms_(600));
    let stages = m.stages();
    assert_eq!(stages.iter().map(|s| s.0).collect::<Vec<_>>(), ["decode", "c2m"]);
    assert_eq!(stages[0].1.median, ms_(40));
    assert_eq!(stages[1].1, Spread { median: ms_(100), min: ms_(90), max: ms_(300) });
    // 570, 360, 260 ms outside the stages.
    assert_eq!(m.outside_stages().unwrap().median, ms_(360));
    assert!((m.points_per_second().unwrap() - 1e6 / 0.6).abs() < 1e-6);
    // Raw 16 MB: 5, 4 and 6 x raw.
    assert_eq!(m.peak_ratio(), Some((5.0, 4.0, 6.0)));
    assert_eq!(m.floor().unwrap().median, ms_(150));
    assert!((m.floor_ratio().unwrap() - 4.0).abs() < 1e-9);
    let text = format_medians(&m);
    assert!(text.contains("end to end   600 (500-700)  = 1.67 M points/s"), "{text}");
    assert!(text.contains("floor        150 (125-175)"), "{text}");
    assert!(text.contains("end to end / floor  4.00"), "{text}");
    assert!(text.contains("decode 40 (30-50), c2m 100 (90-300)"), "{text}");
    assert!(text.contains("5.00 x raw cloud (4.00-6.00)"), "{text}");
}

#[test]
fn memory_unavailable_is_said() {
    let m = Measure { points: 10, runs: vec![run(5, &[], None)] };
    assert_eq!(m.peak_ratio(), None);
    assert!(format_medians(&m).contains("unavailable"));
}

#[test]
fn series_rows_and_table() {
    let m = Measure {
        points: 2_000_000,
        runs: vec![run(800, &[], Some(64_000_000)), run(600, &[], Some(96_000_000)), run(700, &[], None)],
    };
    let row = SeriesRow::of(&m).unwrap();
    assert_eq!(row.end_to_end.median, ms_(700));
    assert_eq!(row.floor.median, ms_(175));
    assert_eq!(row.peak_ratio, Some(3.0));
    assert!((row.ns_per_point() - 350.0).abs() < 1e-9);
    let table = format_series(&[row]);
    assert_eq!(table.lines().count(), 3, "{table}");
    assert!(table.ends_with("| 2.00 M | 700 (600-800) | 175 | 4.00 | 3.00 | 350 |\n"), "{table}");
    assert_eq!(SeriesRow::of(&Measure { points: 1, runs: Vec::new() }), None);
}
