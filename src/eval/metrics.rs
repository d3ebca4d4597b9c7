//! Pixel scores of matched filaments (the paper's Figure 6) and their summary over a scan.

use serde::Serialize;

/// One label and the detection the assignment gave it, scored cell by cell.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PairMetrics {
    pub label: u32,
    pub detection: u32,
    pub iou: f64,
    /// TP / (TP + FP): how much of the detection is the labelled filament.
    pub precision: f64,
    /// TP / (TP + FN): how much of the labelled filament was found.
    pub recall: f64,
    pub f1: f64,
    /// Cells (TP, FP, FN) on the evaluation grid.
    pub true_positive: u64,
    pub false_positive: u64,
    pub false_negative: u64,
    /// IoU reached the match threshold: the label counts as detected.
    pub detected: bool,
}

impl PairMetrics {
    pub fn new(
        label: u32,
        detection: u32,
        intersection: u64,
        label_area: u64,
        detection_area: u64,
        min_iou: f64,
    ) -> Self {
        let tp = intersection;
        let (fp, fn_) = (detection_area.saturating_sub(tp), label_area.saturating_sub(tp));
        let ratio = |num: u64, den: u64| if den == 0 { 0.0 } else { num as f64 / den as f64 };
        let iou = ratio(tp, tp + fp + fn_);
        let (precision, recall) = (ratio(tp, tp + fp), ratio(tp, tp + fn_));
        let f1 = if precision + recall > 0.0 { 2.0 * precision * recall / (precision + recall) } else { 0.0 };
        Self {
            label,
            detection,
            iou,
            precision,
            recall,
            f1,
            true_positive: tp,
            false_positive: fp,
            false_negative: fn_,
            detected: iou >= min_iou,
        }
    }
}

/// Counts and means over one scan. "Matched" means matched at the IoU threshold; a mean over
/// no values is `None` (JSON null) rather than a made-up 0 or NaN.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    pub labelled: usize,
    pub detections: usize,
    pub detected: usize,
    pub missed: usize,
    pub spurious: usize,
    /// Over all labels, 0 for the missed ones.
    pub mean_iou: Option<f64>,
    pub mean_iou_matched: Option<f64>,
    pub mean_precision_matched: Option<f64>,
    pub mean_recall_matched: Option<f64>,
    pub mean_f1_matched: Option<f64>,
    /// Over all labels, 0 for the missed ones.
    pub mean_precision: Option<f64>,
    pub mean_recall: Option<f64>,
    pub mean_f1: Option<f64>,
}

impl Summary {
    pub fn new(pairs: &[PairMetrics], labelled: usize, detections: usize) -> Self {
        let matched: Vec<&PairMetrics> = pairs.iter().filter(|p| p.detected).collect();
        let sum = |f: fn(&PairMetrics) -> f64| matched.iter().map(|p| f(p)).sum::<f64>();
        let mean = |total: f64, n: usize| (n > 0).then(|| total / n as f64);
        let (iou, p, r, f1) = (sum(|p| p.iou), sum(|p| p.precision), sum(|p| p.recall), sum(|p| p.f1));
        let n = matched.len();
        Self {
            labelled,
            detections,
            detected: n,
            missed: labelled - n,
            spurious: detections - n,
            mean_iou: mean(iou, labelled),
            mean_iou_matched: mean(iou, n),
            mean_precision_matched: mean(p, n),
            mean_recall_matched: mean(r, n),
            mean_f1_matched: mean(f1, n),
            mean_precision: mean(p, labelled),
            mean_recall: mean(r, labelled),
            mean_f1: mean(f1, labelled),
        }
    }
}

/// Quantile q in [0, 1] of sorted values, interpolating linearly between order statistics
/// (numpy's default), so the median of an even count is the mean of the middle two.
pub fn quantile_sorted(sorted: &[f64], q: f64) -> Option<f64> {
    let last = sorted.len().checked_sub(1)?;
    let pos = q.clamp(0.0, 1.0) * last as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    Some(sorted[lo] + (pos - lo as f64) * (sorted[hi] - sorted[lo]))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn pair_scores_from_cell_counts() {
        // Label 100 cells, detection 80 cells, 60 shared: FP 20, FN 40.
        let m = PairMetrics::new(3, 4, 60, 100, 80, 0.5);
        assert_eq!((m.true_positive, m.false_positive, m.false_negative), (60, 20, 40));
        assert!((m.iou - 0.5).abs() < 1e-12 && m.detected);
        assert!((m.precision - 0.75).abs() < 1e-12 && (m.recall - 0.6).abs() < 1e-12);
        assert!((m.f1 - 2.0 * 0.75 * 0.6 / 1.35).abs() < 1e-12);
        let empty = PairMetrics::new(1, 1, 0, 0, 0, 0.5);
        assert_eq!((empty.iou, empty.precision, empty.recall, empty.f1, empty.detected), (0.0, 0.0, 0.0, 0.0, false));
    }

    #[test]
    fn summary_counts_missed_as_zero_in_the_all_label_means() {
        let pairs = [PairMetrics::new(1, 1, 80, 100, 80, 0.5), PairMetrics::new(2, 2, 30, 100, 100, 0.5)];
        let s = Summary::new(&pairs, 3, 4);
        assert_eq!((s.detected, s.missed, s.spurious), (1, 2, 3));
        assert_eq!(s.mean_iou_matched, Some(0.8));
        assert!((s.mean_iou.unwrap() - 0.8 / 3.0).abs() < 1e-12);
        assert_eq!((s.mean_precision_matched, s.mean_recall_matched), (Some(1.0), Some(0.8)));
        assert!((s.mean_precision.unwrap() - 1.0 / 3.0).abs() < 1e-12);
        let none = Summary::new(&[], 0, 0);
        assert_eq!((none.mean_iou, none.mean_f1_matched), (None, None));
    }

    #[test]
    fn quantiles_interpolate() {
        assert_eq!(quantile_sorted(&[], 0.5), None);
        assert_eq!(quantile_sorted(&[1.0, 2.0, 3.0, 4.0], 0.5), Some(2.5));
        assert_eq!(quantile_sorted(&[1.0, 2.0, 3.0, 4.0], 1.0), Some(4.0));
        let v: Vec<f64> = (0..=100).map(f64::from).collect();
        assert_eq!(quantile_sorted(&v, 0.95), Some(95.0));
    }
}
