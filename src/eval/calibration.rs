//! Calibration of per-point boundary uncertainties: in what fraction of boundary columns the
//! detected interlayer lies within k sigma of the labelled one, and how large the sigmas are.
//! A 1-sigma that is honest puts about 95 % of Gaussian errors within 2 sigma; a detector that
//! claims too little uncertainty scores far less, one that claims too much scores ~100 % with
//! large sigmas, so both figures are read together.

use crate::eval::metrics::quantile_sorted;
use crate::eval::{Evaluation, Grid};
use crate::geometry::polyline_at;
use crate::report::{FilamentRecord, ScanFilaments};
use serde::Serialize;

/// One boundary column: |detected - labelled| and the detection's 1-sigma there, in mm.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CalibrationSample {
    pub error_mm: f64,
    pub sigma_mm: f64,
}

/// Samples pooled over boundaries (and, by [`Calibration::extend`], over scans and walls).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Calibration {
    pub samples: Vec<CalibrationSample>,
}

impl Calibration {
    /// Fraction of columns with |error| <= k sigma; `None` without samples.
    pub fn fraction_within(&self, k: f64) -> Option<f64> {
        let n = self.samples.len();
        (n > 0).then(|| self.samples.iter().filter(|s| s.error_mm <= k * s.sigma_mm).count() as f64 / n as f64)
    }

    pub fn median_sigma_mm(&self) -> Option<f64> {
        let mut sigmas: Vec<f64> = self.samples.iter().map(|s| s.sigma_mm).collect();
        sigmas.sort_by(f64::total_cmp);
        quantile_sorted(&sigmas, 0.5)
    }

    pub fn extend(&mut self, other: &Calibration) {
        self.samples.extend_from_slice(&other.samples);
    }
}

/// The calibration of one scan's detections against its labels, over the matched pairs of
/// `evaluation` (detected at the match threshold) on its grid.
pub fn calibration(labels: &ScanFilaments, detections: &ScanFilaments, evaluation: &Evaluation) -> Calibration {
    fn find(set: &ScanFilaments, index: u32) -> Option<&FilamentRecord> {
        set.filaments.iter().find(|f| f.index == index)
    }
    let pairs: Vec<(&FilamentRecord, &FilamentRecord)> = evaluation
        .pairs
        .iter()
        .filter(|p| p.detected)
        .filter_map(|p| Some((find(labels, p.label)?, find(detections, p.detection)?)))
        .collect();
    calibration_of_pairs(&pairs, &evaluation.grid)
}

/// For each (label, detection) pair, at every grid column centre that both upper edges span:
/// the error of the detected upper edge and its sigma interpolated linearly between the
/// detection's points (the upper edge of a filament is the interlayer above it, as in the
/// boundary error). Detections without one sigma per upper point are left out.
pub fn calibration_of_pairs(pairs: &[(&FilamentRecord, &FilamentRecord)], grid: &Grid) -> Calibration {
    let mut samples = Vec::new();
    for (label, detection) in pairs {
        if detection.upper_sigma.len() != detection.upper.len() || detection.upper.is_empty() || label.upper.is_empty()
        {
            continue;
        }
        let sigma: Vec<[f64; 2]> =
            detection.upper.iter().zip(&detection.upper_sigma).map(|(p, s)| [p[0], *s]).collect();
        let span = |line: &[[f64; 2]]| (line[0][0], line[line.len() - 1][0]);
        let ((l0, l1), (d0, d1)) = (span(&label.upper), span(&detection.upper));
        let (lo, hi) = (l0.max(d0), l1.min(d1));
        for i in 0..grid.cols {
            let u = grid.col_centre(i);
            if u < lo || u > hi {
                continue;
            }
            let error = polyline_at(&detection.upper, u) - polyline_at(&label.upper, u);
            let s = polyline_at(&sigma, u);
            if error.is_finite() && s.is_finite() {
                samples.push(CalibrationSample { error_mm: error.abs() * 1e3, sigma_mm: s * 1e3 });
            }
        }
    }
    Calibration { samples }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn record(index: u32, upper: Vec<[f64; 2]>, sigma: Vec<f64>) -> FilamentRecord {
        let lower = upper.iter().map(|p| [p[0], 0.0]).collect();
        let mut r = FilamentRecord::geometry(index, lower, upper);
        r.upper_sigma = sigma;
        r
    }

    /// The obvious computation: for each column, walk the segments to the one holding u.
    fn naive(label: &FilamentRecord, det: &FilamentRecord, grid: &Grid) -> (usize, usize, Vec<f64>) {
        fn at(points: &[[f64; 2]], u: f64) -> Option<f64> {
            for w in points.windows(2) {
                if u >= w[0][0] && u <= w[1][0] {
                    let t = if w[1][0] > w[0][0] { (u - w[0][0]) / (w[1][0] - w[0][0]) } else { 1.0 };
                    return Some(w[0][1] + t * (w[1][1] - w[0][1]));
                }
            }
            None
        }
        let sigma: Vec<[f64; 2]> = det.upper.iter().zip(&det.upper_sigma).map(|(p, s)| [p[0], *s]).collect();
        let (mut n, mut within, mut sigmas) = (0, 0, Vec::new());
        for i in 0..grid.cols {
            let u = grid.origin[0] + (i as f64 + 0.5) * grid.cell;
            let (Some(a), Some(b), Some(s)) = (at(&det.upper, u), at(&label.upper, u), at(&sigma, u)) else {
                continue;
            };
            n += 1;
            within += usize::from((a - b).abs() <= 2.0 * s);
            sigmas.push(s * 1e3);
        }
        (n, within, sigmas)
    }

    #[test]
    fn hand_computed_example() {
        let grid = Grid { origin: [0.0, 0.0], cell: 0.25, cols: 4, rows: 1 };
        // Columns at u = 0.125, 0.375, 0.625, 0.875; the detection is 1 mm high everywhere.
        let label = record(1, vec![[0.0, 0.1], [1.0, 0.1]], vec![]);
        let det = record(1, vec![[0.0, 0.101], [1.0, 0.101]], vec![0.0002, 0.0008]);
        let c = calibration_of_pairs(&[(&label, &det)], &grid);
        assert_eq!(c.samples.len(), 4);
        // sigma = 0.2 + 0.6 u mm: 0.275, 0.425, 0.575, 0.725; 2 sigma >= 1 mm from u = 0.5 on.
        assert_eq!(c.fraction_within(2.0), Some(0.5));
        assert!((c.median_sigma_mm().unwrap() - 0.5).abs() < 1e-9);
        assert!(c.samples.iter().all(|s| (s.error_mm - 1.0).abs() < 1e-9));
        // A detection without sigmas contributes nothing.
        let bare = record(1, vec![[0.0, 0.101], [1.0, 0.101]], vec![]);
        assert_eq!(calibration_of_pairs(&[(&label, &bare)], &grid).fraction_within(2.0), None);
    }

    proptest! {
        #[test]
        fn matches_the_naive_reference(
            label_v in prop::collection::vec(0.09f64..0.11, 2..12),
            det_v in prop::collection::vec((0.09f64..0.11, 1e-5f64..0.005), 2..12),
            start in 0.0f64..0.1,
            end in 0.3f64..0.43,
        ) {
            let grid = Grid { origin: [0.0, 0.0], cell: 0.001, cols: 430, rows: 1 };
            let spread = |n: usize, a: f64, b: f64| (0..n).map(move |i| a + (b - a) * i as f64 / (n - 1) as f64);
            let label = record(1, spread(label_v.len(), 0.0, 0.43).zip(&label_v).map(|(u, v)| [u, *v]).collect(), vec![]);
            let det = record(
                1,
                spread(det_v.len(), start, end).zip(&det_v).map(|(u, (v, _))| [u, *v]).collect(),
                det_v.iter().map(|(_, s)| *s).collect(),
            );
            let c = calibration_of_pairs(&[(&label, &det)], &grid);
            let (n, within, mut sigmas) = naive(&label, &det, &grid);
            prop_assert_eq!(c.samples.len(), n);
            let got = c.samples.iter().filter(|s| s.error_mm <= 2.0 * s.sigma_mm).count();
            // Columns exactly on the 2-sigma edge may round either way.
            prop_assert!(got.abs_diff(within) <= 1, "{} vs {}", got, within);
            sigmas.sort_by(f64::total_cmp);
            let median = quantile_sorted(&sigmas, 0.5);
            prop_assert!((c.median_sigma_mm().unwrap_or(-1.0) - median.unwrap_or(-1.0)).abs() < 1e-9);
        }
    }
}
