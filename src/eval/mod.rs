//! Evaluation of detected filaments against labels: the paper's Table 1 (IoU per label), its
//! Figure 6 (pixel precision, recall, F1 per matched filament), and interlayer boundary error.
//!
//! Labels and detections are both polygons on the face; they are rasterized onto one grid,
//! compared cell by cell, and matched one-to-one by maximum total IoU. Pure code over values:
//! reading and writing files is the caller's business.

pub mod boundary;
pub mod calibration;
pub mod cvat;
pub mod matching;
pub mod metrics;
pub mod polygon;
pub mod raster;
pub mod table;

pub use boundary::{BoundaryReport, BoundaryStat};
pub use calibration::{calibration, Calibration, CalibrationSample};
pub use cvat::{from_cvat_xml, to_cvat_xml, LabelledImage};
pub use metrics::{PairMetrics, Summary};
pub use polygon::{FilamentPolygon, PolygonSet};
pub use raster::Grid;
pub use table::format_report;

use crate::error::EvalError;
use crate::report::ScanFilaments;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EvalParams {
    /// Side of one evaluation cell in metres (1 mm: the deviation map's pixel).
    pub cell_size: f64,
    /// A label counts as detected when its matched detection reaches this IoU.
    pub match_iou: f64,
    /// Overlaps below this IoU are left out of the Table 1 rows (slivers where neighbouring
    /// filaments touch); the full matrix is in [`Evaluation::iou`].
    pub table_min_iou: f64,
}

impl Default for EvalParams {
    fn default() -> Self {
        Self { cell_size: 0.001, match_iou: 0.5, table_min_iou: 0.05 }
    }
}

impl EvalParams {
    pub fn validate(&self) -> Result<(), EvalError> {
        let unit = |name, value: f64, lowest_ok: bool| {
            let ok = value <= 1.0 && (value > 0.0 || (lowest_ok && value == 0.0));
            if ok {
                Ok(())
            } else {
                Err(EvalError::BadParameter { name, value, reason: "must be an IoU in (0, 1]" })
            }
        };
        unit("match_iou", self.match_iou, false)?;
        unit("table_min_iou", self.table_min_iou, true)?;
        if !(self.cell_size.is_finite() && self.cell_size > 0.0) {
            return Err(EvalError::BadParameter {
                name: "cell_size",
                value: self.cell_size,
                reason: "must be positive",
            });
        }
        Ok(())
    }
}

/// One detection overlapping a label, as in a Table 1 row.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Overlap {
    pub detection: u32,
    pub iou: f64,
}

/// A Table 1 row: the detections a label overlaps, in detection order.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LabelRow {
    pub label: u32,
    pub overlaps: Vec<Overlap>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Evaluation {
    pub params: EvalParams,
    pub grid: Grid,
    /// Filament indices of the labels (rows of `iou`) and detections (columns), ascending.
    pub labels: Vec<u32>,
    pub detections: Vec<u32>,
    pub iou: Vec<Vec<f64>>,
    pub table: Vec<LabelRow>,
    /// The one-to-one assignment, pairs without any overlap left out; `detected` marks the
    /// pairs at or above the match threshold.
    pub pairs: Vec<PairMetrics>,
    /// Labels without a match at the threshold.
    pub missed: Vec<u32>,
    /// Detections without a match at the threshold.
    pub spurious: Vec<u32>,
    pub summary: Summary,
    pub boundary: BoundaryReport,
}

/// Evaluates the detections of one scan against its labels (both `filaments.json` scans).
pub fn evaluate_scans(
    labels: &ScanFilaments,
    detections: &ScanFilaments,
    params: &EvalParams,
) -> Result<Evaluation, EvalError> {
    evaluate(&PolygonSet::from(labels), &PolygonSet::from(detections), params)
}

/// Evaluates detected polygons against labelled ones on a grid over the face (the labels' face
/// size, else the detections', else the bounding box of all polygons).
pub fn evaluate(labels: &PolygonSet, detections: &PolygonSet, params: &EvalParams) -> Result<Evaluation, EvalError> {
    params.validate()?;
    let sorted = |set: &PolygonSet| -> Result<Vec<FilamentPolygon>, EvalError> {
        let mut polygons = set.polygons.clone();
        polygons.iter().try_for_each(FilamentPolygon::validate)?;
        polygons.sort_by_key(|p| p.index);
        Ok(polygons)
    };
    let (labs, dets) = (sorted(labels)?, sorted(detections)?);
    let grid = Grid::over(labels.size.or(detections.size), labs.iter().chain(&dets), params.cell_size)?;

    let lab_masks: Vec<_> = labs.iter().map(|p| raster::rasterize(p, &grid)).collect();
    let det_masks: Vec<_> = dets.iter().map(|p| raster::rasterize(p, &grid)).collect();
    let lab_area: Vec<u64> = lab_masks.iter().map(raster::RunMask::area).collect();
    let det_area: Vec<u64> = det_masks.iter().map(raster::RunMask::area).collect();
    let inter: Vec<Vec<u64>> =
        lab_masks.iter().map(|l| det_masks.iter().map(|d| l.intersection(d)).collect()).collect();
    let iou: Vec<Vec<f64>> = inter
        .iter()
        .enumerate()
        .map(|(k, row)| {
            let union = |d: usize, i: u64| lab_area[k] + det_area[d] - i;
            row.iter().enumerate().map(|(d, &i)| if i == 0 { 0.0 } else { i as f64 / union(d, i) as f64 }).collect()
        })
        .collect();

    let table = labs
        .iter()
        .zip(&iou)
        .map(|(l, row)| LabelRow {
            label: l.index,
            overlaps: (dets.iter().zip(row))
                .filter(|(_, &v)| v > 0.0 && v >= params.table_min_iou)
                .map(|(d, &v)| Overlap { detection: d.index, iou: v })
                .collect(),
        })
        .collect();

    let assignment = matching::max_weight_assignment(&iou);
    let mut pairs = Vec::new();
    let mut matched = vec![None; labs.len()];
    let mut det_matched = vec![false; dets.len()];
    for (k, d) in assignment.iter().enumerate() {
        let Some(d) = *d else { continue };
        if inter[k][d] == 0 {
            continue;
        }
        let pair =
            PairMetrics::new(labs[k].index, dets[d].index, inter[k][d], lab_area[k], det_area[d], params.match_iou);
        if pair.detected {
            matched[k] = Some(d);
            det_matched[d] = true;
        }
        pairs.push(pair);
    }
    let missed = labs.iter().zip(&matched).filter(|(_, m)| m.is_none()).map(|(l, _)| l.index).collect();
    let spurious = dets.iter().zip(&det_matched).filter(|(_, m)| !**m).map(|(d, _)| d.index).collect();
    let summary = Summary::new(&pairs, labs.len(), dets.len());

    let lab_tops: Vec<_> = labs.iter().map(|p| raster::column_tops(p, &grid)).collect();
    let det_tops: Vec<_> = dets.iter().map(|p| raster::column_tops(p, &grid)).collect();
    let boundary = boundary::boundary_errors(&edges(&labs, &lab_tops), &edges(&dets, &det_tops), &matched);

    Ok(Evaluation {
        params: params.clone(),
        grid,
        labels: labs.iter().map(|p| p.index).collect(),
        detections: dets.iter().map(|p| p.index).collect(),
        iou,
        table,
        pairs,
        missed,
        spurious,
        summary,
        boundary,
    })
}

fn edges<'a>(polygons: &[FilamentPolygon], tops: &'a [Vec<Option<f64>>]) -> Vec<boundary::Edge<'a>> {
    polygons.iter().zip(tops).map(|(p, t)| boundary::Edge { index: p.index, tops: t }).collect()
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests;
