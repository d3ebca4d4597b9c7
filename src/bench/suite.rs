//! The randomised accuracy suite: walls of [`WallSpec::randomised`], many per phenomenon, each
//! simulated once and run through the detectors, with the mean beside the worst wall.
//!
//! Seeds: 1..=99 are the tuning seeds (choose parameters on them only); the report runs on
//! seeds from 1000 on, which no parameter was chosen on. A wall's spec depends on its
//! phenomenon and seed only, so any figure can be reproduced wall by wall.

use crate::bench::accuracy::{self, mean, method_name, ScanScore};
use crate::config::{Config, Method};
use crate::eval::metrics::quantile_sorted;
use crate::eval::Calibration;
use crate::sim::{self, PathReference, Phenomenon, WallSpec};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Seeds parameters may be chosen on.
pub const TUNING_SEEDS: std::ops::RangeInclusive<u64> = 1..=99;
/// The report's walls use seeds from here on.
pub const REPORT_FIRST_SEED: u64 = 1000;
/// A filament reported with more confidence than this is a claim; where nothing can be seen
/// there must be none.
pub const HIDDEN_MAX_CONFIDENCE: f64 = 0.2;

#[derive(Clone, Debug, PartialEq)]
pub struct SuiteOptions {
    pub phenomena: Vec<Phenomenon>,
    /// Walls per phenomenon.
    pub walls: usize,
    /// Use the tuning seeds instead of the report seeds.
    pub tuning: bool,
    pub methods: Vec<Method>,
    /// Overrides every wall's path reference (to isolate its effect); `None`: as drawn.
    pub path_reference: Option<PathReference>,
}

impl Default for SuiteOptions {
    fn default() -> Self {
        Self {
            phenomena: Phenomenon::ALL.to_vec(),
            walls: 20,
            tuning: false,
            methods: vec![Method::Paper, Method::Profile],
            path_reference: None,
        }
    }
}

impl SuiteOptions {
    /// The seeds of each phenomenon's walls.
    pub fn seeds(&self) -> Result<Vec<u64>, String> {
        if self.walls == 0 {
            return Err("--walls must be at least 1".into());
        }
        if self.tuning {
            let last = *TUNING_SEEDS.end();
            if self.walls as u64 > last {
                return Err(format!("only {last} tuning seeds (1..={last}); asked for {} walls", self.walls));
            }
            Ok((1..=self.walls as u64).collect())
        } else {
            Ok((REPORT_FIRST_SEED..REPORT_FIRST_SEED + self.walls as u64).collect())
        }
    }

    pub fn spec(&self, phenomenon: Phenomenon, seed: u64) -> WallSpec {
        let mut spec = WallSpec::randomised(phenomenon, seed);
        if let Some(reference) = self.path_reference {
            spec.path_reference = reference;
        }
        spec
    }
}

/// One wall through one method: its scans' scores pooled.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WallScore {
    pub scans: usize,
    pub failed_scans: usize,
    pub labelled: usize,
    pub detected: usize,
    pub spurious: usize,
    pub ious: Vec<f64>,
    pub precisions: Vec<f64>,
    /// Sorted, mm.
    pub boundary_mm: Vec<f64>,
    pub calibration: Calibration,
    pub confidences: Vec<f64>,
    /// |estimated - true| path z offset per scan that reports one, mm.
    pub path_offset_error_mm: Vec<f64>,
}

impl WallScore {
    fn add(&mut self, s: ScanScore, true_offset: Option<f64>) {
        self.scans += 1;
        self.failed_scans += usize::from(s.failed);
        self.labelled += s.labelled;
        self.detected += s.detected;
        self.spurious += s.spurious;
        self.ious.extend(s.ious);
        self.precisions.extend(s.precisions);
        self.boundary_mm.extend(s.boundary_mm);
        self.boundary_mm.sort_by(f64::total_cmp);
        self.calibration.extend(&s.calibration);
        self.confidences.extend(s.confidences);
        if let (Some(est), Some(truth)) = (s.path_z_offset, true_offset) {
            self.path_offset_error_mm.push((est - truth).abs() * 1e3);
        }
    }
}

/// One simulated wall and what each method made of it.
#[derive(Clone, Debug, PartialEq)]
pub struct WallResult {
    pub phenomenon: Phenomenon,
    pub seed: u64,
    pub hidden: bool,
    pub scores: Vec<(Method, WallScore)>,
}

fn median(values: &[f64]) -> Option<f64> {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    quantile_sorted(&v, 0.5)
}

/// Simulates one wall once and scores every method on each of its scans.
pub fn run_wall(
    spec: &WallSpec,
    seed: u64,
    methods: &[Method],
    base: &Config,
) -> Result<Vec<(Method, WallScore)>, String> {
    let case = sim::simulate(spec, seed).map_err(|e| format!("{}: {e}", spec.name))?;
    let true_offset = median(&case.path_z_offsets);
    methods
        .iter()
        .map(|&method| {
            let config = Config { method, ..base.clone() };
            let prepared = accuracy::prepare(&case, &config)?;
            let mut wall = WallScore::default();
            for scan in &case.scans {
                wall.add(accuracy::score_scan(&case, scan, &prepared, &config)?, true_offset);
            }
            Ok((method, wall))
        })
        .collect()
}

/// Every wall of the suite (walls in parallel), in phenomenon then seed order. `progress` is
/// called after each wall with a line for a person watching.
pub fn run_suite(
    options: &SuiteOptions,
    base: &Config,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<Vec<WallResult>, String> {
    let seeds = options.seeds()?;
    let jobs: Vec<(Phenomenon, u64)> =
        options.phenomena.iter().flat_map(|&p| seeds.iter().map(move |&s| (p, s))).collect();
    let done = AtomicUsize::new(0);
    let started = std::time::Instant::now();
    jobs.par_iter()
        .map(|&(phenomenon, seed)| {
            let spec = options.spec(phenomenon, seed);
            let scores = run_wall(&spec, seed, &options.methods, base)?;
            let n = done.fetch_add(1, Ordering::Relaxed) + 1;
            progress(&format!(
                "bench accuracy: {n}/{} walls done ({}, {:.0} s)",
                jobs.len(),
                spec.name,
                started.elapsed().as_secs_f64()
            ));
            Ok(WallResult { phenomenon, seed, hidden: spec.hidden_layers, scores })
        })
        .collect()
}

/// One row of the table: one phenomenon (or the pooled suite), one method.
#[derive(Clone, Debug, PartialEq)]
pub struct RowSummary {
    pub name: String,
    pub method: Method,
    pub walls: usize,
    pub scans: usize,
    pub failed_scans: usize,
    pub labelled: usize,
    pub detected: usize,
    pub spurious: usize,
    /// Pooled over all labelled filaments (missed = 0), and the lowest wall mean.
    pub mean_iou: f64,
    pub worst_wall_iou: f64,
    /// Pooled over matched filaments, and the lowest wall mean.
    pub precision: f64,
    pub worst_wall_precision: f64,
    pub boundary_median_mm: Option<f64>,
    pub boundary_p95_mm: Option<f64>,
    /// Highest per-wall median and p95.
    pub worst_wall_median_mm: Option<f64>,
    pub worst_wall_p95_mm: Option<f64>,
    /// Fraction of boundary columns within 2 sigma, pooled and the lowest and highest wall;
    /// `None` when no detection carried sigmas.
    pub within_2sigma: Option<f64>,
    pub within_2sigma_walls: Option<[f64; 2]>,
    pub median_sigma_mm: Option<f64>,
    pub confidence_median: Option<f64>,
    pub confidence_max: Option<f64>,
    /// Reported filaments with confidence above [`HIDDEN_MAX_CONFIDENCE`].
    pub confident: usize,
    pub reported: usize,
    pub path_offset_error_median_mm: Option<f64>,
}

/// Pools the walls of one method.
pub fn summarise(name: &str, method: Method, walls: &[&WallScore]) -> RowSummary {
    let pool = |f: &dyn Fn(&WallScore) -> &[f64]| walls.iter().flat_map(|w| f(w).iter().copied()).collect::<Vec<f64>>();
    let sorted = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v
    };
    let boundary = sorted(pool(&|w| &w.boundary_mm));
    let confidences = sorted(pool(&|w| &w.confidences));
    let mut calibration = Calibration::default();
    walls.iter().for_each(|w| calibration.extend(&w.calibration));
    let per_wall_within: Vec<f64> = walls.iter().filter_map(|w| w.calibration.fraction_within(2.0)).collect();
    let fold = |v: &[f64], f: fn(f64, f64) -> f64| v.iter().copied().reduce(f);
    let wall_medians: Vec<f64> = walls.iter().filter_map(|w| quantile_sorted(&w.boundary_mm, 0.5)).collect();
    let wall_p95s: Vec<f64> = walls.iter().filter_map(|w| quantile_sorted(&w.boundary_mm, 0.95)).collect();
    RowSummary {
        name: name.to_string(),
        method,
        walls: walls.len(),
        scans: walls.iter().map(|w| w.scans).sum(),
        failed_scans: walls.iter().map(|w| w.failed_scans).sum(),
        labelled: walls.iter().map(|w| w.labelled).sum(),
        detected: walls.iter().map(|w| w.detected).sum(),
        spurious: walls.iter().map(|w| w.spurious).sum(),
        mean_iou: mean(&pool(&|w| &w.ious)),
        worst_wall_iou: walls.iter().map(|w| mean(&w.ious)).fold(1.0, f64::min),
        precision: mean(&pool(&|w| &w.precisions)),
        worst_wall_precision: walls.iter().map(|w| mean(&w.precisions)).fold(1.0, f64::min),
        boundary_median_mm: quantile_sorted(&boundary, 0.5),
        boundary_p95_mm: quantile_sorted(&boundary, 0.95),
        worst_wall_median_mm: fold(&wall_medians, f64::max),
        worst_wall_p95_mm: fold(&wall_p95s, f64::max),
        within_2sigma: calibration.fraction_within(2.0),
        within_2sigma_walls: fold(&per_wall_within, f64::min)
            .zip(fold(&per_wall_within, f64::max))
            .map(|(a, b)| [a, b]),
        median_sigma_mm: calibration.median_sigma_mm(),
        confidence_median: quantile_sorted(&confidences, 0.5),
        confidence_max: confidences.last().copied(),
        confident: confidences.iter().filter(|&&c| c > HIDDEN_MAX_CONFIDENCE).count(),
        reported: confidences.len(),
        path_offset_error_median_mm: median(&pool(&|w| &w.path_offset_error_mm)),
    }
}

/// The rows of the suite: per phenomenon and method, then the visible phenomena pooled.
pub fn rows(results: &[WallResult], options: &SuiteOptions) -> (Vec<RowSummary>, Vec<RowSummary>) {
    let of = |method: Method, keep: &dyn Fn(&WallResult) -> bool| -> Vec<&WallScore> {
        results
            .iter()
            .filter(|r| keep(r))
            .flat_map(|r| r.scores.iter().filter(|(m, _)| *m == method).map(|(_, s)| s))
            .collect()
    };
    let (mut visible, mut hidden) = (Vec::new(), Vec::new());
    for &p in &options.phenomena {
        for &m in &options.methods {
            let walls = of(m, &|r| r.phenomenon == p);
            let row = summarise(p.name(), m, &walls);
            if p.hides_layers() {
                hidden.push(row);
            } else {
                visible.push(row);
            }
        }
    }
    if options.phenomena.iter().filter(|p| !p.hides_layers()).count() > 1 {
        for &m in &options.methods {
            visible.push(summarise("all visible", m, &of(m, &|r| !r.hidden)));
        }
    }
    (visible, hidden)
}

fn opt(v: Option<f64>, decimals: usize) -> String {
    v.map_or_else(|| "-".to_string(), |v| format!("{v:.decimals$}"))
}

/// The suite as markdown: visible phenomena, then the ones where nothing can be seen.
pub fn format_suite(results: &[WallResult], options: &SuiteOptions) -> String {
    let (visible, hidden) = rows(results, options);
    let mut out = String::new();
    if !visible.is_empty() {
        out.push_str(
            "| phenomenon | method | walls | detected | spurious | mean IoU (worst wall) | precision (worst wall) | boundary median mm (worst wall) | boundary p95 mm (worst wall) | within 2σ (walls) | median σ mm | confidence median | path offset error mm |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
        );
        for r in &visible {
            let within = match (r.within_2sigma, r.within_2sigma_walls) {
                (Some(f), Some([lo, hi])) => format!("{:.1} % ({:.0}-{:.0} %)", 100.0 * f, 100.0 * lo, 100.0 * hi),
                _ => "-".to_string(),
            };
            let failed = if r.failed_scans > 0 { format!(" ({} scans failed)", r.failed_scans) } else { String::new() };
            let _ = writeln!(
                out,
                "| {} | {} | {} | {}/{}{} | {} | {:.3} ({:.3}) | {:.3} ({:.3}) | {} ({}) | {} ({}) | {} | {} | {} | {} |",
                r.name,
                method_name(r.method),
                r.walls,
                r.detected,
                r.labelled,
                failed,
                r.spurious,
                r.mean_iou,
                r.worst_wall_iou,
                r.precision,
                r.worst_wall_precision,
                opt(r.boundary_median_mm, 2),
                opt(r.worst_wall_median_mm, 2),
                opt(r.boundary_p95_mm, 2),
                opt(r.worst_wall_p95_mm, 2),
                within,
                opt(r.median_sigma_mm, 2),
                opt(r.confidence_median, 2),
                opt(r.path_offset_error_median_mm, 1),
            );
        }
    }
    if !hidden.is_empty() {
        if !out.is_empty() {
            out.push('\n');
        }
        let _ = writeln!(
            out,
            "| phenomenon (nothing visible) | method | walls | scans failed | filaments reported | confident (> {HIDDEN_MAX_CONFIDENCE}) | max confidence |\n|---|---|---|---|---|---|---|"
        );
        for r in &hidden {
            let _ = writeln!(
                out,
                "| {} | {} | {} | {}/{} | {} | {} | {} |",
                r.name,
                method_name(r.method),
                r.walls,
                r.failed_scans,
                r.scans,
                r.reported,
                r.confident,
                opt(r.confidence_max, 2)
            );
        }
    }
    out
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::eval::CalibrationSample;

    fn wall(ious: &[f64], errors: &[f64], sigmas: Option<f64>, confidences: &[f64]) -> WallScore {
        let calibration = Calibration {
            samples: sigmas
                .map(|s| errors.iter().map(|&e| CalibrationSample { error_mm: e, sigma_mm: s }).collect())
                .unwrap_or_default(),
        };
        WallScore {
            scans: 1,
            labelled: ious.len(),
            detected: ious.iter().filter(|&&i| i >= 0.5).count(),
            ious: ious.to_vec(),
            precisions: ious.iter().map(|i| i.sqrt()).collect(),
            boundary_mm: errors.to_vec(),
            calibration,
            confidences: confidences.to_vec(),
            ..Default::default()
        }
    }

    #[test]
    fn seeds_are_disjoint_and_bounded() {
        let report = SuiteOptions { walls: 20, ..Default::default() };
        let tuning = SuiteOptions { tuning: true, ..report.clone() };
        let (r, t) = (report.seeds().unwrap(), tuning.seeds().unwrap());
        assert_eq!((r.len(), t.len()), (20, 20));
        assert!(r.iter().all(|s| !TUNING_SEEDS.contains(s)) && t.iter().all(|s| TUNING_SEEDS.contains(s)));
        assert!(SuiteOptions { walls: 100, ..tuning }.seeds().is_err());
        assert!(SuiteOptions { walls: 0, ..report }.seeds().is_err());
    }

    #[test]
    fn summary_pools_walls_and_keeps_the_worst() {
        let a = wall(&[0.9, 0.8], &[1.0, 2.0, 3.0], Some(1.0), &[0.9]);
        let b = wall(&[0.4, 0.0], &[10.0], None, &[0.1, 0.3]);
        let s = summarise("x", Method::Profile, &[&a, &b]);
        assert_eq!((s.walls, s.labelled, s.detected), (2, 4, 2));
        assert!((s.mean_iou - 0.525).abs() < 1e-12 && (s.worst_wall_iou - 0.2).abs() < 1e-12);
        assert_eq!(s.boundary_median_mm, Some(2.5));
        assert_eq!((s.worst_wall_median_mm, s.worst_wall_p95_mm), (Some(10.0), Some(10.0)));
        // Only wall a has sigmas: two of its three columns lie within 2 sigma.
        assert!((s.within_2sigma.unwrap() - 2.0 / 3.0).abs() < 1e-12);
        assert_eq!(s.median_sigma_mm, Some(1.0));
        assert_eq!((s.confident, s.reported, s.confidence_max), (2, 3, Some(0.9)));
    }

    #[test]
    fn table_has_a_row_per_phenomenon_and_method() {
        let options = SuiteOptions::default();
        let results: Vec<WallResult> = Phenomenon::ALL
            .iter()
            .flat_map(|&p| {
                (0..2).map(move |i| WallResult {
                    phenomenon: p,
                    seed: REPORT_FIRST_SEED + i,
                    hidden: p.hides_layers(),
                    scores: vec![
                        (Method::Paper, wall(&[0.8], &[3.0], None, &[0.7])),
                        (Method::Profile, wall(&[0.95], &[0.5], Some(0.4), &[0.1])),
                    ],
                })
            })
            .collect();
        let table = format_suite(&results, &options);
        for p in Phenomenon::ALL {
            for m in ["paper", "profile"] {
                let rows = table.lines().filter(|l| l.starts_with(&format!("| {} | {m} | 2 |", p.name()))).count();
                assert_eq!(rows, 1, "{} {m}:\n{table}", p.name());
            }
        }
        assert_eq!(table.lines().filter(|l| l.starts_with("| all visible |")).count(), 2);
        assert!(table.contains("| no_relief | profile | 2 | 0/2 | 2 | 0 | 0.10 |"), "{table}");
    }
}
