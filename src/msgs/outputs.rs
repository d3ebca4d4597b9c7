//! The messages of one processed scan: filaments, per-layer quality for the path planner, RViz
//! markers, the deviation map and the face points, all in the design frame and stamped with the
//! scan's stamp. The node publishes them and the replay records them (results.mcap), from this
//! one set of builders.

use crate::core::config::QualityConfig;
use crate::core::geometry::{Face, PolylineCursor};
use crate::core::pipeline::model::{Edge, FilamentFlag, LayerFlags, Verdict};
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
    /// The deviation map, for `~/deviation_map`: moved out of an owned result; None from a
    /// borrowed one, whose owner publishes it from the result.
    pub deviation: Option<DeviationImage>,
    pub timings: Vec<(&'static str, Duration)>,
    pub warnings: Vec<String>,
    pub points_kept: usize,
    /// The face points, for `~/face_points`: moved out of an owned result, never copied (a
    /// borrowed result leaves them to its owner, which the replay draws and records from).
    pub points: Option<FacePoints>,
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
            points: Some(r.points),
            quality: r.quality,
        }
    }
}

/// A copy of what the messages need, for a shell that keeps the result (the replay draws it
/// too): all but the face points and the deviation map, which it publishes from the result.
impl From<&ScanResult> for ScanOutcome {
    fn from(r: &ScanResult) -> Self {
        Self {
            face: r.face.clone(),
            lines: r.lines.clone(),
            filaments: r.filaments.clone(),
            material_top: r.material_top,
            // The map is its owner's to publish from where it is (a copy of millions of pixels
            // for one message would be the outputs' peak memory).
            deviation: None,
            timings: r.timings.clone(),
            warnings: r.warnings.clone(),
            points_kept: r.c2m.kept,
            points: None,
            quality: r.quality.clone(),
        }
    }
}

fn point(face: &Face, uv: [f64; 2]) -> Point {
    let p = face.to_design(uv[0], uv[1]);
    Point { x: p.x, y: p.y, z: p.z }
}

fn point_of([x, y, z]: [f64; 3]) -> Point {
    Point { x, y, z }
}

fn vector(v: [f64; 3]) -> Vector3 {
    Vector3 { x: v[0], y: v[1], z: v[2] }
}

pub fn filament_array(o: &ScanOutcome, header: &Header) -> FilamentArray {
    let f = &o.face;
    let frame = f.frame_at_start();
    FilamentArray {
        header: header.clone(),
        face_origin: point_of(frame.origin),
        face_u_axis: vector(frame.u_axis),
        face_v_axis: vector(frame.v_axis),
        face_width: f.width,
        face_height: f.height,
        path_z_offset: o.quality.path_z_offset,
        filaments: o.filaments.iter().map(|fil| filament_msg(o, fil)).collect(),
    }
}

fn filament_msg(o: &ScanOutcome, fil: &Filament) -> FilamentMsg {
    let f = &o.face;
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
        confidence: fil.confidence,
        planned_layer: fil.planned_layer,
        flags: filament_flags(o, fil).bits(),
        lower: fil.lower.iter().map(|&uv| point(f, uv)).collect(),
        upper: fil.upper.iter().map(|&uv| point(f, uv)).collect(),
        lower_sigma: fil.lower_sigma.clone(),
        upper_sigma: fil.upper_sigma.clone(),
        lower_bridged: bridged(fil, Edge::Lower),
        upper_bridged: bridged(fil, Edge::Upper),
    }
}

/// The planned layer's flags in the report; for a filament outside the plan, those its own
/// flags name.
fn filament_flags(o: &ScanOutcome, fil: &Filament) -> LayerFlags {
    let layer = fil.planned_layer.checked_sub(1).and_then(|k| o.quality.layers.get(k as usize));
    if let Some(layer) = layer {
        return layer.flags;
    }
    fil.flags.iter().fold(LayerFlags::NONE, |acc, flag| {
        acc | match flag {
            FilamentFlag::Discontinuous { .. } => LayerFlags::DISCONTINUOUS,
            FilamentFlag::OffPlanThickness { .. } => LayerFlags::THICKNESS,
            FilamentFlag::OffPlanHeight { .. } => LayerFlags::HEIGHT,
            FilamentFlag::Deviation { .. } => LayerFlags::DEVIATION,
            FilamentFlag::Bulging { .. } => LayerFlags::BULGING,
            FilamentFlag::LowCoverage { .. } => LayerFlags::LOW_COVERAGE,
        }
    })
}

/// The spans where `edge` was bridged, flat `[u0, u1, u0, u1, ...]`.
fn bridged(fil: &Filament, edge: Edge) -> Vec<f64> {
    fil.flags
        .iter()
        .filter_map(|flag| match flag {
            FilamentFlag::Discontinuous { edge: e, spans } if *e == edge => Some(spans),
            _ => None,
        })
        .flatten()
        .flat_map(|span| *span)
        .collect()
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
        path_z_offset: q.path_z_offset,
        thickness_tolerance: tol.thickness_tolerance,
        height_tolerance: tol.height_tolerance,
        deviation_tolerance: tol.deviation_tolerance,
        min_coverage: tol.min_coverage,
        flags: q.flags.bits(),
        layers,
        missing_layers: q.missing_layers(),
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
    for fil in &o.filaments {
        let m = &fil.measures;
        let mut label = base("labels", fil.index as i32, Marker::TEXT_VIEW_FACING);
        let p = o.face.point(o.face.width + 0.03, m.mean_height, 0.01);
        label.pose.position = Point { x: p.x, y: p.y, z: p.z };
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
/// Points encoded together: runs are encoded in parallel, each from its own start, so the
/// cloud is the same on any number of threads.
const FACE_CLOUD_RUN: usize = 1 << 16;

/// One run of face points as x, y, z (design frame), deviation and filament index.
fn face_points_run(us: &[f32], vs: &[f32], ds: &[f32], face: &Face, filaments: &[Filament], out: &mut [u8]) {
    // Scans come in scan-line order, so a point is mostly in its predecessor's filament: try
    // that one first (a third of the replay's time for this cloud went to the search before),
    // and each boundary remembers its last segment.
    let mut last: Option<usize> = None;
    let mut cursors = vec![(PolylineCursor::default(), PolylineCursor::default()); filaments.len()];
    let step = FACE_POINT_STEP as usize;
    for (((&u, &v), &d), bytes) in us.iter().zip(vs).zip(ds).zip(out.chunks_exact_mut(step)) {
        let p = face.point(f64::from(u), f64::from(v), f64::from(d));
        let xyz = [p.x, p.y, p.z];
        let (u, v) = (f64::from(u), f64::from(v));
        let mut inside = |i: &usize| {
            let (f, (lower, upper)) = (&filaments[*i], &mut cursors[*i]);
            lower.at(&f.lower, u) <= v && v < upper.at(&f.upper, u)
        };
        last = last.filter(&mut inside).or_else(|| (0..filaments.len()).find(|i| inside(i)));
        let index = last.map_or(0, |i| filaments[i].index);
        let fields = [(xyz[0] as f32).to_le_bytes(), (xyz[1] as f32).to_le_bytes(), (xyz[2] as f32).to_le_bytes()];
        for (dst, src) in
            bytes.chunks_exact_mut(4).zip(fields.into_iter().chain([d.to_le_bytes(), index.to_le_bytes()]))
        {
            dst.copy_from_slice(&src);
        }
    }
}

/// The face points as a cloud in the design frame: x, y, z, `deviation` (metres, positive
/// outside the design) and `filament` (1-based index of the filament the point lies in, 0 for
/// none). A point sits at its face coordinates lifted by its deviation along the outward
/// normal: C2M kept only points whose nearest design point is on the face, so that is where
/// the scan measured it.
pub fn face_cloud(points: &FacePoints, face: &Face, filaments: &[Filament], header: &Header) -> PointCloud2 {
    let mut data = vec![0u8; points.len() * FACE_POINT_STEP as usize];
    fill_face_points(points, face, filaments, &mut data);
    PointCloud2 { data, ..face_cloud_shell(points.len(), header) }
}

/// [`face_cloud`] as its CDR message, the points written straight into it (a recording needs
/// the bytes, not the cloud: this spares a copy the size of the cloud).
pub fn face_cloud_message(
    points: &FacePoints,
    face: &Face,
    filaments: &[Filament],
    header: &Header,
) -> Result<Vec<u8>, crate::msgs::error::CdrError> {
    face_cloud_shell(points.len(), header).encode_with_data(points.len() * FACE_POINT_STEP as usize, |data| {
        fill_face_points(points, face, filaments, data)
    })
}

/// The face cloud's header and layout, without its data.
fn face_cloud_shell(len: usize, header: &Header) -> PointCloud2 {
    let width = u32::try_from(len).unwrap_or(u32::MAX);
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
        data: Vec::new(),
        is_dense: true,
    }
}

/// The face points' bytes (`FACE_POINT_STEP` each), encoded in parallel runs.
fn fill_face_points(points: &FacePoints, face: &Face, filaments: &[Filament], data: &mut [u8]) {
    use rayon::prelude::*;
    let step = FACE_POINT_STEP as usize;
    data.par_chunks_mut(FACE_CLOUD_RUN * step).enumerate().for_each(|(run, bytes)| {
        let first = run * FACE_CLOUD_RUN;
        let n = bytes.len() / step;
        let (us, vs, ds) = (&points.u[first..first + n], &points.v[first..first + n], &points.d[first..first + n]);
        face_points_run(us, vs, ds, face, filaments, bytes);
    });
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

    fn layer(layer: u32, flags: LayerFlags) -> crate::core::pipeline::quality::LayerQuality {
        crate::core::pipeline::quality::LayerQuality {
            layer,
            planned_top: 0.05 * f64::from(layer),
            measured_top: f64::NAN,
            top_error: f64::NAN,
            planned_thickness: 0.05,
            measured_thickness: f64::NAN,
            thickness_error: f64::NAN,
            min_thickness: f64::NAN,
            max_thickness: f64::NAN,
            deviation_mean: f64::NAN,
            deviation_min: f64::NAN,
            deviation_max: f64::NAN,
            coverage: f64::NAN,
            flags,
        }
    }

    /// Face x along, z up, outward normal -y (as the node's synthetic face), origin at (1, 2, 0).
    fn test_face() -> Face {
        Face::planar([1.0, 2.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0], 1.0, 0.2)
    }

    #[test]
    fn filament_message_carries_sigma_bridged_spans_planned_layer_and_flags() {
        let face = test_face();
        // Found second on the scan but matched to planned layer 3 (layer 2 missing).
        let mut fil = filament(2, 0.05, 0.1);
        fil.planned_layer = 3;
        fil.confidence = 0.625;
        fil.lower_sigma = vec![0.001, 0.002];
        fil.upper_sigma = vec![0.003, 0.004];
        fil.flags = vec![
            FilamentFlag::Discontinuous { edge: Edge::Upper, spans: vec![[0.1, 0.25], [0.5, 0.75]] },
            FilamentFlag::LowCoverage { coverage: 0.2 },
        ];
        let flags3 = LayerFlags::DISCONTINUOUS | LayerFlags::LOW_COVERAGE;
        let quality = CoreQuality {
            planned_layers: 3,
            measured_layers: 2,
            material_top: 0.1,
            path_z_offset: -0.0125,
            flags: LayerFlags::NOT_FOUND | flags3,
            layers: vec![layer(1, LayerFlags::NONE), layer(2, LayerFlags::NOT_FOUND), layer(3, flags3)],
        };
        let mut outside = filament(3, 0.1, 0.15);
        outside.planned_layer = 4; // beyond the plan: its own flags are converted
        outside.flags = vec![FilamentFlag::Discontinuous { edge: Edge::Lower, spans: vec![[0.0, 0.5]] }];
        let o = ScanOutcome {
            face,
            lines: Vec::new(),
            filaments: vec![filament(1, 0.0, 0.05), fil, outside],
            material_top: 0.1,
            deviation: None,
            timings: Vec::new(),
            warnings: Vec::new(),
            points_kept: 0,
            points: None,
            quality,
        };
        let hdr = Header::new(crate::msgs::builtin_interfaces::Time { sec: 3, nanosec: 0 }, "wall");
        let fa = filament_array(&o, &hdr);
        assert_eq!(fa.path_z_offset, -0.0125);
        let first = &fa.filaments[0];
        assert_eq!((first.planned_layer, first.flags, first.confidence), (1, 0, 1.0));
        assert!(first.lower_sigma.is_empty() && first.upper_sigma.is_empty());
        assert!(first.lower_bridged.is_empty() && first.upper_bridged.is_empty());
        let m = &fa.filaments[1];
        assert_eq!((m.index, m.planned_layer), (2, 3));
        assert_eq!(m.confidence, 0.625);
        assert_eq!(m.flags, LayerQuality::FLAG_DISCONTINUOUS | LayerQuality::FLAG_LOW_COVERAGE);
        assert_eq!(m.lower_sigma, [0.001, 0.002]);
        assert_eq!(m.upper_sigma, [0.003, 0.004]);
        assert_eq!((m.lower_sigma.len(), m.upper_sigma.len()), (m.lower.len(), m.upper.len()));
        assert!(m.lower_bridged.is_empty());
        assert_eq!(m.upper_bridged, [0.1, 0.25, 0.5, 0.75]);
        let out = &fa.filaments[2];
        assert_eq!((out.planned_layer, out.flags), (4, LayerQuality::FLAG_DISCONTINUOUS));
        assert_eq!((out.lower_bridged.as_slice(), out.upper_bridged.as_slice()), (&[0.0, 0.5][..], &[][..]));

        let tol = QualityConfig::default();
        let q = quality_report(&o, &tol, &hdr);
        assert_eq!(q.path_z_offset, -0.0125);
        assert_eq!(q.missing_layers, [2]);
        assert_eq!(q.min_coverage, tol.min_coverage);
    }

    #[test]
    fn face_cloud_places_points_off_the_face_and_names_their_filament() {
        // Face x along, z up, outward normal -y (as the node's synthetic face), origin at (1, 2, 0).
        let face = test_face();
        let points = FacePoints {
            u: vec![0.5, 0.5, 1.0, 0.2],
            v: vec![0.03, 0.07, 0.059, 0.5],
            d: vec![0.004, -0.002, 0.0, 0.0],
            edge: Vec::new(),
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
        // The message written in place is the cloud's serialization, byte for byte.
        let message = face_cloud_message(&points, &face, &fils, &hdr).expect("encodes");
        assert_eq!(message, crate::msgs::cdr::encode(&cloud).expect("encodes"));
    }

    #[test]
    fn a_large_face_cloud_is_the_same_in_runs_and_in_place() {
        // More than one run, points crossing both filaments' sloped boundaries.
        let n = 3 * FACE_CLOUD_RUN + 17;
        let points = FacePoints {
            u: (0..n).map(|i| (i % 1000) as f32 * 1e-3).collect(),
            v: (0..n).map(|i| ((i * 7919) % 1000) as f32 * 1e-4).collect(),
            d: (0..n).map(|i| ((i % 13) as f32 - 6.0) * 1e-4).collect(),
            edge: Vec::new(),
        };
        let fils = [filament(1, 0.0, 0.05), filament(2, 0.05, 0.1)];
        let hdr = Header::new(crate::msgs::builtin_interfaces::Time { sec: 1, nanosec: 5 }, "wall");
        let cloud = face_cloud(&points, &test_face(), &fils, &hdr);
        let message = face_cloud_message(&points, &test_face(), &fils, &hdr).expect("encodes");
        assert_eq!(message, crate::msgs::cdr::encode(&cloud).expect("encodes"));
        assert_eq!(crate::msgs::cdr::decode::<PointCloud2>(&message).expect("decodes"), cloud);
        // Every point's filament is the one whose band holds it (the filaments do not overlap,
        // so runs starting afresh change nothing).
        for i in 0..n {
            let (u, v) = (points.u[i] as f64, points.v[i] as f64);
            use crate::core::geometry::polyline_at;
            let want = fils
                .iter()
                .find(|f| polyline_at(&f.lower, u) <= v && v < polyline_at(&f.upper, u))
                .map_or(0, |f| f.index);
            let got = u32::from_le_bytes(cloud.data[i * 20 + 16..][..4].try_into().expect("4"));
            assert_eq!(got, want, "point {i}");
        }
    }
}
