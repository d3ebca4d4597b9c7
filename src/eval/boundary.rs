//! Interlayer boundary position error: how far, column by column, each detected upper filament
//! edge lies from the labelled one.

use crate::eval::metrics::quantile_sorted;
use serde::Serialize;

/// Error statistics of one labelled boundary: the upper edge of label `label` (the interlayer
/// to the filament above, or the top of the material for the last one).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BoundaryStat {
    pub label: u32,
    /// Matched detection whose upper edge is compared; `None`: the nearest detected upper edge
    /// in each column was used.
    pub detection: Option<u32>,
    /// Grid columns where both edges exist.
    pub samples: usize,
    /// Columns of the label that no detection covers.
    pub uncovered: usize,
    pub mean_mm: Option<f64>,
    pub max_mm: Option<f64>,
}

/// Over all column samples of all boundaries.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BoundaryReport {
    pub samples: usize,
    pub median_mm: Option<f64>,
    pub p95_mm: Option<f64>,
    pub max_mm: Option<f64>,
    pub boundaries: Vec<BoundaryStat>,
    /// Every column sample (mm, sorted), so that reports over several scans can pool them.
    #[serde(skip)]
    pub samples_mm: Vec<f64>,
}

/// Tops of one polygon per grid column (`None` outside it) and its filament index.
pub struct Edge<'a> {
    pub index: u32,
    pub tops: &'a [Option<f64>],
}

/// `matched[k]`: position in `detections` of the detection matched to label k. In a column the
/// matched detection does not reach, the nearest detected upper edge stands in for it.
pub fn boundary_errors(labels: &[Edge<'_>], detections: &[Edge<'_>], matched: &[Option<usize>]) -> BoundaryReport {
    let mut all: Vec<f64> = Vec::new();
    let mut boundaries = Vec::with_capacity(labels.len());
    for (k, label) in labels.iter().enumerate() {
        let own = matched.get(k).copied().flatten().and_then(|d| detections.get(d));
        let (mut samples, mut uncovered, mut sum, mut max) = (0usize, 0usize, 0.0f64, None::<f64>);
        for (col, top) in label.tops.iter().enumerate() {
            let Some(v) = *top else { continue };
            let at = |d: &Edge<'_>| d.tops.get(col).copied().flatten();
            let nearest = || detections.iter().filter_map(at).map(|w| (w - v).abs()).min_by(f64::total_cmp);
            let Some(err) = own.and_then(at).map(|w| (w - v).abs()).or_else(nearest) else {
                uncovered += 1;
                continue;
            };
            let mm = err * 1e3;
            all.push(mm);
            samples += 1;
            sum += mm;
            max = Some(max.map_or(mm, |m| m.max(mm)));
        }
        boundaries.push(BoundaryStat {
            label: label.index,
            detection: own.map(|d| d.index),
            samples,
            uncovered,
            mean_mm: (samples > 0).then(|| sum / samples as f64),
            max_mm: max,
        });
    }
    all.sort_by(f64::total_cmp);
    BoundaryReport {
        samples: all.len(),
        median_mm: quantile_sorted(&all, 0.5),
        p95_mm: quantile_sorted(&all, 0.95),
        max_mm: all.last().copied(),
        boundaries,
        samples_mm: all,
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn matched_edge_first_then_nearest() {
        let label = [Some(0.100), Some(0.100), Some(0.100), None];
        let matched = [Some(0.102), None, Some(0.097), Some(0.2)];
        let other = [Some(0.150), Some(0.101), None, None];
        let labels = [Edge { index: 1, tops: &label }];
        let dets = [Edge { index: 7, tops: &matched }, Edge { index: 8, tops: &other }];
        let r = boundary_errors(&labels, &dets, &[Some(0)]);
        assert_eq!(r.samples, 3);
        let b = &r.boundaries[0];
        assert_eq!((b.label, b.detection, b.samples, b.uncovered), (1, Some(7), 3, 0));
        assert!((b.mean_mm.unwrap() - 2.0).abs() < 1e-9);
        assert!((r.max_mm.unwrap() - 3.0).abs() < 1e-9 && (r.median_mm.unwrap() - 2.0).abs() < 1e-9);

        let unmatched = boundary_errors(&labels, &dets[1..], &[None]);
        let b = &unmatched.boundaries[0];
        assert_eq!((b.detection, b.samples, b.uncovered), (None, 2, 1));
        assert!((unmatched.max_mm.unwrap() - 50.0).abs() < 1e-9);
    }
}
