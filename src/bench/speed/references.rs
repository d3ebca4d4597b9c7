//! References run in the same invocation as `bench speed`, each skipped with a note when it is
//! not installed: CloudCompare's `-C2M_DIST` against our C2M stage on the same cloud, and
//! OpenCV's bilateral filter and Canny against our denoise and edges stages on the same map.

use super::ply;
use super::stats::Spread;
use crate::core::config::Config;
use crate::core::design::DesignModel;
use crate::core::geometry::{Face, Pose};
use crate::core::pipeline::c2m::{self, FacePoints};
use crate::core::pipeline::raster::DeviationImage;
use crate::core::pipeline::{denoise, edges};
use nalgebra::Point3;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// Timed repeats of an in-process stage (the median is printed).
const STAGE_REPEATS: usize = 5;

/// How two sets of signed distances over the same points agree.
#[derive(Clone, Debug, PartialEq)]
pub struct Agreement {
    /// Points both give a distance for (ours keeps the face's points within max_distance).
    pub compared: usize,
    pub same_sign: usize,
    /// Largest |ours - theirs| over the compared points (metres).
    pub max_abs_diff: f64,
    /// Largest ||ours| - |theirs|| (metres): the distances apart from their signs.
    pub max_magnitude_diff: f64,
    /// Indices (into theirs) of the points whose signs differ.
    pub differing: Vec<usize>,
}

impl Agreement {
    pub fn same_sign_fraction(&self) -> f64 {
        self.same_sign as f64 / self.compared.max(1) as f64
    }
}

/// `ours` as (index into `theirs`, distance); an index out of range is not compared. Signs
/// agree when both are >= 0 or both < 0.
pub fn agreement(ours: &[(usize, f32)], theirs: &[f32]) -> Agreement {
    let mut a =
        Agreement { compared: 0, same_sign: 0, max_abs_diff: 0.0, max_magnitude_diff: 0.0, differing: Vec::new() };
    let worse = |now: f64, diff: f64| if diff.is_nan() { f64::INFINITY } else { now.max(diff) };
    for &(i, d) in ours {
        let Some(&t) = theirs.get(i) else { continue };
        a.compared += 1;
        if (d >= 0.0) == (t >= 0.0) {
            a.same_sign += 1;
        } else {
            a.differing.push(i);
        }
        let (d, t) = (d as f64, t as f64);
        a.max_abs_diff = worse(a.max_abs_diff, (d - t).abs());
        a.max_magnitude_diff = worse(a.max_magnitude_diff, (d.abs() - t.abs()).abs());
    }
    a
}

/// Which input point each kept face point is. The C2M stage keeps input order and gives face
/// coordinates, so a walk over both pairs them where (u, v) agree to `tol` metres; kept points
/// left unpaired are left out.
pub fn pair_kept(points: &[[f32; 3]], face: &Face, kept: &FacePoints, tol: f64) -> Vec<(usize, f32)> {
    let mut out = Vec::with_capacity(kept.len());
    let mut j = 0;
    for (i, p) in points.iter().enumerate() {
        if j == kept.len() {
            break;
        }
        let [u, v, _] = face.to_face(&Point3::new(p[0] as f64, p[1] as f64, p[2] as f64));
        if (u - kept.u[j] as f64).abs() <= tol && (v - kept.v[j] as f64).abs() <= tol {
            out.push((i, kept.d[j]));
            j += 1;
        }
    }
    out
}

/// One mesh of the CloudCompare comparison.
#[derive(Clone, Debug)]
pub struct C2mComparison {
    pub mesh: String,
    pub triangles: usize,
    /// Ours in process on the design-frame cloud (identity pose).
    pub ours: Spread,
    pub kept: usize,
    /// CloudCompare from process start to end (loading both files, the distances, saving the
    /// cloud with its distances as binary PLY).
    pub cloudcompare: Duration,
    /// What CloudCompare's log says its distance computation took (s), if it says.
    pub cloudcompare_reported: Option<f64>,
    pub agreement: Agreement,
    /// Of the points whose signs differ, those within 1 mm of the face rectangle's border,
    /// where the nearest design point is on an edge shared with another face.
    pub differing_at_edges: usize,
}

/// The cloud in the design frame (`cloud.ply`) and where the scanner stands, written by the
/// case before its points are dropped.
#[derive(Clone, Debug)]
pub struct C2mInput {
    pub cloud_ply: PathBuf,
    pub scanner: [f64; 3],
}

/// Finite scanner-frame points moved into the design frame, as a PLY cloud.
pub fn design_frame_cloud(points: &[[f32; 4]], scanner_to_design: &Pose) -> Vec<u8> {
    let moved: Vec<[f32; 3]> = points
        .iter()
        .filter(|p| p[..3].iter().all(|c| c.is_finite()))
        .map(|p| {
            let q = scanner_to_design * Point3::new(p[0] as f64, p[1] as f64, p[2] as f64);
            [q.x as f32, q.y as f32, q.z as f32]
        })
        .collect();
    ply::cloud(&moved)
}

/// CloudCompare on the design box and on its subdivision, each against our C2M stage. `Err`
/// is the note to print when CloudCompare cannot be run.
pub fn cloudcompare_c2m(
    input: &C2mInput,
    design_file: &Path,
    config: &Config,
    exe: &str,
    fine_levels: u32,
) -> Result<Vec<C2mComparison>, String> {
    let bytes = std::fs::read(&input.cloud_ply).map_err(|e| format!("read {}: {e}", input.cloud_ply.display()))?;
    let (names, columns) = ply::read_vertices(&bytes)?;
    drop(bytes);
    if names.len() < 3 {
        return Err("cloud.ply: no x, y, z".into());
    }
    let points: Vec<[f32; 3]> = (0..columns[0].len()).map(|i| [columns[0][i], columns[1][i], columns[2][i]]).collect();
    drop(columns);
    let design = crate::files::load_design(design_file).map_err(|e| e.to_string())?;
    let (v, t) = (design.vertices().to_vec(), design.triangles().to_vec());
    let mut meshes = vec![("design box", v.clone(), t.clone())];
    if fine_levels > 0 {
        let (fv, ft) = ply::subdivide(&v, &t, fine_levels);
        meshes.push(("design box subdivided", fv, ft));
    }
    let dir = input.cloud_ply.parent().unwrap_or(Path::new("."));
    let mut out = Vec::new();
    for (label, v, t) in meshes {
        let mesh_ply = dir.join("mesh.ply");
        std::fs::write(&mesh_ply, ply::mesh(&v, &t)).map_err(|e| format!("write {}: {e}", mesh_ply.display()))?;
        let triangles = t.len();
        let model = DesignModel::from_triangles(v, t).map_err(|e| format!("{label}: {e}"))?;
        let face = model.scanned_face(input.scanner).map_err(|e| format!("{label}: {e}"))?;
        let (ours, kept) = time_ours(&points, &model, &face, config)?;
        let (cloudcompare, reported, theirs) = run_cloudcompare(exe, &input.cloud_ply, &mesh_ply, points.len())?;
        let paired = pair_kept(&points, &face, &kept, 1e-5);
        let agreement = agreement(&paired, &theirs);
        let differing_at_edges = agreement
            .differing
            .iter()
            .filter(|&&i| {
                let p = points[i];
                let [u, v, _] = face.to_face(&Point3::new(p[0] as f64, p[1] as f64, p[2] as f64));
                u.min(face.width - u).min(v).min(face.height - v) < 1e-3
            })
            .count();
        out.push(C2mComparison {
            mesh: label.into(),
            triangles,
            ours,
            kept: kept.len(),
            cloudcompare,
            cloudcompare_reported: reported,
            agreement,
            differing_at_edges,
        });
    }
    Ok(out)
}

/// Our C2M stage, timed [`STAGE_REPEATS`] times; the last result.
fn time_ours(
    points: &[[f32; 3]],
    design: &DesignModel,
    face: &Face,
    config: &Config,
) -> Result<(Spread, FacePoints), String> {
    let mut times = Vec::new();
    let mut last = FacePoints::default();
    for _ in 0..STAGE_REPEATS {
        let t0 = Instant::now();
        let (kept, _) =
            c2m::face_points(points, &Pose::identity(), design, face, &config.c2m).map_err(|e| e.to_string())?;
        times.push(t0.elapsed());
        last = kept;
    }
    Ok((Spread::of(&times).ok_or("no timing")?, last))
}

/// Runs CloudCompare headless; its time, the distance time it reports and the distances.
fn run_cloudcompare(
    exe: &str,
    cloud: &Path,
    mesh: &Path,
    points: usize,
) -> Result<(Duration, Option<f64>, Vec<f32>), String> {
    let dir = cloud.parent().unwrap_or(Path::new("."));
    let stem = cloud.file_stem().and_then(|s| s.to_str()).unwrap_or("cloud").to_string();
    let t0 = Instant::now();
    let output = Command::new(exe)
        .env("QT_QPA_PLATFORM", "offscreen")
        .current_dir(dir)
        .args(["-SILENT", "-AUTO_SAVE", "OFF", "-C_EXPORT_FMT", "PLY", "-PLY_EXPORT_FMT", "BINARY_LE", "-O"])
        .arg(cloud)
        .arg("-O")
        .arg(mesh)
        .args(["-C2M_DIST", "-SAVE_CLOUDS"])
        .output()
        .map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => format!(
                "CloudCompare C2M skipped: `{exe}` not found (install the Debian package: apt-get install cloudcompare)"
            ),
            _ => format!("CloudCompare C2M skipped: {exe}: {e}"),
        })?;
    let elapsed = t0.elapsed();
    let log = String::from_utf8_lossy(&output.stdout).into_owned() + &String::from_utf8_lossy(&output.stderr);
    let saved = std::fs::read_dir(dir)
        .map_err(|e| e.to_string())?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with(&format!("{stem}_C2M"))));
    let Some(saved) = saved else {
        let tail: Vec<&str> = log.lines().rev().take(5).collect();
        return Err(format!(
            "CloudCompare C2M failed ({}): no cloud saved; its log ends: {}",
            output.status,
            tail.join(" | ")
        ));
    };
    let bytes = std::fs::read(&saved).map_err(|e| e.to_string());
    let _ = std::fs::remove_file(&saved);
    let (names, mut columns) = ply::read_vertices(&bytes?)?;
    let at = names.iter().position(|n| n.contains("C2M")).ok_or("CloudCompare saved no C2M distances")?;
    let distances = columns.swap_remove(at);
    if distances.len() != points {
        return Err(format!("CloudCompare saved {} points of {points}", distances.len()));
    }
    Ok((elapsed, reported_time(&log), distances))
}

/// The seconds of CloudCompare's `[ComputeDistances] Time: 4.1 s.` log line.
pub fn reported_time(log: &str) -> Option<f64> {
    let line = log.lines().find(|l| l.contains("[ComputeDistances] Time:"))?;
    line.split("Time:").nth(1)?.trim().trim_end_matches('.').trim_end_matches('s').trim().parse().ok()
}

/// The comparison as lines.
pub fn format_c2m(rows: &[C2mComparison]) -> String {
    let mut out = String::new();
    for r in rows {
        let a = &r.agreement;
        out += &format!(
            "  C2M, {} ({} triangles): ours {} ms in process, CloudCompare -C2M_DIST {:.0} ms process start to end{} -> CloudCompare / ours {:.1}\n",
            r.mesh,
            r.triangles,
            r.ours.format_ms(),
            r.cloudcompare.as_secs_f64() * 1e3,
            r.cloudcompare_reported.map_or(String::new(), |s| format!(" (its log: distances {:.0} ms)", s * 1e3)),
            r.cloudcompare.as_secs_f64() / r.ours.median.as_secs_f64().max(1e-9),
        );
        out += &format!(
            "    over our {} kept points (within c2m.max_distance): same sign {}/{} = {:.6} ({} differing, {} of them within 1 mm of the face's border); max |difference| {:.3} mm, of the magnitudes {:.3} mm\n",
            r.kept,
            a.same_sign,
            a.compared,
            a.same_sign_fraction(),
            a.differing.len(),
            r.differing_at_edges,
            a.max_abs_diff * 1e3,
            a.max_magnitude_diff * 1e3
        );
    }
    out
}

/// The deviation map of one run (before denoising), for the image-stage references.
#[derive(Clone, Debug)]
pub struct CapturedMap {
    pub image: DeviationImage,
    pub pixel_size: f64,
}

/// Our denoise and edges stages against OpenCV's on the same map.
#[derive(Clone, Debug)]
pub struct ImageStages {
    pub width: u32,
    pub height: u32,
    pub radius: usize,
    pub ours_denoise: Spread,
    /// Canny and the 1 x n opening (`method: paper`'s edges stage).
    pub ours_edges: Spread,
    pub opencv: OpenCvTimes,
}

/// What `bench/opencv_stages.py` prints (median ms).
#[derive(Clone, Debug, serde::Deserialize)]
pub struct OpenCvTimes {
    pub opencv: String,
    pub threads: i64,
    pub bilateral_ms: f64,
    pub canny_ms: f64,
    pub opening_ms: f64,
}

/// A float32 2-D array as a NumPy .npy file (format 1.0, C order).
pub fn npy_f32(width: usize, height: usize, data: &[f32]) -> Vec<u8> {
    let dict = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': ({height}, {width}), }}");
    // Magic (6) + version (2) + header length (2) + dict + padding + '\n', a multiple of 64.
    let unpadded = 10 + dict.len() + 1;
    let header = format!("{dict}{}\n", " ".repeat(unpadded.div_ceil(64) * 64 - unpadded));
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for v in data {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

/// Our denoise and edges stages in process, then `script` under `python` on the same map
/// written to `dir`. `Err` is the note to print when the reference cannot run.
pub fn opencv_stages(
    map: &CapturedMap,
    config: &Config,
    python: &str,
    script: &Path,
    dir: &Path,
) -> Result<ImageStages, String> {
    let sigma_px = (config.denoise.sigma_space / map.pixel_size) as f32;
    let sigma_r = config.denoise.sigma_range as f32;
    let e = &config.edges;
    let mut denoise_times = Vec::new();
    let mut edge_times = Vec::new();
    let mut smoothed = map.image.clone();
    for _ in 0..STAGE_REPEATS {
        let t0 = Instant::now();
        smoothed = denoise::bilateral(&map.image, sigma_px, sigma_r);
        denoise_times.push(t0.elapsed());
        let t0 = Instant::now();
        let canny = edges::canny(&smoothed, map.pixel_size, e.canny_low, e.canny_high);
        std::hint::black_box(edges::open_horizontal(&canny, e.opening_length));
        edge_times.push(t0.elapsed());
    }
    std::hint::black_box(&smoothed);
    let (w, h) = map.image.dimensions();
    let npy = dir.join("deviation_map.npy");
    std::fs::write(&npy, npy_f32(w as usize, h as usize, map.image.as_raw()))
        .map_err(|e| format!("write {}: {e}", npy.display()))?;
    // The pipeline's window: the disc of radius ceil(2 sigma) (denoise::bilateral).
    let radius = (2.0 * sigma_px).ceil() as usize;
    let output = Command::new(python)
        .arg(script)
        .arg(&npy)
        .args(["--sigma-space-px", &sigma_px.to_string(), "--sigma-range", &sigma_r.to_string()])
        .args(["--radius", &radius.to_string(), "--pixel-size", &map.pixel_size.to_string()])
        .args(["--canny-low", &e.canny_low.to_string(), "--canny-high", &e.canny_high.to_string()])
        .args(["--opening", &e.opening_length.to_string(), "--repeat", &STAGE_REPEATS.to_string()])
        .output();
    let _ = std::fs::remove_file(&npy);
    let output = output.map_err(|err| {
        format!("OpenCV image stages skipped: `{python}`: {err} (install Python 3 with opencv-python-headless and numpy, pass --python)")
    })?;
    if !output.status.success() {
        let why = String::from_utf8_lossy(&output.stderr).lines().last().unwrap_or("").to_string();
        return Err(format!(
            "OpenCV image stages skipped: {} {} failed ({}): {why}",
            python,
            script.display(),
            output.status
        ));
    }
    let stdout = String::from_utf8_lossy(&output.stdout);
    let line = stdout.lines().last().unwrap_or("");
    let opencv: OpenCvTimes =
        serde_json::from_str(line).map_err(|err| format!("OpenCV image stages: unreadable output {line:?}: {err}"))?;
    Ok(ImageStages {
        width: w,
        height: h,
        radius,
        ours_denoise: Spread::of(&denoise_times).ok_or("no timing")?,
        ours_edges: Spread::of(&edge_times).ok_or("no timing")?,
        opencv,
    })
}

/// The comparison as lines.
pub fn format_image_stages(s: &ImageStages) -> String {
    let o = &s.opencv;
    let edges_cv = o.canny_ms + o.opening_ms;
    format!(
        "  image stages vs OpenCV {} ({} threads), same map {} x {}:\n    denoise: ours {} ms, cv2.bilateralFilter (d = {}) {:.1} ms -> OpenCV / ours {:.2}\n    edges (method: paper): ours {} ms (Canny + 1 x n opening), cv2.Canny {:.1} + cv2.morphologyEx {:.1} = {:.1} ms -> OpenCV / ours {:.2}\n",
        o.opencv,
        o.threads,
        s.width,
        s.height,
        s.ours_denoise.format_ms(),
        2 * s.radius + 1,
        o.bilateral_ms,
        o.bilateral_ms / (s.ours_denoise.median.as_secs_f64() * 1e3).max(1e-9),
        s.ours_edges.format_ms(),
        o.canny_ms,
        o.opening_ms,
        edges_cv,
        edges_cv / (s.ours_edges.median.as_secs_f64() * 1e3).max(1e-9),
    )
}

/// The paper method in Python + OpenCV (`bench/paper_opencv.py`) on the same recording.
#[derive(Clone, Debug)]
pub struct PaperReference {
    /// Median over the repeats of the script's own time, opening the file to the last line.
    pub seconds: f64,
    /// Median process time, interpreter start and imports included.
    pub process: Spread,
    pub repeats: usize,
    pub windows: usize,
    pub lines: usize,
}

#[derive(serde::Deserialize)]
struct PaperOutput {
    seconds: f64,
    windows: usize,
    lines: usize,
}

/// Runs the script `repeats` times on the recording with the pipeline's parameters. `Err` is
/// the note to print when it cannot run.
pub fn paper_opencv(
    recording: &Path,
    design: &Path,
    config: &Config,
    python: &str,
    script: &Path,
    repeats: usize,
) -> Result<PaperReference, String> {
    let num = |x: f64| x.to_string();
    let mut process = Vec::new();
    let mut seconds = Vec::new();
    let mut last = None;
    for _ in 0..repeats.max(1) {
        let t0 = Instant::now();
        let output = Command::new(python)
            .arg(script)
            .arg(recording)
            .arg(design)
            .args(["--scan-topic", &config.topics.scan, "--path-topic", &config.topics.path])
            .args(["--tf-topic", &config.topics.tf_static, "--design-frame", &config.frames.design])
            .args(["--max-distance", &num(config.c2m.max_distance), "--pixel-size", &num(config.raster.pixel_size)])
            .args(["--max-fill-distance", &num(config.raster.max_fill_distance)])
            .args(["--sigma-space", &num(config.denoise.sigma_space), "--sigma-range", &num(config.denoise.sigma_range)])
            .args(["--canny-low", &num(config.edges.canny_low), "--canny-high", &num(config.edges.canny_high)])
            .args(["--opening", &config.edges.opening_length.to_string()])
            .args(["--msac-threshold", &num(config.lines.msac_threshold)])
            .args(["--msac-iterations", &config.lines.msac_iterations.to_string()])
            .output()
            .map_err(|err| {
                format!("paper method in Python + OpenCV skipped: `{python}`: {err} (install Python 3 with opencv-python-headless, numpy, mcap and mcap-ros2-support, pass --python)")
            })?;
        process.push(t0.elapsed());
        if !output.status.success() {
            let why = String::from_utf8_lossy(&output.stderr).lines().last().unwrap_or("").to_string();
            return Err(format!(
                "paper method in Python + OpenCV skipped: {python} {} failed ({}): {why}",
                script.display(),
                output.status
            ));
        }
        let stdout = String::from_utf8_lossy(&output.stdout);
        let line = stdout.lines().last().unwrap_or("");
        let out: PaperOutput = serde_json::from_str(line)
            .map_err(|err| format!("paper method in Python: unreadable output {line:?}: {err}"))?;
        seconds.push(out.seconds);
        last = Some(out);
    }
    let last = last.ok_or("no run")?;
    Ok(PaperReference {
        seconds: super::stats::median_f64(&seconds).ok_or("no run")?,
        process: Spread::of(&process).ok_or("no run")?,
        repeats: seconds.len(),
        windows: last.windows,
        lines: last.lines,
    })
}

/// The comparison as a line, against our replay's median end to end.
pub fn format_paper(p: &PaperReference, ours: &Spread, method: &str) -> String {
    let ours_s = ours.median.as_secs_f64();
    format!(
        "  paper method in Python + OpenCV (bench/paper_opencv.py, {} run(s)): {:.2} s file to lines, median ({} ms per process with interpreter start and imports; {} lines in {} windows); our replay end to end (method: {method}) {:.2} s -> Python / ours {:.2}\n",
        p.repeats,
        p.seconds,
        p.process.format_ms(),
        p.lines,
        p.windows,
        ours_s,
        p.seconds / ours_s.max(1e-9)
    )
}
