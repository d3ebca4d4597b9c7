//! Typed errors. Each variant carries the offending values so that a log line alone is enough
//! to see what was wrong with a scan, a recording, a design file or a parameter.

use thiserror::Error;

/// A `sensor_msgs/PointCloud2` that cannot be decoded into points.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum CloudError {
    #[error("PointCloud2 has no field named {0:?} (fields: {1})")]
    MissingField(&'static str, String),
    #[error("PointCloud2 field {name:?} has datatype {datatype}, which is not a number type (1..=8)")]
    BadDatatype { name: String, datatype: u8 },
    #[error("PointCloud2 field {name:?} at offset {offset} with size {size} does not fit in point_step {point_step}")]
    FieldOutOfPoint { name: String, offset: u32, size: u32, point_step: u32 },
    #[error("PointCloud2 row_step {row_step} is smaller than width {width} x point_step {point_step}")]
    RowStepTooSmall { row_step: u32, width: u32, point_step: u32 },
    /// The data is not exactly height x row_step bytes: the layout does not describe it (too
    /// short cannot be decoded; too long means the sizes are wrong, e.g. width and height swapped).
    #[error("PointCloud2 data has {actual} bytes, but height {height} x row_step {row_step} is {expected}: the layout does not describe the data")]
    DataLength { actual: usize, expected: usize, height: u32, row_step: u32 },
    #[error("PointCloud2 point_step is 0")]
    ZeroPointStep,
    #[error("PointCloud2 has no points (width {width} x height {height})")]
    Empty { width: u32, height: u32 },
    /// Every point was dropped while decoding.
    #[error("PointCloud2 has no usable point: of its {declared} points, {non_finite} have a NaN or infinite coordinate and {no_return} are (0, 0, 0) no-return points")]
    NoUsablePoints { declared: usize, non_finite: usize, no_return: usize },
}

/// A design model file that cannot be used.
#[derive(Debug, Error)]
pub enum DesignError {
    #[error("cannot read design model {path}: {source} (give the file with --design or design.path)")]
    Io { path: String, source: std::io::Error },
    #[error("design model {what}: unknown format (expected .stl, .obj or .ply)")]
    UnknownFormat { what: String },
    #[error("design model is not valid {format}: {reason}")]
    Parse { format: &'static str, reason: String },
    #[error("design model has no triangles")]
    Empty,
    #[error("design model is degenerate: {0}")]
    Degenerate(String),
    #[error("design model spans {extent_m:.1} m; units must be metres (did you export millimetres?)")]
    NotMetres { extent_m: f64 },
    /// A wall a few millimetres across at most: scaled down, or exported in kilometres.
    #[error("design model spans {extent_mm:.3} mm, less than {min_mm:.0} mm; units must be metres (was it scaled by 0.001 or exported in kilometres?)")]
    TooSmall { extent_mm: f64, min_mm: f64 },
    #[error("design model is not watertight: {open_edges} open and {nonmanifold_edges} non-manifold edges (one at {example:?}); inside and outside need a closed surface: close the mesh where it is exported (design.path)")]
    NotWatertight { open_edges: usize, nonmanifold_edges: usize, example: [f64; 3] },
    #[error("design model is not consistently oriented: {conflicting_edges} edges are shared by triangles winding the same way (one at {example:?})")]
    NotOriented { conflicting_edges: usize, example: [f64; 3] },
    #[error("no near-vertical face of the design model faces the scanner at {scanner:?} (design frame): check the design model (--design or design.path) and the scanner pose (the transform from the scan's frame to frames.design, or frames.static_scanner_pose); a registered or merged cloud, whose frame is not where the scanner stood, needs frames.viewpoint")]
    NoFaceTowardsScanner { scanner: [f64; 3] },
}

/// A parameter file or override that cannot be applied.
#[derive(Debug, Error)]
pub enum ConfigError {
    #[error("cannot read params file {path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("params file {path} is not valid: {reason}")]
    Parse { path: String, reason: String },
    #[error("params file {path} has no `{node}: ros__parameters:` (or `/**:`) section")]
    NoNodeSection { path: String, node: String },
    #[error("parameter override {0:?} is not of the form name:=value")]
    BadOverride(String),
    #[error("parameter {name} = {value}: {reason}")]
    Invalid { name: &'static str, value: String, reason: &'static str },
}

/// A scan the pipeline cannot turn into filaments.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum PipelineError {
    #[error("scan has no finite points")]
    NoFinitePoints,
    #[error("only {kept} of {total} points lie within {max_distance_mm:.0} mm (c2m.max_distance) of the scanned face; is the scanner pose right (the transform to the design frame, or frames.static_scanner_pose)?")]
    TooFewFacePoints { kept: usize, total: usize, max_distance_mm: f64 },
    /// Most points are on the face, but too few of them: the scan is far too sparse.
    #[error("only {kept} points on the scanned face ({width:.2} x {height:.2} m, about one every {spacing_mm:.0} mm), at least {needed} needed: the scan is too sparse to resolve layers; scan at a finer angular resolution or from closer")]
    SparseFace { kept: usize, needed: usize, width: f64, height: f64, spacing_mm: f64 },
    #[error("the deviation map would be {width}x{height} pixels; pixel size {pixel_size_mm} mm is too small for a {face_w:.2}x{face_h:.2} m face")]
    RasterTooLarge { width: usize, height: usize, pixel_size_mm: f64, face_w: f64, face_h: f64 },
    #[error("no printed material found on the face")]
    NoMaterial,
    #[error("print plan has no layers: no pose of the printing path is above the bed (finite z > 0)")]
    EmptyPlan,
    /// No planar face of the design model faces the scanner: the pose is wrong, or the model.
    #[error("{0}")]
    NoScannedFace(String),
}
