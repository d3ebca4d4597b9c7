//! A small seeded run of the randomised accuracy suite end to end: every requested row is in the
//! table, and the same seeds give the same figures.

use filament_qc::bench::suite::{format_suite, run_suite, SuiteOptions};
use filament_qc::config::{Config, Method};
use filament_qc::sim::Phenomenon;

#[test]
fn small_seeded_run_gives_every_row_reproducibly() {
    let options = SuiteOptions {
        phenomena: vec![Phenomenon::Baseline, Phenomenon::Fade, Phenomenon::NoRelief],
        walls: 1,
        tuning: true,
        methods: vec![Method::Paper, Method::Profile],
        path_reference: None,
    };
    let lines = std::sync::Mutex::new(Vec::new());
    let results = run_suite(&options, &Config::default(), &|l| lines.lock().unwrap().push(l.to_string())).unwrap();
    assert_eq!(results.len(), 3);
    assert_eq!(lines.lock().unwrap().len(), 3, "one progress line per wall");
    for r in &results {
        assert_eq!(r.seed, 1);
        assert_eq!(r.scores.len(), 2);
        for (_, s) in &r.scores {
            assert!(s.scans >= 1 && s.detected <= s.labelled && s.ious.len() == s.labelled);
        }
    }
    let table = format_suite(&results, &options);
    for row in [
        "| baseline | paper | 1 |",
        "| baseline | profile | 1 |",
        "| fade | paper | 1 |",
        "| fade | profile | 1 |",
        "| all visible | paper | 2 |",
        "| all visible | profile | 2 |",
        "| no_relief | paper | 1 |",
        "| no_relief | profile | 1 |",
    ] {
        assert_eq!(table.lines().filter(|l| l.starts_with(row)).count(), 1, "{row} missing:\n{table}");
    }
    // Reproducible: one wall again, alone, gives the same scores.
    let again = SuiteOptions { phenomena: vec![Phenomenon::Fade], ..options };
    let repeat = run_suite(&again, &Config::default(), &|_| {}).unwrap();
    assert_eq!(repeat[0], results[1]);
}
