//! The messages of one processed scan: filaments, per-layer quality for the path planner, RViz
//! markers, the deviation map and the face points, all in the design frame and stamped with the
//! scan's stamp. The node publishes them and the replay records them (results.mcap), from this
//! one set of builders.

use crate::core::config::QualityConfig;
use crate::core::geometry::{polyline_at, Face};
use crate::core::pipeline::model::Verdict;
use crate::core::pipeline::quality::QualityReport as CoreQuality;
use crate::core::pipeline::{DeviationImage, FacePoints, Filament, InterlayerLine, ScanResult};
use crate::msgs::filament_qc::{Filament as FilamentMsg, FilamentArray, LayerQuality, QualityReport};
use crate::msgs::geometry_msgs::{Point, Pose, Quaternion, Vector3};
use crate::msgs::sensor_msgs::{Image, PointCloud2, PointField};
use crate::msgs::std_msgs::Header;
use crate::msgs::visualization_msgs::{ColorRGBA, Marker, MarkerArray};
use std::time::Duration;

/// What the messages need of a processed scan (a [`ScanResult`] or a test's stand-in).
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

/// A copy of what the messages need, for a shell that keeps the result (the replay draws it too).
impl From<&ScanResult> for ScanOutcome {
    fn from(r: &ScanResult) -> Self {
        Self {
            face: r.face.clone(),
            lines: r.lines.clone(),
            filaments: r.filaments.clone(),
            material_top: r.material_top,
            deviation: Some(r.map.image.clone()),
            timings: r.timings.clone(),
            warnings: r.warnings.clone(),
            points_kept: r.c2m.kept,
            quality: r.quality.clone(),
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

fn color(v: Verdict) -> ColorRGBA {
    let [r, g, b] = v.rgb();
    ColorRGBA { r: f32::from(r) / 255.0, g: f32::from(g) / 255.0, b: f32::from(b) / 255.0, a: 1.0 }
}

/// The verdict of filament `index` (1-based), from its planned layer's flags in the report.
fn filament_verdict(o: &ScanOutcome, fil: &Filament) -> Verdict {
    let layer = fil.planned_layer.checked_sub(1).and_then(|k| o.quality.layers.get(k as usize));
    layer.map_or(Verdict::Uncertain, |l| Verdict::of(l.flags))
}

/// DELETEALL, then one LINE_STRIP per interlayer line and one label per filament, each coloured
/// by the verdict of the filament below the line / of the labelled filament (see [`Verdict`]).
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
        // Line i is the upper edge of filament i + 1.
        let below = o.filaments.iter().find(|f| f.index as usize == i + 1);
        let mut m = base("interlayers", i as i32, Marker::LINE_STRIP);
        m.scale = Vector3 { x: 0.003, y: 0.0, z: 0.0 };
        m.color = color(below.map_or(Verdict::Uncertain, |f| filament_verdict(o, f)));
        m.points = line.polyline.iter().map(|&uv| point(&o.face, uv)).collect();
        out.push(m);
    }
    let normal = o.face.normal;
    for fil in &o.filaments {
        let m = &fil.measures;
        let mut label = base("labels", fil.index as i32, Marker::TEXT_VIEW_FACING);
        let p = o.face.to_design(o.face.width + 0.03, m.mean_height);
        label.pose.position = Point { x: p.x + normal[0] * 0.01, y: p.y + normal[1] * 0.01, z: p.z + normal[2] * 0.01 };
        label.scale = Vector3 { x: 0.0, y: 0.0, z: 0.02 };
        label.color = color(filament_verdict(o, fil));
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

/// An `rgb8` image (row 0 = top), e.g. the colour-mapped deviation map a person looks at.
pub fn rgb8_image(width: u32, height: u32, rgb: Vec<u8>, header: &Header) -> Image {
    Image {
        header: header.clone(),
        height,
        width,
        encoding: "rgb8".into(),
        is_bigendian: 0,
        step: width * 3,
        data: rgb,
    }
}

/// Bytes per face point: x, y, z, deviation (FLOAT32) and filament (UINT32).
const FACE_POINT_STEP: u32 = 20;

/// The face points as a cloud in the design frame: x, y, z, `deviation` (metres, positive
/// outside the design) and `filament` (1-based index of the filament the point lies in, 0 for
/// none). A point sits at its face coordinates lifted by its deviation along the outward
/// normal: C2M kept only points whose nearest design point is on the face, so that is where
/// the scan measured it.
pub fn face_cloud(points: &FacePoints, face: &Face, filaments: &[Filament], header: &Header) -> PointCloud2 {
    let mut data = Vec::with_capacity(points.len() * FACE_POINT_STEP as usize);
    let n = face.normal;
    // Scans come in scan-line order, so a point is mostly in its predecessor's filament: try
    // that one first (a third of the replay's time for this cloud went to the search before).
    let mut last: Option<&Filament> = None;
    for ((&u, &v), &d) in points.u.iter().zip(&points.v).zip(&points.d) {
        let p = face.to_design(f64::from(u), f64::from(v));
        let d64 = f64::from(d);
        for c in [p.x + n[0] * d64, p.y + n[1] * d64, p.z + n[2] * d64] {
            data.extend_from_slice(&(c as f32).to_le_bytes());
        }
        data.extend_from_slice(&d.to_le_bytes());
        let (u, v) = (f64::from(u), f64::from(v));
        let inside = |f: &&Filament| polyline_at(&f.lower, u) <= v && v < polyline_at(&f.upper, u);
        last = last.filter(inside).or_else(|| filaments.iter().find(inside));
        data.extend_from_slice(&last.map_or(0, |f| f.index).to_le_bytes());
    }
    let width = u32::try_from(points.len()).unwrap_or(u32::MAX);
    let fields = [("x", 0, PointField::FLOAT32), ("y", 4, PointField::FLOAT32), ("z", 8, PointField::FLOAT32)]
        .into_iter()
        .chain([("deviation", 12, PointField::FLOAT32), ("filament", 16, PointField::UINT32)])
        .map(|(name, offset, datatype)| PointField::new(name, offset, datatype, 1))
        .collect();
    PointCloud2 {
        header: header.clone(),
        height: 1,
        width,
        fields,
        is_bigendian: false,
        point_step: FACE_POINT_STEP,
        row_step: width.saturating_mul(FACE_POINT_STEP),
        data,
        is_dense: true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::pipeline::model::FilamentMeasures;

    fn filament(index: u32, lower: f64, upper: f64) -> Filament {
        let m = FilamentMeasures {
            mean_height: (lower + upper) / 2.0,
            mean_thickness: upper - lower,
            min_thickness: 0.0,
            max_thickness: 0.0,
            deviation_mean: 0.0,
            deviation_min: 0.0,
            deviation_max: 0.0,
            deviation_p95: 0.0,
            coverage: 1.0,
        };
        Filament {
            index,
            lower_sigma: Vec::new(),
            upper_sigma: Vec::new(),
            lower: vec![[0.0, lower], [1.0, lower + 0.01]],
            upper: vec![[0.0, upper], [1.0, upper + 0.01]],
            measures: m,
            confidence: 1.0,
            planned_layer: index,
            flags: vec![],
        }
    }

    #[test]
    fn face_cloud_places_points_off_the_face_and_names_their_filament() {
        // Face x along, z up, outward normal -y (as the node's synthetic face), origin at (1, 2, 0).
        let face = Face {
            origin: [1.0, 2.0, 0.0],
            u_axis: [1.0, 0.0, 0.0],
            v_axis: [0.0, 0.0, 1.0],
            normal: [0.0, -1.0, 0.0],
            width: 1.0,
            height: 0.2,
        };
        let points = FacePoints {
            u: vec![0.5, 0.5, 1.0, 0.2],
            v: vec![0.03, 0.07, 0.059, 0.5],
            d: vec![0.004, -0.002, 0.0, 0.0],
        };
        let fils = [filament(1, 0.0, 0.05), filament(2, 0.05, 0.1)];
        let hdr = Header::new(crate::msgs::builtin_interfaces::Time { sec: 3, nanosec: 0 }, "wall");
        let cloud = face_cloud(&points, &face, &fils, &hdr);
        assert_eq!((cloud.width, cloud.height, cloud.point_step, cloud.row_step), (4, 1, 20, 80));
        let names: Vec<&str> = cloud.fields.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["x", "y", "z", "deviation", "filament"]);
        let f32_at = |i: usize, off: usize| f32::from_le_bytes(cloud.data[i * 20 + off..][..4].try_into().expect("4"));
        let u32_at = |i: usize| u32::from_le_bytes(cloud.data[i * 20 + 16..][..4].try_into().expect("4"));
        // Point 0: 4 mm proud of the face, i.e. towards -y.
        assert_eq!([f32_at(0, 0), f32_at(0, 4), f32_at(0, 8), f32_at(0, 12)], [1.5, 1.996, 0.03, 0.004]);
        assert_eq!(f32_at(1, 4), 2.002);
        // Filament membership follows the sloped boundaries: at u = 1 filament 1 ends at 0.06.
        assert_eq!([u32_at(0), u32_at(1), u32_at(2), u32_at(3)], [1, 2, 1, 0]);
        assert!(cloud.is_dense && cloud.header == hdr);
    }
}
