//! The quality report a path planner consumes: each planned layer against what was measured
//! (top height, thickness, deviation, coverage), with flags where a tolerance is exceeded. The
//! flags are also attached to the filaments, so filaments.json and the live topics agree.

use crate::core::config::QualityConfig;
use crate::core::geometry::polyline_at;
use crate::core::pipeline::model::{FilamentFlag, LayerFlags};
use crate::core::pipeline::{FaceContext, Filament};
use crate::core::plan::PrintPlan;
use serde::Serialize;

/// One planned layer, planned against measured. Metres; NaN where not measured.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LayerQuality {
    /// 1-based, bottom first.
    pub layer: u32,
    pub planned_top: f64,
    pub measured_top: f64,
    pub top_error: f64,
    pub planned_thickness: f64,
    pub measured_thickness: f64,
    pub thickness_error: f64,
    pub min_thickness: f64,
    pub max_thickness: f64,
    pub deviation_mean: f64,
    pub deviation_min: f64,
    pub deviation_max: f64,
    pub coverage: f64,
    pub flags: LayerFlags,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct QualityReport {
    pub planned_layers: u32,
    pub measured_layers: u32,
    pub material_top: f64,
    /// The path's z minus the layer tops (metres) the planned tops were computed with.
    pub path_z_offset: f64,
    /// Union of all layers' flags.
    pub flags: LayerFlags,
    pub layers: Vec<LayerQuality>,
}

impl QualityReport {
    /// Planned layers below the material top that no filament was found for.
    pub fn missing_layers(&self) -> Vec<u32> {
        self.layers.iter().filter(|l| l.flags.contains(LayerFlags::NOT_FOUND)).map(|l| l.layer).collect()
    }
}

/// Mean of a polyline's v across the width.
pub fn mean_v(polyline: &[[f64; 2]], width: f64) -> f64 {
    const SAMPLES: usize = 64;
    let sum: f64 = (0..SAMPLES).map(|i| polyline_at(polyline, (i as f64 + 0.5) / SAMPLES as f64 * width)).sum();
    sum / SAMPLES as f64
}

fn unmeasured(plan: &PrintPlan, k: usize) -> LayerQuality {
    let nan = f64::NAN;
    LayerQuality {
        layer: k as u32 + 1,
        planned_top: plan.layer_tops[k],
        planned_thickness: plan.layer_height(k),
        measured_top: nan,
        top_error: nan,
        measured_thickness: nan,
        thickness_error: nan,
        min_thickness: nan,
        max_thickness: nan,
        deviation_mean: nan,
        deviation_min: nan,
        deviation_max: nan,
        coverage: 0.0,
        flags: LayerFlags::NOT_FOUND,
    }
}

/// Flags of one measured layer against the tolerances.
fn layer_flags(q: &LayerQuality, filament: &Filament, tol: &QualityConfig, typical_coverage: f64) -> LayerFlags {
    let mut f = LayerFlags::NONE;
    let checks = [
        (q.thickness_error.abs() > tol.thickness_tolerance, LayerFlags::THICKNESS),
        (q.top_error.abs() > tol.height_tolerance, LayerFlags::HEIGHT),
        (q.deviation_mean.abs() > tol.deviation_tolerance, LayerFlags::DEVIATION),
        (q.coverage < tol.min_coverage * typical_coverage, LayerFlags::LOW_COVERAGE),
        (filament.measures.deviation_p95 > tol.bulge_tolerance, LayerFlags::BULGING),
        (filament.flags.iter().any(|fl| matches!(fl, FilamentFlag::Discontinuous { .. })), LayerFlags::DISCONTINUOUS),
    ];
    for (exceeded, bit) in checks {
        if exceeded {
            f |= bit;
        }
    }
    f
}

/// `typical_coverage` is the measured fraction of the whole map: a layer is flagged for low
/// coverage when it is measured less than `min_coverage` times as densely (so a scan sparser
/// than the pixel grid is not flagged everywhere).
pub fn assess(
    filaments: &[Filament],
    face: &FaceContext<'_>,
    typical_coverage: f64,
    tol: &QualityConfig,
) -> QualityReport {
    let plan = face.plan;
    let mut layers: Vec<LayerQuality> = (0..plan.layer_count()).map(|k| unmeasured(plan, k)).collect();
    let mut measured = 0;
    for fil in filaments {
        let Some(q) = fil.planned_layer.checked_sub(1).and_then(|k| layers.get_mut(k as usize)) else { continue };
        measured += 1;
        let m = &fil.measures;
        q.measured_top = mean_v(&fil.upper, face.width);
        q.top_error = q.measured_top - q.planned_top;
        q.measured_thickness = m.mean_thickness;
        q.thickness_error = m.mean_thickness - q.planned_thickness;
        q.min_thickness = m.min_thickness;
        q.max_thickness = m.max_thickness;
        q.deviation_mean = m.deviation_mean;
        q.deviation_min = m.deviation_min;
        q.deviation_max = m.deviation_max;
        q.coverage = m.coverage;
        q.flags = layer_flags(q, fil, tol, typical_coverage);
    }
    // Layers above the top filament's are not printed yet: not a defect, so no flag.
    let top_layer = filaments.last().map(|f| f.planned_layer as usize - 1);
    for (k, q) in layers.iter_mut().enumerate() {
        if q.flags == LayerFlags::NOT_FOUND && top_layer.is_none_or(|top| k > top) {
            q.flags = LayerFlags::NONE;
        }
    }
    QualityReport {
        planned_layers: plan.layer_count() as u32,
        measured_layers: measured,
        material_top: face.material_top,
        path_z_offset: 0.0,
        flags: layers.iter().fold(LayerFlags::NONE, |acc, l| acc | l.flags),
        layers,
    }
}

/// Adds to each filament the flags of its planned layer (filaments.json and the messages then
/// agree with the quality report).
pub fn attach_flags(filaments: &mut [Filament], report: &QualityReport) {
    for filament in filaments {
        let layer = filament.planned_layer.checked_sub(1).and_then(|k| report.layers.get(k as usize));
        if let Some(layer) = layer {
            let extra = filament_flags(layer, filament);
            filament.flags.extend(extra);
        }
    }
}

/// The filament-level view of the layer flags, for filaments.json.
pub fn filament_flags(layer: &LayerQuality, filament: &Filament) -> Vec<FilamentFlag> {
    let mut out = Vec::new();
    if layer.flags.contains(LayerFlags::THICKNESS) {
        out.push(FilamentFlag::OffPlanThickness {
            planned: layer.planned_thickness,
            measured: layer.measured_thickness,
        });
    }
    if layer.flags.contains(LayerFlags::HEIGHT) {
        out.push(FilamentFlag::OffPlanHeight { planned_top: layer.planned_top, measured_top: layer.measured_top });
    }
    if layer.flags.contains(LayerFlags::DEVIATION) {
        out.push(FilamentFlag::Deviation { mean: layer.deviation_mean });
    }
    if layer.flags.contains(LayerFlags::BULGING) {
        out.push(FilamentFlag::Bulging { p95: filament.measures.deviation_p95 });
    }
    if layer.flags.contains(LayerFlags::LOW_COVERAGE) {
        out.push(FilamentFlag::LowCoverage { coverage: layer.coverage });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::pipeline::model::{Edge, FilamentMeasures};

    const W: f64 = 0.43;

    fn flat(v: f64) -> Vec<[f64; 2]> {
        vec![[0.0, v], [W, v]]
    }

    fn filament(index: u32, planned_layer: u32, lo: f64, hi: f64, p95: f64) -> Filament {
        Filament {
            index,
            lower: flat(lo),
            upper: flat(hi),
            lower_sigma: Vec::new(),
            upper_sigma: Vec::new(),
            measures: FilamentMeasures {
                mean_height: 0.5 * (lo + hi),
                mean_thickness: hi - lo,
                min_thickness: hi - lo,
                max_thickness: hi - lo,
                deviation_mean: 0.004,
                deviation_min: 0.0,
                deviation_max: p95,
                deviation_p95: p95,
                coverage: 0.4,
            },
            confidence: 1.0,
            planned_layer,
            flags: Vec::new(),
        }
    }

    #[test]
    fn flags_follow_the_tolerances() {
        let plan = PrintPlan { layer_tops: vec![0.06, 0.12, 0.18, 0.24, 0.30] };
        // Interlayer 2 was missed: filament 2 spans planned layers 2 and 3 and was matched to 3.
        let mut fils =
            vec![filament(1, 1, 0.0, 0.06, 0.008), filament(2, 3, 0.06, 0.18, 0.02), filament(3, 4, 0.18, 0.24, 0.008)];
        fils[2].flags.push(FilamentFlag::Discontinuous { edge: Edge::Lower, spans: vec![[0.1, 0.2]] });
        let face = FaceContext { plan: &plan, material_top: 0.24, width: W };
        let q = assess(&fils, &face, 0.4, &QualityConfig::default());
        let got: Vec<LayerFlags> = q.layers.iter().map(|l| l.flags).collect();
        // Layer 2 is missing, layer 3 is too thick (it holds two) and bulges, layer 4 is
        // discontinuous, layer 5 is above the material top: not printed yet, no flag.
        use LayerFlags as F;
        assert_eq!(got, vec![F::NONE, F::NOT_FOUND, F::THICKNESS | F::BULGING, F::DISCONTINUOUS, F::NONE]);
        assert_eq!(q.missing_layers(), vec![2]);
        assert_eq!(q.measured_layers, 3);
        assert!((q.layers[2].thickness_error - 0.06).abs() < 1e-12);
        assert_eq!(
            q.flags,
            LayerFlags::NOT_FOUND | LayerFlags::THICKNESS | LayerFlags::BULGING | LayerFlags::DISCONTINUOUS
        );
        let f = filament_flags(&q.layers[2], &fils[1]);
        assert!(matches!(f[0], FilamentFlag::OffPlanThickness { .. }) && matches!(f[1], FilamentFlag::Bulging { .. }));
    }

    #[test]
    fn coverage_is_judged_against_the_whole_map() {
        let plan = PrintPlan { layer_tops: vec![0.06] };
        let fils = vec![filament(1, 1, 0.0, 0.06, 0.0)];
        let tol = QualityConfig::default();
        let face = FaceContext { plan: &plan, material_top: 0.06, width: W };
        // 40 % measured where the map is 45 % measured: fine; where the map is 100 %: flagged.
        assert_eq!(assess(&fils, &face, 0.45, &tol).layers[0].flags, LayerFlags::NONE);
        assert_eq!(assess(&fils, &face, 1.0, &tol).layers[0].flags, LayerFlags::LOW_COVERAGE);
    }
}
