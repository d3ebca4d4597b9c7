//! Test-only stand-in for the pipeline, for unit tests of the node without a design model: the
//! face is the plane z-up, x-along of the scanner frame, interlayers lie exactly at the planned
//! heights, and each filament's deviation is the mean height of the scan points in it.

use crate::core::config::QualityConfig;
use crate::core::geometry::{Face, Pose};
use crate::core::pipeline::model::FilamentMeasures;
use crate::core::pipeline::{quality, FaceContext, FacePoints, Filament, InterlayerLine};
use crate::core::plan::PrintPlan;
use crate::msgs::outputs::ScanOutcome;
use image::{ImageBuffer, Luma};

/// Width of the synthetic face.
pub const WIDTH: f64 = 1.0;

/// Points are mapped by `pose` into the design frame, where the face is x along, z up and the
/// outward side -y; a point's deviation is its -y.
pub fn outcome(points: &[[f32; 3]], pose: &Pose, plan: &PrintPlan) -> ScanOutcome {
    let top = plan.layer_tops.last().copied().unwrap_or(0.0);
    let face = Face::planar([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0], WIDTH, top);
    let n = plan.layer_count();
    let (mut sum, mut count) = (vec![0.0f64; n], vec![0usize; n]);
    let mut face_points = FacePoints::default();
    for p in points {
        let q = pose * nalgebra::Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]));
        face_points.u.push(q.x as f32);
        face_points.v.push(q.z as f32);
        face_points.d.push(-q.y as f32);
        let k = plan.layer_tops.partition_point(|&t| t < q.z);
        if k < n {
            sum[k] += -q.y;
            count[k] += 1;
        }
    }
    let flat = |v: f64| vec![[0.0, v], [WIDTH, v]];
    let lines: Vec<InterlayerLine> = (0..n.saturating_sub(1))
        .map(|k| InterlayerLine {
            boundary: k as u32 + 1,
            polyline: flat(plan.layer_tops[k]),
            sigma: vec![0.0; 2],
            slope: 0.0,
            intercept: plan.layer_tops[k],
            inliers: 100,
            planned: k,
            confidence: 1.0,
            bridged: Vec::new(),
        })
        .collect();
    let filaments: Vec<Filament> = (0..n)
        .map(|k| {
            let lo = if k == 0 { 0.0 } else { plan.layer_tops[k - 1] };
            let hi = plan.layer_tops[k];
            let dev = if count[k] > 0 { sum[k] / count[k] as f64 } else { 0.0 };
            Filament {
                index: k as u32 + 1,
                lower: flat(lo),
                upper: flat(hi),
                lower_sigma: Vec::new(),
                upper_sigma: Vec::new(),
                measures: FilamentMeasures {
                    mean_height: 0.5 * (lo + hi),
                    mean_thickness: hi - lo,
                    min_thickness: hi - lo,
                    max_thickness: hi - lo,
                    deviation_mean: dev,
                    deviation_min: dev,
                    deviation_max: dev,
                    deviation_p95: dev,
                    coverage: if count[k] > 0 { 1.0 } else { 0.0 },
                },
                confidence: 1.0,
                planned_layer: k as u32 + 1,
                flags: Vec::new(),
            }
        })
        .collect();
    let context = FaceContext { plan, material_top: top, width: WIDTH };
    let quality = quality::assess(&filaments, &context, 1.0, &QualityConfig::default());
    let deviation = ImageBuffer::from_fn(4, 3, |x, y| Luma([(x + 10 * y) as f32 * 0.001]));
    ScanOutcome {
        face,
        lines,
        filaments,
        material_top: top,
        deviation: Some(deviation),
        timings: vec![("synthetic", std::time::Duration::from_micros(10))],
        warnings: Vec::new(),
        points_kept: points.len(),
        points: Some(face_points),
        quality,
    }
}
