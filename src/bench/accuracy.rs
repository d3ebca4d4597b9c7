//! The accuracy suite: each simulated case through a detector, scored against its ground truth
//! (the paper's detection count, IoU, pixel precision/recall/F1, boundary error).

use crate::config::{Config, Method};
use crate::design::DesignModel;
use crate::eval::{self, Calibration, EvalParams, PolygonSet};
use crate::pipeline::{process_scan, ScanInput};
use crate::plan::PrintPlan;
use crate::report::ScanFilaments;
use crate::sim::{self, SimCase, SimScan, WallSpec};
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

pub fn method_name(m: Method) -> &'static str {
    match m {
        Method::Paper => "paper",
        Method::Profile => "profile",
    }
}

/// What one detector made of one simulated scan, scored against its labels.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ScanScore {
    /// The pipeline returned an error (nothing detected).
    pub failed: bool,
    pub labelled: usize,
    pub detected: usize,
    pub spurious: usize,
    /// Per labelled filament, 0 for the missed ones.
    pub ious: Vec<f64>,
    /// Per matched filament.
    pub precisions: Vec<f64>,
    pub recalls: Vec<f64>,
    pub f1s: Vec<f64>,
    /// Per boundary column, mm.
    pub boundary_mm: Vec<f64>,
    pub calibration: Calibration,
    /// Of every detected filament.
    pub confidences: Vec<f64>,
    /// Interlayers flagged discontinuous.
    pub discontinuous: usize,
    /// The detector's estimate of the path's z above the layer top, when it gives one.
    pub path_z_offset: Option<f64>,
    pub warnings: Vec<String>,
}

/// A simulated case ready for detection: its design model and the plan as the detector gets
/// it (from the recorded path, whatever the path's z reference).
pub struct Prepared {
    pub design: DesignModel,
    pub plan: PrintPlan,
}

pub fn prepare(case: &SimCase, config: &Config) -> Result<Prepared, String> {
    let (vertices, triangles) = case.design_mesh();
    let design = DesignModel::from_triangles(vertices, triangles).map_err(|e| e.to_string())?;
    let plan = case.path_plan(config.plan.layer_z_tolerance).map_err(|e| e.to_string())?;
    Ok(Prepared { design, plan })
}

/// Runs `config`'s method on one scan of `case` and scores it.
pub fn score_scan(case: &SimCase, scan: &SimScan, prepared: &Prepared, config: &Config) -> Result<ScanScore, String> {
    let mut score = ScanScore::default();
    let points: Vec<[f32; 3]> = scan.points.iter().filter(|p| p[0].is_finite()).map(|p| [p[0], p[1], p[2]]).collect();
    let input = ScanInput { points: &points, scanner_to_design: case.reported_scanner_pose };
    let detections = match process_scan(input, &prepared.design, &prepared.plan, config) {
        Ok(result) => {
            score.discontinuous = result.lines.iter().filter(|l| !l.bridged.is_empty()).count();
            score.warnings = result.warnings.clone();
            ScanFilaments::from_result(scan.stamp_ns, "wall", &result)
        }
        Err(e) => {
            score.failed = true;
            score.warnings = vec![e.to_string()];
            ScanFilaments { filaments: Vec::new(), ..scan.labels.clone() }
        }
    };
    score.confidences = detections.filaments.iter().filter_map(|f| f.confidence).collect();
    score.path_z_offset = detections.path_z_offset;
    let e = eval::evaluate(&PolygonSet::from(&scan.labels), &PolygonSet::from(&detections), &EvalParams::default())
        .map_err(|e| e.to_string())?;
    score.labelled = e.summary.labelled;
    score.detected = e.summary.detected;
    score.spurious = e.summary.spurious;
    for label in &e.labels {
        let iou = e.pairs.iter().find(|p| p.label == *label && p.detected).map_or(0.0, |p| p.iou);
        score.ious.push(iou);
    }
    for p in e.pairs.iter().filter(|p| p.detected) {
        score.precisions.push(p.precision);
        score.recalls.push(p.recall);
        score.f1s.push(p.f1);
    }
    score.boundary_mm = e.boundary.samples_mm.clone();
    score.calibration = eval::calibration(&scan.labels, &detections, &e);
    Ok(score)
}

pub fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        0.0
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

/// Simulates `spec` with `seed`, runs `method` on every scan and scores it.
pub fn score_case(spec: &WallSpec, seed: u64, method: Method, base: &Config) -> Result<CaseScore, String> {
    let case = sim::simulate(spec, seed).map_err(|e| e.to_string())?;
    let config = Config { method, ..base.clone() };
    let prepared = prepare(&case, &config)?;
    let mut score =
        CaseScore { case: spec.name.clone(), method: method_name(method).into(), min_iou: 1.0, ..Default::default() };
    let (mut ious, mut precisions, mut recalls, mut f1s, mut errors) = (vec![], vec![], vec![], vec![], vec![]);
    for scan in &case.scans {
        let s = score_scan(&case, scan, &prepared, &config)?;
        score.scans += 1;
        score.failed_scans += usize::from(s.failed);
        score.labelled += s.labelled;
        score.detected += s.detected;
        score.spurious += s.spurious;
        score.discontinuous += s.discontinuous;
        ious.extend(s.ious);
        precisions.extend(s.precisions);
        recalls.extend(s.recalls);
        f1s.extend(s.f1s);
        errors.extend(s.boundary_mm);
    }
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
