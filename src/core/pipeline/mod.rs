//! The pure pipeline: scan -> face points (C2M) -> deviation map -> smoothed map -> edge map ->
//! interlayer lines -> filaments. Every stage is a function of its inputs and the [`Config`];
//! nothing here knows about ROS, MCAP, files or threads other than rayon's.

pub mod bands;
pub mod c2m;
pub mod denoise;
pub mod edges;
pub mod filaments;
pub mod groove;
pub mod lines;
pub mod lopsided;
pub mod material_top;
pub mod model;
pub mod msac;
pub mod noise;
pub mod plan_spacing;
pub mod profile;
pub mod quality;
pub mod raster;
pub mod refine;
pub mod register;
pub mod relief;
pub mod shared_groove;
pub mod track;
pub mod zref;

use crate::core::config::{Config, Method, RasterConfig};
use crate::core::design::DesignModel;
use crate::core::error::PipelineError;
use crate::core::geometry::{Face, Pose};
use crate::core::plan::PrintPlan;
use std::time::{Duration, Instant};

pub use c2m::{C2mStats, FacePoints};
pub use filaments::Filament;
pub use lines::InterlayerLine;
pub use raster::{DeviationImage, DeviationMap, Sampling};

/// What the interlayer detectors and the quality stage know of the scanned face: the plan on
/// it, where the printed material ends and how wide the face is (metres, face coordinates).
#[derive(Clone, Copy, Debug)]
pub struct FaceContext<'a> {
    pub plan: &'a PrintPlan,
    pub material_top: f64,
    pub width: f64,
}

/// Interlayer lines from a detector, and what a person should know about how they were found.
#[derive(Clone, Debug, Default)]
pub struct Interlayers {
    pub lines: Vec<InterlayerLine>,
    pub warnings: Vec<String>,
}

/// One scan as the pipeline needs it: points in the scanner frame and where the scanner stood.
#[derive(Clone, Copy, Debug)]
pub struct ScanInput<'a> {
    pub points: &'a [[f32; 3]],
    pub scanner_to_design: Pose,
}

/// Everything a scan produced, stage by stage, so shells can publish or draw any of it.
#[derive(Clone, Debug)]
pub struct ScanResult {
    pub face: Face,
    /// The scanner pose used (after bed refinement) and what the bed fit found.
    pub pose: Pose,
    pub bed: register::BedFit,
    pub c2m: C2mStats,
    /// The points kept on the face (u, v, deviation), for shells that show them as a cloud.
    pub points: FacePoints,
    pub map: DeviationMap,
    pub smoothed: DeviationImage,
    /// The opened Canny edge map (paper method only).
    pub edges: Option<image::GrayImage>,
    pub lines: Vec<InterlayerLine>,
    pub filaments: Vec<Filament>,
    /// Each planned layer against what was measured, for path planning.
    pub quality: quality::QualityReport,
    /// Top of the printed material on the face (v, metres).
    pub material_top: f64,
    /// The path's z minus the layer tops (metres): estimated when `plan.z_reference` is auto.
    pub path_z_offset: f64,
    /// Wall-clock time per stage: diagnostics only, never part of results.
    pub timings: Vec<(&'static str, Duration)>,
    /// Conditions a person should know about (sparse sampling, lines not found...).
    pub warnings: Vec<String>,
}

/// Runs the whole pipeline on one scan.
pub fn process_scan(
    scan: ScanInput<'_>,
    design: &DesignModel,
    plan: &PrintPlan,
    config: &Config,
) -> Result<ScanResult, PipelineError> {
    let mut timings = Vec::new();
    let mut warnings = Vec::new();
    let mut clock = Instant::now();
    let mut lap = |name: &'static str, timings: &mut Vec<(&'static str, Duration)>| {
        let now = Instant::now();
        timings.push((name, now - clock));
        clock = now;
    };

    if plan.layer_count() == 0 {
        return Err(PipelineError::EmptyPlan);
    }
    let footprint = register::Footprint::of_vertices(design.vertices());
    let (pose, bed) = register::refine_with_bed(scan.points, &scan.scanner_to_design, &footprint, &config.registration);
    if let Some(note) = bed.note.as_ref().filter(|_| config.registration.bed_refine) {
        warnings.push(format!("bed registration: {note}"));
    }
    lap("register", &mut timings);
    // The viewpoint moves with the bed's correction of the pose.
    let correction = pose * scan.scanner_to_design.inverse();
    let scanner =
        correction.transform_point(&nalgebra::Point3::from(config.frames.scanner_position(&scan.scanner_to_design)));
    let face = design
        .scanned_face([scanner.x, scanner.y, scanner.z])
        .map_err(|e| PipelineError::NoScannedFace(e.to_string()))?;
    // The path's heights on the face; which height of a layer they are is resolved below.
    let path = plan.on_face(&face);
    let fixed_offset = config.plan.reference().fixed_offset(&path);
    // Planned thicknesses: the first one from the reference when it is fixed; from the path's
    // own layer height otherwise, so the detectors never depend on the unknown offset.
    let first = fixed_offset.map_or(path.nominal_step(), |c| path.layer_tops[0] - c);
    let heights = path.thicknesses(first);
    let (points, c2m) = c2m::face_points(scan.points, &pose, design, &face, &config.c2m)?;
    lap("c2m", &mut timings);

    // Taller than any run of rows a printed wall can lose below its top: two planned layers
    // (a hose or bar across the face, and its shadow, hide less than that).
    // The paper's map keeps its pixel whatever the scan; the profile's grows with a sparse one.
    let pixel_size = match config.method {
        Method::Paper => config.raster.pixel_size,
        Method::Profile => raster::pixel::pixel_size(&points, face.width, face.height, &config.raster),
    };
    let raster_config = RasterConfig { pixel_size, ..config.raster.clone() };
    let map = raster::rasterize(&points, &face, &raster_config, 2.0 * path.nominal_step())?;
    if !map.sampling.sufficient {
        warnings.push(map.sampling.describe());
    }
    if let Some(d) = &map.foreign.detached {
        // A void shorter than two planned layers sets them apart only with the step beside it.
        let apart = d.step.map_or(String::new(), |s| {
            let most = raster::foreign::MIN_STEP * 1e3;
            format!(
                " and standing {:+.0} mm from the wall below it, beyond the {most:.0} mm a printed face steps",
                s * 1e3
            )
        });
        warnings.push(format!(
            "returns from v {:.0} to {:.0} mm, beyond a {:.0} mm void above the material's top{apart} (a print head, a hose or a bar above the wall): not taken as material",
            d.v[0] * 1e3,
            d.v[1] * 1e3,
            d.gap * 1e3
        ));
    }
    if let Some(largest) = map.foreign.objects.iter().max_by_key(|o| o.pixels) {
        let count = map.foreign.objects.len();
        let pixels: usize = map.foreign.objects.iter().map(|o| o.pixels).sum();
        warnings.push(format!(
            "{count} object(s) in front of the face, set apart from the wall by a step in range (a hose, a bar, a tool): {pixels} pixels masked and bridged, not measured as material; the largest {:.0} mm proud at u {:.0}-{:.0} mm, v {:.0}-{:.0} mm",
            largest.proud * 1e3,
            largest.u[0] * 1e3,
            largest.u[1] * 1e3,
            largest.v[0] * 1e3,
            largest.v[1] * 1e3,
        ));
    }
    let material_top = map.material_top.ok_or(PipelineError::NoMaterial)?;
    lap("raster", &mut timings);

    let smoothed = denoise::bilateral(
        &map.image,
        (config.denoise.sigma_space / map.pixel_size) as f32,
        config.denoise.sigma_range as f32,
    );
    lap("denoise", &mut timings);

    let (edges, found, estimate) = match config.method {
        Method::Paper => {
            // The paper's windows sit at the planned interlayers, so the offset comes first:
            // from the coarse troughs of the profile method.
            let estimate = match fixed_offset {
                Some(_) => None,
                None => {
                    let coarse =
                        profile::coarse_interlayers(&smoothed, map.pixel_size, &heights, material_top, &config.profile);
                    let seen: Vec<(usize, f64)> =
                        coarse.iter().filter(|g| !g.predicted_only).map(|g| (g.planned, g.v)).collect();
                    zref::estimate(&path, &seen)
                }
            };
            let offset = fixed_offset.or(estimate.map(|e| e.offset)).unwrap_or(0.0);
            let tops = path.shifted(offset);
            let canny = edges::canny(&smoothed, map.pixel_size, config.edges.canny_low, config.edges.canny_high);
            let edges = edges::open_horizontal(&canny, config.edges.opening_length);
            lap("edges", &mut timings);
            let context = FaceContext { plan: &tops, material_top, width: face.width };
            let found = lines::paper_interlayers(&edges, &map, &context, &config.lines);
            (Some(edges), found, estimate)
        }
        Method::Profile => {
            let found =
                profile::profile_interlayers(&map, &smoothed, &heights, material_top, face.width, &config.profile);
            let estimate = match fixed_offset {
                Some(_) => None,
                None => {
                    let seen: Vec<(usize, f64)> = found
                        .lines
                        .iter()
                        .filter(|l| l.confidence >= 0.5)
                        .map(|l| (l.planned, quality::mean_v(&l.polyline, face.width)))
                        .collect();
                    zref::estimate(&path, &seen)
                }
            };
            (None, found, estimate)
        }
    };
    let lines = found.lines;
    warnings.extend(found.warnings);
    lap("lines", &mut timings);
    let path_z_offset = match (fixed_offset, estimate) {
        (Some(c), _) => c,
        (None, Some(e)) => e.offset,
        (None, None) => {
            warnings.push(
                "path z reference not estimated: no interlayer visible; layer tops taken at the path's z (set plan.z_reference to top, centre or offset)"
                    .into(),
            );
            0.0
        }
    };
    let tops = path.shifted(path_z_offset);
    let context = FaceContext { plan: &tops, material_top, width: face.width };

    let view = material_top::TopView {
        scanner: face.to_face(&nalgebra::Point3::from(scanner)),
        crop_depth: config.c2m.max_distance,
    };
    let mut filaments = filaments::between_lines(&lines, &map, material_top, face.width, &view);
    lap("filaments", &mut timings);

    let mut quality = quality::assess(&filaments, &context, map.sampling.measured_fraction, &config.quality);
    quality.path_z_offset = path_z_offset;
    quality::attach_flags(&mut filaments, &quality);
    lap("quality", &mut timings);

    Ok(ScanResult {
        face,
        pose,
        bed,
        c2m,
        points,
        map,
        smoothed,
        edges,
        lines,
        filaments,
        quality,
        material_top,
        path_z_offset,
        timings,
        warnings,
    })
}
