//! The accuracy suite: each simulated case through a detector, scored against its ground truth
//! (the paper's detection count, IoU, pixel precision/recall/F1, boundary error).

use crate::core::config::{Config, Method};
use crate::core::design::DesignModel;
use crate::core::pipeline::{process_scan, ScanInput};
use crate::document::ScanFilaments;
use crate::eval::{self, EvalParams, PolygonSet};
use crate::sim::{self, WallSpec};
use serde::Serialize;

/// One case, one method: sums over its scans.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct CaseScore {
    pub case: String,
    pub method: String,
    pub scans: usize,
    pub failed_scans: usize,
    pub labelled: usize,
    pub detected: usize,
    pub spurious: usize,
    /// Over all labelled filaments, 0 for the missed ones.
    pub mean_iou: f64,
    pub min_iou: f64,
    /// Over matched filaments.
    pub mean_precision: f64,
    pub mean_recall: f64,
    pub mean_f1: f64,
    pub boundary_median_mm: f64,
    pub boundary_p95_mm: f64,
    /// Interlayers flagged discontinuous (bridged over a span), counted once per interlayer.
    pub discontinuous: usize,
}

fn method_name(m: Method) -> &'static str {
    match m {
        Method::Paper => "paper",
        Method::Profile => "profile",
    }
}

/// Simulates `spec` with `seed`, runs `method` on every scan and scores it.
pub fn score_case(spec: &WallSpec, seed: u64, method: Method, base: &Config) -> Result<CaseScore, String> {
    let case = sim::simulate(spec, seed).map_err(|e| e.to_string())?;
    let (vertices, triangles) = case.design_mesh();
    let design = DesignModel::from_triangles(vertices, triangles).map_err(|e| e.to_string())?;
    let config = Config { method, ..base.clone() };
    let mut score =
        CaseScore { case: spec.name.clone(), method: method_name(method).into(), min_iou: 1.0, ..Default::default() };
    let (mut ious, mut precisions, mut recalls, mut f1s, mut errors) = (vec![], vec![], vec![], vec![], vec![]);
    for scan in &case.scans {
        score.scans += 1;
        let points: Vec<[f32; 3]> =
            scan.points.iter().filter(|p| p[0].is_finite()).map(|p| [p[0], p[1], p[2]]).collect();
        let input = ScanInput { points: &points, scanner_to_design: case.reported_scanner_pose };
        let detections = match process_scan(input, &design, &case.plan, &config) {
            Ok(result) => {
                score.discontinuous += result.lines.iter().filter(|l| !l.bridged.is_empty()).count();
                ScanFilaments::from_result(scan.stamp_ns, "wall", &result)
            }
            Err(_) => {
                score.failed_scans += 1;
                ScanFilaments { filaments: Vec::new(), ..scan.labels.clone() }
            }
        };
        let e = eval::evaluate(&PolygonSet::from(&scan.labels), &PolygonSet::from(&detections), &EvalParams::default())
            .map_err(|e| e.to_string())?;
        score.labelled += e.summary.labelled;
        score.detected += e.summary.detected;
        score.spurious += e.summary.spurious;
        for label in &e.labels {
            let iou = e.pairs.iter().find(|p| p.label == *label && p.detected).map_or(0.0, |p| p.iou);
            ious.push(iou);
        }
        for p in e.pairs.iter().filter(|p| p.detected) {
            precisions.push(p.precision);
            recalls.push(p.recall);
            f1s.push(p.f1);
        }
        errors.extend(e.boundary.samples_mm.iter().copied());
    }
    let mean = |v: &[f64]| if v.is_empty() { 0.0 } else { v.iter().sum::<f64>() / v.len() as f64 };
    score.mean_iou = mean(&ious);
    score.min_iou = ious.iter().copied().fold(1.0, f64::min);
    score.mean_precision = mean(&precisions);
    score.mean_recall = mean(&recalls);
    score.mean_f1 = mean(&f1s);
    errors.sort_by(f64::total_cmp);
    score.boundary_median_mm = eval::metrics::quantile_sorted(&errors, 0.5).unwrap_or(f64::NAN);
    score.boundary_p95_mm = eval::metrics::quantile_sorted(&errors, 0.95).unwrap_or(f64::NAN);
    Ok(score)
}

/// A markdown table of scores, one row per case and method.
pub fn format_table(scores: &[CaseScore]) -> String {
    let mut out = String::from(
        "| case | method | detected | spurious | mean IoU | min IoU | precision | recall | F1 | boundary median mm | boundary p95 mm | flagged discontinuous |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for s in scores {
        out.push_str(&format!(
            "| {} | {} | {}/{} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.2} | {:.2} | {} |\n",
            s.case,
            s.method,
            s.detected,
            s.labelled,
            s.spurious,
            s.mean_iou,
            s.min_iou,
            s.mean_precision,
            s.mean_recall,
            s.mean_f1,
            s.boundary_median_mm,
            s.boundary_p95_mm,
            s.discontinuous
        ));
    }
    out
}
