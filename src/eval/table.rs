//! Plain-text evaluation report: the paper's Table 1, a per-filament score table, the summary
//! and the boundary error.

use crate::eval::Evaluation;
use std::fmt::Write as _;

fn opt(v: Option<f64>, decimals: usize) -> String {
    v.map_or_else(|| "-".to_string(), |v| format!("{v:.decimals$}"))
}

fn join<T>(items: &[T], f: impl Fn(&T) -> String) -> String {
    items.iter().map(f).collect::<Vec<_>>().join(" ")
}

/// The report a person reads after `filament-qc eval`; every number is also in the JSON.
pub fn format_report(e: &Evaluation) -> String {
    let mut out = String::new();
    // Writing to a String cannot fail; the results are ignored for that reason only.
    let _ = writeln!(
        out,
        "IoU between labelled and detected filaments (overlaps with IoU >= {:.2})",
        e.params.table_min_iou
    );
    let _ = writeln!(out, "{:>5} | {:<12} | IoU", "Label", "Detections");
    for row in &e.table {
        let dets = join(&row.overlaps, |o| o.detection.to_string());
        let ious = join(&row.overlaps, |o| format!("{:.2}", o.iou));
        let _ = writeln!(out, "{:>5} | {:<12} | {}", row.label, if dets.is_empty() { "-" } else { &dets }, ious);
    }

    let _ = writeln!(out, "\nOne-to-one matching (maximum total IoU; detected at IoU >= {:.2})", e.params.match_iou);
    let _ =
        writeln!(out, "{:>5} {:>9} {:>6} {:>9} {:>7} {:>6}", "Label", "Detection", "IoU", "Precision", "Recall", "F1");
    for &label in &e.labels {
        match e.pairs.iter().find(|p| p.label == label) {
            Some(p) => {
                let _ = writeln!(
                    out,
                    "{:>5} {:>9} {:>6.2} {:>9.2} {:>7.2} {:>6.2}{}",
                    p.label,
                    p.detection,
                    p.iou,
                    p.precision,
                    p.recall,
                    p.f1,
                    if p.detected { "" } else { "  below threshold: missed" }
                );
            }
            None => {
                let _ = writeln!(out, "{label:>5} {:>9} {:>6} {:>9} {:>7} {:>6}  missed", "-", "-", "-", "-", "-");
            }
        }
    }

    let s = &e.summary;
    let _ = writeln!(out, "\nSummary");
    let _ = writeln!(
        out,
        "labelled {}, detections {}, detected {}, missed {}, spurious {}",
        s.labelled, s.detections, s.detected, s.missed, s.spurious
    );
    let list = |v: &[u32]| if v.is_empty() { "none".to_string() } else { join(v, u32::to_string) };
    let _ = writeln!(out, "missed labels: {}; spurious detections: {}", list(&e.missed), list(&e.spurious));
    let _ = writeln!(
        out,
        "mean IoU {} over all labels (missed = 0), {} over matched",
        opt(s.mean_iou, 3),
        opt(s.mean_iou_matched, 3)
    );
    let _ = writeln!(
        out,
        "mean precision / recall / F1: {} / {} / {} over matched, {} / {} / {} over all labels",
        opt(s.mean_precision_matched, 3),
        opt(s.mean_recall_matched, 3),
        opt(s.mean_f1_matched, 3),
        opt(s.mean_precision, 3),
        opt(s.mean_recall, 3),
        opt(s.mean_f1, 3)
    );

    let b = &e.boundary;
    let _ = writeln!(
        out,
        "\nInterlayer boundary error (upper edge of each label): median {} mm, p95 {} mm, max {} mm over {} columns",
        opt(b.median_mm, 2),
        opt(b.p95_mm, 2),
        opt(b.max_mm, 2),
        b.samples
    );
    let _ = writeln!(
        out,
        "{:>5} {:>9} {:>8} {:>8} {:>7} {:>9}",
        "Label", "Detection", "mean mm", "max mm", "columns", "uncovered"
    );
    for stat in &b.boundaries {
        let det = stat.detection.map_or_else(|| "nearest".to_string(), |d| d.to_string());
        let _ = writeln!(
            out,
            "{:>5} {:>9} {:>8} {:>8} {:>7} {:>9}",
            stat.label,
            det,
            opt(stat.mean_mm, 2),
            opt(stat.max_mm, 2),
            stat.samples,
            stat.uncovered
        );
    }
    out
}
