//! The one configuration of filament-qc, shared by the live node, the replay and the bench.
//!
//! Parameter names are the dotted paths of this struct (`raster.pixel_size`), exactly as they
//! appear nested under `filament_qc: ros__parameters:` in `launch-config/filament_qc.yaml`. All
//! lengths are metres and all gradients dimensionless slopes, so nothing depends on the pixel
//! size silently.

use crate::core::error::ConfigError;
use serde::{Deserialize, Serialize};

/// Which interlayer detector runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Mawas et al. 2023: Canny edges, 1x3 opening, MSAC lines in fixed windows of the layer height.
    Paper,
    /// Troughs of vertical deviation profiles, adaptive windows, tracked across the width.
    Profile,
}

/// Which scans the node's worker queue keeps when scans arrive faster than they are processed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", try_from = "String")]
pub enum QueuePolicy {
    /// The newest: the oldest waiting scan is dropped for the new one (results stay current).
    Latest,
    /// The oldest: the new scan is dropped while older ones wait (no scan overtakes another).
    Oldest,
}

impl TryFrom<String> for QueuePolicy {
    type Error = String;

    /// Parsed by hand so that a bad value names the parameter (serde's message does not).
    fn try_from(s: String) -> Result<Self, String> {
        match s.as_str() {
            "latest" => Ok(Self::Latest),
            "oldest" => Ok(Self::Oldest),
            other => Err(format!("worker.queue_policy = {other:?}: must be latest or oldest")),
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    pub method: Method,
    pub design: DesignConfig,
    pub topics: TopicsConfig,
    pub frames: FramesConfig,
    pub registration: RegistrationConfig,
    pub c2m: C2mConfig,
    pub raster: RasterConfig,
    pub denoise: DenoiseConfig,
    pub edges: EdgesConfig,
    pub lines: LinesConfig,
    pub profile: ProfileConfig,
    /// Live node only: stamps of logs and diagnostics follow /clock (ROS's own name, top level).
    pub use_sim_time: bool,
    /// Live node only.
    pub qos: QosConfig,
    /// Live node only.
    pub dds: DdsConfig,
    /// Live node only.
    pub worker: WorkerConfig,
    pub plan: PlanConfig,
    /// Tolerances of the per-layer quality report (pipeline, node and replay alike).
    pub quality: QualityConfig,
    /// Live node only.
    pub diagnostics: DiagnosticsConfig,
    /// Live node only: scans that arrive before their transform or the printing path.
    pub waiting: WaitingConfig,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DesignConfig {
    /// Design mesh (STL, OBJ or PLY, metres, in the design frame). Empty: given on the command line.
    pub path: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TopicsConfig {
    pub scan: String,
    pub path: String,
    pub tf_static: String,
    pub tf: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FramesConfig {
    /// Frame of the design model and the printing path.
    pub design: String,
    /// Fallback scanner pose in the design frame when no tf arrives: x, y, z, qx, qy, qz, qw.
    /// Empty: a transform is required.
    pub static_scanner_pose: Vec<f64>,
    /// Where the scanner stood, in the design frame: x, y, z. Empty: the origin of the scan's
    /// frame. ROS defines a cloud's frame as the frame its points are in, not as the sensor's
    /// viewpoint: a registered or merged cloud (published in a map or the design frame) does not
    /// say where it was seen from, and the scanned face and the top edge's sampling depend on it.
    pub viewpoint: Vec<f64>,
}

/// Refinement of the scanner pose from the print bed around the wall.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RegistrationConfig {
    /// Fit the floor around the wall and correct the pose's height, pitch and roll.
    pub bed_refine: bool,
    /// Floor points lie within this of the design's bed plane (as the given pose places them).
    pub bed_band: f64,
    /// Floor points are at least this far from the wall's footprint (material bulks at the base).
    pub bed_margin: f64,
    /// Floor points are at most this far from the wall's footprint.
    pub bed_radius: f64,
    /// Fewer floor points than this: no refinement.
    pub bed_min_points: usize,
    /// Corrections larger than these are not plausible registration errors and are not applied.
    pub max_tilt_deg: f64,
    pub max_offset: f64,
}

impl Default for RegistrationConfig {
    fn default() -> Self {
        Self {
            bed_refine: true,
            bed_band: 0.03,
            bed_margin: 0.05,
            bed_radius: 1.5,
            bed_min_points: 500,
            max_tilt_deg: 1.0,
            max_offset: 0.02,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct C2mConfig {
    /// Points farther than this from the scanned face (either side) are not part of the wall.
    pub max_distance: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RasterConfig {
    /// Side of one deviation-map pixel on the face.
    pub pixel_size: f64,
    /// Holes in the map up to this distance from measured pixels are filled by nearest neighbour.
    pub max_fill_distance: f64,
    /// A row belongs to the printed material when it is measured at least this fraction as
    /// densely as a typical material row.
    pub min_row_coverage: f64,
    /// `method: profile` only: the pixel grows to this fraction of the scan's mean point
    /// spacing where the scan is sparser than that (0: always `pixel_size`). A pixel finer
    /// than that holds no measurement of its own, only interpolation, so a sparse scan costs
    /// less (0.5 halved a 0.25 M-point scan's time); off by default, because the boundary
    /// sigmas do not yet account for the coarser pixel (on tuning seeds of noisy_sparse, 0.5
    /// lowered the share within 2 sigma from 94 to 88 %, see BENCHMARKS.md).
    pub pixel_spacing_fraction: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DenoiseConfig {
    /// Bilateral filter spatial sigma.
    pub sigma_space: f64,
    /// Bilateral filter range sigma (deviation difference).
    pub sigma_range: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EdgesConfig {
    /// Canny hysteresis thresholds on the deviation slope (metres of deviation per metre of face).
    pub canny_low: f64,
    pub canny_high: f64,
    /// Length in pixels of the horizontal opening kernel (the paper's 1x3).
    pub opening_length: u32,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LinesConfig {
    /// MSAC inlier threshold: distance from the line.
    pub msac_threshold: f64,
    /// MSAC hypotheses per window.
    pub msac_iterations: u32,
    /// Seed of the MSAC sampler, so results are reproducible.
    pub seed: u64,
    /// A window's line is accepted when its inliers cover at least this fraction of the width.
    pub min_inlier_fraction: f64,
    /// Stretches at least this long without inliers are reported as bridged (discontinuous).
    pub min_gap_length: f64,
}

/// The profile (adaptive) interlayer detector.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ProfileConfig {
    /// Width of the column bands whose median profiles are tracked across the wall.
    pub band_width: f64,
    /// Half-widths at which the trough operator compares a row with its neighbours.
    pub groove_scales: Vec<f64>,
    /// Bands this close to the wall ends (where material bulks) stay out of the global profile.
    pub end_margin: f64,
    /// Search window for the next boundary: +-this fraction of the planned layer height
    /// around one layer above the previous boundary.
    pub search: f64,
    /// Gaussian prior on that prediction, as a fraction of the layer height.
    pub prior_sigma: f64,
    /// Tracking window across the width: +-this fraction of the layer height.
    pub track: f64,
    /// Trough depth (metres) below which a groove counts as not seen.
    pub min_strength: f64,
    /// Tracking smoothness: penalty per squared pixel step between bands, relative to strength.
    pub smoothness: f64,
    /// A boundary counts as not seen where its trough is shallower than this fraction of its
    /// median depth along the wall (a fading groove).
    pub fade_fraction: f64,
    /// Fades shorter than this (after joining those closer than it) are not flagged.
    pub min_fade_length: f64,
}

impl Default for ProfileConfig {
    fn default() -> Self {
        Self {
            band_width: 0.005,
            groove_scales: vec![0.002, 0.004, 0.008, 0.016],
            end_margin: 0.06,
            search: 0.45,
            prior_sigma: 0.3,
            track: 0.3,
            min_strength: 0.0005,
            smoothness: 0.05,
            fade_fraction: 0.55,
            min_fade_length: 0.04,
        }
    }
}

impl Default for Config {
    fn default() -> Self {
        Self {
            method: Method::Profile,
            design: DesignConfig::default(),
            topics: TopicsConfig::default(),
            frames: FramesConfig::default(),
            registration: RegistrationConfig::default(),
            c2m: C2mConfig::default(),
            raster: RasterConfig::default(),
            denoise: DenoiseConfig::default(),
            edges: EdgesConfig::default(),
            lines: LinesConfig::default(),
            profile: ProfileConfig::default(),
            use_sim_time: false,
            qos: QosConfig::default(),
            dds: DdsConfig::default(),
            worker: WorkerConfig::default(),
            plan: PlanConfig::default(),
            quality: QualityConfig::default(),
            diagnostics: DiagnosticsConfig::default(),
            waiting: WaitingConfig::default(),
        }
    }
}

impl Default for TopicsConfig {
    fn default() -> Self {
        Self { scan: "/scan".into(), path: "/printing_path".into(), tf_static: "/tf_static".into(), tf: "/tf".into() }
    }
}

impl FramesConfig {
    /// `static_scanner_pose` as a pose (validated to be empty or seven numbers).
    pub fn static_pose(&self) -> Option<crate::core::geometry::Pose> {
        match self.static_scanner_pose[..] {
            [x, y, z, qx, qy, qz, qw] => Some(crate::core::geometry::pose_from_tf([x, y, z], [qx, qy, qz, qw])),
            _ => None,
        }
    }

    /// Where the scanner stood in the design frame for a scan whose frame has the pose
    /// `scanner_to_design` there: `viewpoint` when given (validated to be empty or three
    /// numbers), else the origin of the scan's frame.
    pub fn scanner_position(&self, scanner_to_design: &crate::core::geometry::Pose) -> [f64; 3] {
        match self.viewpoint[..] {
            [x, y, z] => [x, y, z],
            _ => {
                let t = scanner_to_design.translation.vector;
                [t.x, t.y, t.z]
            }
        }
    }
}

impl Default for FramesConfig {
    fn default() -> Self {
        Self { design: "wall".into(), static_scanner_pose: Vec::new(), viewpoint: Vec::new() }
    }
}

impl Default for C2mConfig {
    fn default() -> Self {
        Self { max_distance: 0.05 }
    }
}

impl Default for RasterConfig {
    fn default() -> Self {
        Self { pixel_size: 0.001, max_fill_distance: 0.02, min_row_coverage: 0.3, pixel_spacing_fraction: 0.0 }
    }
}

impl Default for DenoiseConfig {
    fn default() -> Self {
        Self { sigma_space: 0.003, sigma_range: 0.002 }
    }
}

impl Default for EdgesConfig {
    fn default() -> Self {
        Self { canny_low: 0.05, canny_high: 0.15, opening_length: 3 }
    }
}

impl Default for LinesConfig {
    fn default() -> Self {
        Self { msac_threshold: 0.002, msac_iterations: 300, seed: 1, min_inlier_fraction: 0.2, min_gap_length: 0.04 }
    }
}

// ---- Sections of the live node (and the plan grouping the replay shares) ----

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct QosConfig {
    pub scan: TopicQosConfig,
    pub path: PathQosConfig,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PathQosConfig {
    /// `transient_local` (latched, REP 2003: a path published before the node started still
    /// arrives) or `volatile`, for planners that publish it volatile: DDS never matches a
    /// volatile writer with a transient-local reader.
    pub durability: String,
}

impl Default for PathQosConfig {
    fn default() -> Self {
        Self { durability: "transient_local".into() }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TopicQosConfig {
    /// `reliable` or `best_effort`; a best-effort scanner driver needs `best_effort` here.
    pub reliability: String,
    /// History depth of the reader.
    pub depth: u32,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DdsConfig {
    /// Requested SO_RCVBUF of the DDS sockets. Scans are several MB: a small buffer loses
    /// fragments and the scan never arrives (Linux caps this at net.core.rmem_max).
    pub socket_receive_buffer: u64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WorkerConfig {
    /// Scans waiting for the worker; when full one is dropped, as `queue_policy` says.
    pub queue_length: u32,
    /// `latest`: drop the oldest waiting scan for the new one; `oldest`: drop the new one.
    pub queue_policy: QueuePolicy,
    /// Publish the deviation map image (several MB per scan).
    pub publish_deviation_map: bool,
    /// Publish `~/face_points` (20 bytes per point kept on the face: 100 MB for 5 M points).
    pub publish_face_points: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlanConfig {
    /// Path poses closer than this in z belong to one layer.
    pub layer_z_tolerance: f64,
    /// What a layer's z on the path is. ROS does not say, and cells differ (nozzle tip at the
    /// layer top, layer centre, a tool centre point above the material): `auto` (the offset to
    /// the layer tops is estimated from each scan and reported), `top`, `centre` (half a layer
    /// below the top), or the offset in metres (path z minus layer top, e.g. `0.1`).
    pub z_reference: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct QualityConfig {
    /// |measured - planned| layer thickness above which a layer is flagged.
    pub thickness_tolerance: f64,
    /// |measured - planned| interlayer height above which a layer is flagged.
    pub height_tolerance: f64,
    /// |mean deviation| from the design above which a layer is flagged.
    pub deviation_tolerance: f64,
    /// A layer is flagged when measured less than this fraction as densely as the whole map.
    pub min_coverage: f64,
    /// 95th-percentile deviation (material proud of the design) above which a layer bulges.
    pub bulge_tolerance: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DiagnosticsConfig {
    /// Processing time (seconds, receive to publish) above which diagnostics warn.
    pub max_processing_time: f64,
    /// Seconds without a scan (since the last one arrived, or since start-up) after which the
    /// 1 s diagnostics status warns; 0 = off.
    pub max_scan_age: f64,
}

impl Default for TopicQosConfig {
    fn default() -> Self {
        Self { reliability: "reliable".into(), depth: 2 }
    }
}

impl Default for DdsConfig {
    fn default() -> Self {
        Self { socket_receive_buffer: 32 * 1024 * 1024 }
    }
}

/// A scan whose transform or printing path has not arrived yet is held, not failed: scanner
/// drivers often start before the tf publisher or the path planner (tf2's message filter does
/// the same).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WaitingConfig {
    /// Seconds a scan is held; then it fails, naming what is missing. 0 = fail at once.
    pub timeout: f64,
    /// Scans held at once (each is a whole cloud in memory); beyond it the oldest fails.
    pub max_scans: u32,
}

impl Default for WaitingConfig {
    fn default() -> Self {
        // Start-up order in a cell settles within seconds; TLS scans are minutes apart, so 30 s
        // loses no scan to a slow start, and two held scans bound the memory held.
        Self { timeout: 30.0, max_scans: 2 }
    }
}

impl Default for WorkerConfig {
    fn default() -> Self {
        Self {
            queue_length: 1,
            queue_policy: QueuePolicy::Latest,
            publish_deviation_map: true,
            publish_face_points: true,
        }
    }
}

impl Default for PlanConfig {
    fn default() -> Self {
        Self { layer_z_tolerance: 0.005, z_reference: "auto".into() }
    }
}

impl PlanConfig {
    /// The path's z reference (auto when the name is not one: `Config::validate` refuses those).
    pub fn reference(&self) -> crate::core::plan::ZReference {
        crate::core::plan::ZReference::from_config(&self.z_reference).unwrap_or(crate::core::plan::ZReference::Auto)
    }
}

impl Default for QualityConfig {
    fn default() -> Self {
        Self {
            thickness_tolerance: 0.005,
            height_tolerance: 0.005,
            deviation_tolerance: 0.01,
            min_coverage: 0.5,
            bulge_tolerance: 0.015,
        }
    }
}

impl Default for DiagnosticsConfig {
    fn default() -> Self {
        // Off: how far apart scans are is the print's business (a TLS scan per layer can be
        // minutes to an hour apart), so no default fits every cell without false warnings.
        Self { max_processing_time: 1.0, max_scan_age: 0.0 }
    }
}

/// Checks one parameter; keeps `validate` a flat list of rules.
fn check(ok: bool, name: &'static str, value: impl ToString, reason: &'static str) -> Result<(), ConfigError> {
    if ok {
        Ok(())
    } else {
        Err(ConfigError::Invalid { name, value: value.to_string(), reason })
    }
}

impl Config {
    /// Rejects values that would make a stage meaningless, naming the parameter.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let c = self;
        check(
            matches!(c.qos.scan.reliability.as_str(), "reliable" | "best_effort"),
            "qos.scan.reliability",
            &c.qos.scan.reliability,
            "must be reliable or best_effort",
        )?;
        check(c.qos.scan.depth >= 1, "qos.scan.depth", c.qos.scan.depth, "must be >= 1")?;
        check(
            matches!(c.qos.path.durability.as_str(), "transient_local" | "volatile"),
            "qos.path.durability",
            &c.qos.path.durability,
            "must be transient_local or volatile",
        )?;
        check(c.worker.queue_length >= 1, "worker.queue_length", c.worker.queue_length, "must be >= 1")?;
        let t = c.waiting.timeout;
        check(t >= 0.0 && t.is_finite(), "waiting.timeout", t, "must be >= 0 seconds")?;
        check(c.waiting.max_scans >= 1, "waiting.max_scans", c.waiting.max_scans, "must be >= 1")?;
        let age = c.diagnostics.max_scan_age;
        check(age >= 0.0 && age.is_finite(), "diagnostics.max_scan_age", age, "must be >= 0 seconds (0 = off)")?;
        for (name, v) in [
            ("plan.layer_z_tolerance", c.plan.layer_z_tolerance),
            ("quality.thickness_tolerance", c.quality.thickness_tolerance),
            ("quality.height_tolerance", c.quality.height_tolerance),
            ("quality.deviation_tolerance", c.quality.deviation_tolerance),
            ("diagnostics.max_processing_time", c.diagnostics.max_processing_time),
        ] {
            check(v > 0.0 && v.is_finite(), name, v, "must be > 0")?;
        }
        check(
            crate::core::plan::ZReference::from_config(&c.plan.z_reference).is_some(),
            "plan.z_reference",
            format!("{:?}", c.plan.z_reference),
            "must be auto, top, centre, or the path's z minus the layer top in metres (e.g. 0.1)",
        )?;
        check(
            (0.0..=1.0).contains(&c.quality.min_coverage),
            "quality.min_coverage",
            c.quality.min_coverage,
            "must be in [0, 1]",
        )?;
        let p = &c.profile;
        check(p.band_width > 0.0 && p.band_width.is_finite(), "profile.band_width", p.band_width, "must be > 0")?;
        check(
            !p.groove_scales.is_empty() && p.groove_scales.iter().all(|s| *s > 0.0 && s.is_finite()),
            "profile.groove_scales",
            format!("{:?}", p.groove_scales),
            "must be a non-empty list of lengths > 0",
        )?;
        check(p.search > 0.0 && p.search < 1.0, "profile.search", p.search, "must be in (0, 1)")?;
        check(p.prior_sigma > 0.0 && p.prior_sigma.is_finite(), "profile.prior_sigma", p.prior_sigma, "must be > 0")?;
        check(
            p.track > 0.0 && p.track < 0.5,
            "profile.track",
            p.track,
            "must be in (0, 0.5): windows must not reach the neighbours",
        )?;
        check(p.smoothness >= 0.0 && p.smoothness.is_finite(), "profile.smoothness", p.smoothness, "must be >= 0")?;
        check((0.0..=1.0).contains(&p.fade_fraction), "profile.fade_fraction", p.fade_fraction, "must be in [0, 1]")?;
        check(p.min_fade_length >= 0.0, "profile.min_fade_length", p.min_fade_length, "must be >= 0")?;
        check(p.end_margin >= 0.0, "profile.end_margin", p.end_margin, "must be >= 0")?;
        check(p.min_strength >= 0.0, "profile.min_strength", p.min_strength, "must be >= 0")?;
        check(c.lines.min_gap_length > 0.0, "lines.min_gap_length", c.lines.min_gap_length, "must be > 0")?;
        check(c.quality.bulge_tolerance > 0.0, "quality.bulge_tolerance", c.quality.bulge_tolerance, "must be > 0")?;
        let r = &c.registration;
        check(r.bed_min_points >= 3, "registration.bed_min_points", r.bed_min_points, "must be >= 3")?;
        check(r.bed_band > 0.0, "registration.bed_band", r.bed_band, "must be > 0")?;
        check(r.bed_radius > r.bed_margin, "registration.bed_radius", r.bed_radius, "must exceed bed_margin")?;
        check(r.max_tilt_deg >= 0.0, "registration.max_tilt_deg", r.max_tilt_deg, "must be >= 0")?;
        check(r.max_offset >= 0.0, "registration.max_offset", r.max_offset, "must be >= 0")?;
        check(c.c2m.max_distance > 0.0, "c2m.max_distance", c.c2m.max_distance, "must be > 0")?;
        check(
            c.raster.pixel_size > 1e-5 && c.raster.pixel_size <= 0.05,
            "raster.pixel_size",
            c.raster.pixel_size,
            "must be in (0.01 mm, 50 mm]",
        )?;
        check(
            c.raster.max_fill_distance >= 0.0,
            "raster.max_fill_distance",
            c.raster.max_fill_distance,
            "must be >= 0",
        )?;
        check(
            (0.0..=2.0).contains(&c.raster.pixel_spacing_fraction),
            "raster.pixel_spacing_fraction",
            c.raster.pixel_spacing_fraction,
            "must be in [0, 2] (0 keeps raster.pixel_size)",
        )?;
        check(
            (0.0..=1.0).contains(&c.raster.min_row_coverage),
            "raster.min_row_coverage",
            c.raster.min_row_coverage,
            "must be in [0, 1]",
        )?;
        check(c.denoise.sigma_space >= 0.0, "denoise.sigma_space", c.denoise.sigma_space, "must be >= 0")?;
        check(c.denoise.sigma_range > 0.0, "denoise.sigma_range", c.denoise.sigma_range, "must be > 0")?;
        check(c.edges.canny_low > 0.0, "edges.canny_low", c.edges.canny_low, "must be > 0")?;
        check(
            c.edges.canny_high >= c.edges.canny_low,
            "edges.canny_high",
            c.edges.canny_high,
            "must be >= edges.canny_low",
        )?;
        check(c.edges.opening_length >= 1, "edges.opening_length", c.edges.opening_length, "must be >= 1")?;
        check(c.lines.msac_threshold > 0.0, "lines.msac_threshold", c.lines.msac_threshold, "must be > 0")?;
        check(c.lines.msac_iterations >= 1, "lines.msac_iterations", c.lines.msac_iterations, "must be >= 1")?;
        check(
            (0.0..=1.0).contains(&c.lines.min_inlier_fraction),
            "lines.min_inlier_fraction",
            c.lines.min_inlier_fraction,
            "must be in [0, 1]",
        )?;
        let pose = &c.frames.static_scanner_pose;
        check(
            pose.is_empty() || pose.len() == 7,
            "frames.static_scanner_pose",
            format!("{pose:?}"),
            "must be empty or [x, y, z, qx, qy, qz, qw]",
        )?;
        let at = &c.frames.viewpoint;
        check(
            at.is_empty() || (at.len() == 3 && at.iter().all(|v| v.is_finite())),
            "frames.viewpoint",
            format!("{at:?}"),
            "must be empty or [x, y, z] (finite, metres, design frame)",
        )?;
        Ok(())
    }

    /// Reads a ROS 2 params file: the section of `node` (also `/node` or `/**`), its
    /// `ros__parameters`, nested as this struct. Unknown keys are errors, so typos surface.
    pub fn from_ros_params_yaml(text: &str, path: &str, node: &str) -> Result<Self, ConfigError> {
        Self::from_ros_params_files(&[(path, text)], node, &format!("/{node}"))
    }

    /// Merges params files in order, each by its `/**`, `node` and fully qualified `fqn`
    /// sections (later sections override earlier ones), then validates the result. Every file
    /// must have one of these sections.
    pub fn from_ros_params_files(files: &[(&str, &str)], node: &str, fqn: &str) -> Result<Self, ConfigError> {
        let mut merged = serde_norway::Value::Mapping(Default::default());
        for (path, text) in files {
            let parse_err =
                |e: serde_norway::Error| ConfigError::Parse { path: path.to_string(), reason: e.to_string() };
            let doc: serde_norway::Value = serde_norway::from_str(text).map_err(parse_err)?;
            let mut found = false;
            // Wildcard sections first, so that a node's own section overrides them.
            for key in ["/**", node, fqn] {
                if let Some(params) = doc.get(key).and_then(|s| s.get("ros__parameters")) {
                    merge(&mut merged, params.clone());
                    found = true;
                }
            }
            if !found {
                return Err(ConfigError::NoNodeSection { path: path.to_string(), node: node.to_string() });
            }
        }
        let path = files.iter().map(|f| f.0).collect::<Vec<_>>().join(", ");
        let config: Config =
            serde_norway::from_value(merged).map_err(|e| ConfigError::Parse { path, reason: e.to_string() })?;
        config.validate()?;
        Ok(config)
    }

    /// Applies `name:=value` overrides (`--ros-args -p`), value in YAML syntax.
    pub fn with_overrides(&self, overrides: &[String]) -> Result<Self, ConfigError> {
        let mut tree = serde_norway::to_value(self)
            .map_err(|e| ConfigError::Parse { path: "<config>".into(), reason: e.to_string() })?;
        for item in overrides {
            let (name, value) = item.split_once(":=").ok_or_else(|| ConfigError::BadOverride(item.clone()))?;
            let value: serde_norway::Value =
                serde_norway::from_str(value).map_err(|_| ConfigError::BadOverride(item.clone()))?;
            let mut node = &mut tree;
            let parts: Vec<&str> = name.split('.').collect();
            for (i, part) in parts.iter().enumerate() {
                let map = node.as_mapping_mut().ok_or_else(|| ConfigError::BadOverride(item.clone()))?;
                let key = serde_norway::Value::String((*part).to_string());
                if !map.contains_key(&key) {
                    return Err(ConfigError::Parse {
                        path: "--ros-args -p".into(),
                        reason: format!("unknown parameter {name}"),
                    });
                }
                if i + 1 == parts.len() {
                    map.insert(key, value.clone());
                    break;
                }
                node = map.get_mut(&key).ok_or_else(|| ConfigError::BadOverride(item.clone()))?;
            }
        }
        let config: Config = serde_norway::from_value(tree)
            .map_err(|e| ConfigError::Parse { path: "--ros-args -p".into(), reason: e.to_string() })?;
        config.validate()?;
        Ok(config)
    }

    /// Every effective parameter as `(dotted name, value)`, sorted, for start-up logs and docs.
    pub fn flatten(&self) -> Vec<(String, String)> {
        self.leaves()
            .into_iter()
            .map(|(name, value)| {
                let text = serde_norway::to_string(&value).unwrap_or_default();
                (name, text.trim().to_string())
            })
            .collect()
    }

    /// Every parameter as `(dotted name, YAML value)`, sorted by name: the one walk of the
    /// parameter tree behind [`Config::flatten`] and the node's declared ROS parameters.
    pub fn leaves(&self) -> Vec<(String, serde_norway::Value)> {
        let mut out = Vec::new();
        if let Ok(tree) = serde_norway::to_value(self) {
            leaves_into("", tree, &mut out);
        }
        out.sort_by(|a, b| a.0.cmp(&b.0));
        out
    }

    /// Params files' texts (merged in order, see [`Config::from_ros_params_files`]; none gives
    /// the defaults), then `name:=value` overrides: what `--params-file ... -p ...` means.
    pub fn from_ros_params(
        files: &[(&str, &str)],
        overrides: &[String],
        node: &str,
        fqn: &str,
    ) -> Result<Self, ConfigError> {
        let config =
            if files.is_empty() { Config::default() } else { Config::from_ros_params_files(files, node, fqn)? };
        if overrides.is_empty() {
            Ok(config)
        } else {
            config.with_overrides(overrides)
        }
    }
}

fn merge(into: &mut serde_norway::Value, from: serde_norway::Value) {
    match (into, from) {
        (serde_norway::Value::Mapping(a), serde_norway::Value::Mapping(b)) => {
            for (k, v) in b {
                match a.get_mut(&k) {
                    Some(existing) => merge(existing, v),
                    None => {
                        a.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

fn leaves_into(prefix: &str, value: serde_norway::Value, out: &mut Vec<(String, serde_norway::Value)>) {
    if let serde_norway::Value::Mapping(map) = value {
        for (k, v) in map {
            let key = k.as_str().unwrap_or_default();
            let name = if prefix.is_empty() { key.to_string() } else { format!("{prefix}.{key}") };
            leaves_into(&name, v, out);
        }
    } else {
        out.push((prefix.to_string(), value));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        Config::default().validate().expect("defaults valid");
    }

    #[test]
    fn ros_params_section_and_wildcard_merge() {
        let yaml = "/**:\n  ros__parameters:\n    raster:\n      pixel_size: 0.002\nfilament_qc:\n  ros__parameters:\n    c2m:\n      max_distance: 0.03\n";
        let c = Config::from_ros_params_yaml(yaml, "p.yaml", "filament_qc").expect("parse");
        assert_eq!(c.raster.pixel_size, 0.002);
        assert_eq!(c.c2m.max_distance, 0.03);
        assert_eq!(c.edges, EdgesConfig::default());
    }

    #[test]
    fn unknown_key_is_an_error_naming_it() {
        let yaml = "filament_qc:\n  ros__parameters:\n    raster:\n      pixle_size: 0.002\n";
        let err = Config::from_ros_params_yaml(yaml, "p.yaml", "filament_qc").expect_err("typo");
        assert!(err.to_string().contains("pixle_size"), "{err}");
    }

    #[test]
    fn missing_section_is_an_error() {
        let err = Config::from_ros_params_yaml("other:\n  ros__parameters: {}\n", "p.yaml", "filament_qc")
            .expect_err("no section");
        assert!(matches!(err, ConfigError::NoNodeSection { .. }));
    }

    #[test]
    fn overrides_apply_dotted_names_and_validate() {
        let c = Config::default().with_overrides(&["raster.pixel_size:=0.0015".into()]).expect("override");
        assert_eq!(c.raster.pixel_size, 0.0015);
        assert!(Config::default().with_overrides(&["raster.pixel_size:=-1".into()]).is_err());
        assert!(Config::default().with_overrides(&["raster.nope:=1".into()]).is_err());
        for bad in ["profile.track:=1e30", "profile.search:=1.5", "profile.prior_sigma:=0", "profile.groove_scales:=[]"]
        {
            let err = Config::default().with_overrides(&[bad.into()]).expect_err(bad);
            assert!(err.to_string().contains(bad.split(':').next().unwrap_or_default()), "{err}");
        }
        assert!(Config::default().with_overrides(&["raster.pixel_size=1".into()]).is_err());
    }

    #[test]
    fn max_scan_age_is_off_by_default_and_refuses_negative() {
        assert_eq!(Config::default().diagnostics.max_scan_age, 0.0);
        let c = Config::default().with_overrides(&["diagnostics.max_scan_age:=600.0".into()]).expect("600 s");
        assert_eq!(c.diagnostics.max_scan_age, 600.0);
        let err = Config::default().with_overrides(&["diagnostics.max_scan_age:=-1.0".into()]).expect_err("negative");
        assert!(err.to_string().contains("diagnostics.max_scan_age"), "{err}");
    }

    #[test]
    fn a_viewpoint_is_three_numbers_and_stands_in_for_the_scan_frame_origin() {
        let pose = crate::core::geometry::pose_from_tf([1.0, -3.0, 0.5], [0.0, 0.0, 0.0, 1.0]);
        assert_eq!(Config::default().frames.scanner_position(&pose), [1.0, -3.0, 0.5]);
        let c = Config::default().with_overrides(&["frames.viewpoint:=[0.5, -4.0, 1.2]".into()]).expect("three");
        assert_eq!(c.frames.scanner_position(&pose), [0.5, -4.0, 1.2]);
        let err = Config::default().with_overrides(&["frames.viewpoint:=[0.5, -4.0]".into()]).expect_err("two");
        assert!(err.to_string().contains("frames.viewpoint"), "{err}");
    }

    #[test]
    fn flatten_lists_every_leaf() {
        let flat = Config::default().flatten();
        assert!(flat.iter().any(|(k, v)| k == "raster.pixel_size" && v == "0.001"));
        assert!(flat.iter().any(|(k, _)| k == "method"));
    }
}
