//! The messages the node publishes for one processed scan: filaments, per-layer quality for the
//! path planner, RViz markers and the deviation map, all in the design frame and stamped with
//! the scan's stamp.

use crate::core::config::QualityConfig;
use crate::core::geometry::Face;
use crate::core::pipeline::model::LayerFlags;
use crate::core::pipeline::quality::QualityReport as CoreQuality;
use crate::core::pipeline::{DeviationImage, Filament, InterlayerLine, ScanResult};
use crate::msgs::filament_qc::{Filament as FilamentMsg, FilamentArray, LayerQuality, QualityReport};
use crate::msgs::geometry_msgs::{Point, Pose, Quaternion, Vector3};
use crate::msgs::sensor_msgs::Image;
use crate::msgs::std_msgs::Header;
use crate::msgs::visualization_msgs::{ColorRGBA, Marker, MarkerArray};
use std::time::Duration;

/// What the node needs of a processed scan (a [`ScanResult`] or a test's stand-in).
#[derive(Clone, Debug)]
pub struct ScanOutcome {
    pub face: Face,
    pub lines: Vec<InterlayerLine>,
    pub filaments: Vec<Filament>,
    pub material_top: f64,
    pub deviation: Option<DeviationImage>,
    pub timings: Vec<(&'static str, Duration)>,
    pub warnings: Vec<String>,
    pub points_kept: usize,
    /// The core's per-layer assessment, converted as it is (never recomputed here).
    pub quality: CoreQuality,
}

impl From<ScanResult> for ScanOutcome {
    fn from(r: ScanResult) -> Self {
        Self {
            face: r.face,
            lines: r.lines,
            filaments: r.filaments,
            material_top: r.material_top,
            deviation: Some(r.map.image),
            timings: r.timings,
            warnings: r.warnings,
            points_kept: r.c2m.kept,
            quality: r.quality,
        }
    }
}

fn point(face: &Face, uv: [f64; 2]) -> Point {
    let p = face.to_design(uv[0], uv[1]);
    Point { x: p.x, y: p.y, z: p.z }
}

fn vector(v: [f64; 3]) -> Vector3 {
    Vector3 { x: v[0], y: v[1], z: v[2] }
}

pub fn filament_array(o: &ScanOutcome, header: &Header) -> FilamentArray {
    let f = &o.face;
    FilamentArray {
        header: header.clone(),
        face_origin: Point { x: f.origin[0], y: f.origin[1], z: f.origin[2] },
        face_u_axis: vector(f.u_axis),
        face_v_axis: vector(f.v_axis),
        face_width: f.width,
        face_height: f.height,
        filaments: o
            .filaments
            .iter()
            .map(|fil| {
                let m = &fil.measures;
                FilamentMsg {
                    index: fil.index,
                    mean_height: m.mean_height,
                    mean_thickness: m.mean_thickness,
                    min_thickness: m.min_thickness,
                    max_thickness: m.max_thickness,
                    deviation_mean: m.deviation_mean,
                    deviation_min: m.deviation_min,
                    deviation_max: m.deviation_max,
                    coverage: m.coverage,
                    lower: fil.lower.iter().map(|&uv| point(f, uv)).collect(),
                    upper: fil.upper.iter().map(|&uv| point(f, uv)).collect(),
                }
            })
            .collect(),
    }
}

/// The planner's report: the core's per-layer assessment, field by field as our message.
pub fn quality_report(o: &ScanOutcome, tol: &QualityConfig, header: &Header) -> QualityReport {
    let q = &o.quality;
    let layers = q
        .layers
        .iter()
        .map(|l| LayerQuality {
            layer: l.layer,
            planned_top: l.planned_top,
            measured_top: l.measured_top,
            top_error: l.top_error,
            planned_thickness: l.planned_thickness,
            measured_thickness: l.measured_thickness,
            thickness_error: l.thickness_error,
            min_thickness: l.min_thickness,
            max_thickness: l.max_thickness,
            deviation_mean: l.deviation_mean,
            deviation_min: l.deviation_min,
            deviation_max: l.deviation_max,
            coverage: l.coverage,
            flags: l.flags.bits(),
        })
        .collect();
    QualityReport {
        header: header.clone(),
        planned_layers: q.planned_layers,
        measured_layers: q.measured_layers,
        material_top: q.material_top,
        thickness_tolerance: tol.thickness_tolerance,
        height_tolerance: tol.height_tolerance,
        deviation_tolerance: tol.deviation_tolerance,
        min_coverage: tol.min_coverage,
        flags: q.flags.bits(),
        layers,
        warnings: o.warnings.clone(),
    }
}

const LINE_COLOR: ColorRGBA = ColorRGBA { r: 1.0, g: 0.4, b: 0.0, a: 1.0 };
const TEXT_COLOR: ColorRGBA = ColorRGBA { r: 1.0, g: 1.0, b: 1.0, a: 1.0 };
const FLAGGED_COLOR: ColorRGBA = ColorRGBA { r: 1.0, g: 0.1, b: 0.1, a: 1.0 };

/// DELETEALL, then one LINE_STRIP per interlayer line and one label per filament (red where
/// its planned layer is flagged).
pub fn markers(o: &ScanOutcome, header: &Header) -> MarkerArray {
    let base = |ns: &str, id: i32, type_: i32| Marker {
        header: header.clone(),
        ns: ns.into(),
        id,
        type_,
        action: Marker::ADD,
        pose: Pose { position: Point::default(), orientation: Quaternion::default() },
        ..Default::default()
    };
    let mut out = vec![Marker { action: Marker::DELETEALL, ..base("", 0, 0) }];
    for (i, line) in o.lines.iter().enumerate() {
        let mut m = base("interlayers", i as i32, Marker::LINE_STRIP);
        m.scale = Vector3 { x: 0.003, y: 0.0, z: 0.0 };
        m.color = LINE_COLOR;
        m.points = line.polyline.iter().map(|&uv| point(&o.face, uv)).collect();
        out.push(m);
    }
    let normal = o.face.normal;
    for fil in &o.filaments {
        let m = &fil.measures;
        let layer = fil.planned_layer.checked_sub(1).and_then(|k| o.quality.layers.get(k as usize));
        let flagged = layer.is_some_and(|l| !l.flags.without(LayerFlags::NOT_FOUND).is_empty());
        let mut label = base("labels", fil.index as i32, Marker::TEXT_VIEW_FACING);
        let p = o.face.to_design(o.face.width + 0.03, m.mean_height);
        label.pose.position = Point { x: p.x + normal[0] * 0.01, y: p.y + normal[1] * 0.01, z: p.z + normal[2] * 0.01 };
        label.scale = Vector3 { x: 0.0, y: 0.0, z: 0.02 };
        label.color = if flagged { FLAGGED_COLOR } else { TEXT_COLOR };
        label.text = format!("#{} {:.1} mm, dev {:+.1} mm", fil.index, m.mean_thickness * 1e3, m.deviation_mean * 1e3);
        out.push(label);
    }
    MarkerArray { markers: out }
}

/// The deviation map as a 32FC1 image (metres, NaN unknown, row 0 = top of the face).
pub fn deviation_image(map: &DeviationImage, header: &Header) -> Image {
    let (w, h) = map.dimensions();
    let mut data = Vec::with_capacity(map.as_raw().len() * 4);
    for v in map.as_raw() {
        data.extend_from_slice(&v.to_le_bytes());
    }
    Image { header: header.clone(), height: h, width: w, encoding: "32FC1".into(), is_bigendian: 0, step: w * 4, data }
}

#[cfg(test)]
mod tests;
