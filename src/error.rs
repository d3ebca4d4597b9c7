//! Typed errors. Each variant carries the offending values so that a log line alone is enough
//! to see what was wrong with a scan, a recording, a design file or a parameter.

use thiserror::Error;

/// A `sensor_msgs/PointCloud2` that cannot be decoded into points.
#[derive(Debug, Error, PartialEq)]
pub enum CloudError {
    #[error("PointCloud2 has no field named {0:?} (fields: {1})")]
    MissingField(&'static str, String),
    #[error("PointCloud2 field {name:?} has datatype {datatype}, which is not a number type (1..=8)")]
    BadDatatype { name: String, datatype: u8 },
    #[error("PointCloud2 field {name:?} at offset {offset} with size {size} does not fit in point_step {point_step}")]
    FieldOutOfPoint { name: String, offset: u32, size: u32, point_step: u32 },
    #[error("PointCloud2 row_step {row_step} is smaller than width {width} x point_step {point_step}")]
    RowStepTooSmall { row_step: u32, width: u32, point_step: u32 },
    #[error("PointCloud2 data has {actual} bytes, but height {height} x row_step {row_step} needs {expected}")]
    DataLength { actual: usize, expected: usize, height: u32, row_step: u32 },
    #[error("PointCloud2 point_step is 0")]
    ZeroPointStep,
}

/// A CDR payload (one ROS 2 serialized message) that cannot be decoded or encoded.
#[derive(Debug, Error, PartialEq)]
pub enum CdrError {
    #[error("CDR payload has {len} bytes, fewer than the 4-byte encapsulation header")]
    TooShort { len: usize },
    #[error("CDR encapsulation {0:#04x} {1:#04x} is not plain CDR (00 00 big endian or 00 01 little endian)")]
    Encapsulation(u8, u8),
    #[error("CDR payload of {len} bytes does not decode: {reason}")]
    Decode { len: usize, reason: String },
    #[error("cannot encode as CDR: {0}")]
    Encode(String),
}

/// A design model file that cannot be used.
#[derive(Debug, Error)]
pub enum DesignError {
    #[error("cannot read design model {path}: {source}")]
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
    #[error("design model is not watertight: {open_edges} open and {nonmanifold_edges} non-manifold edges (one at {example:?}); inside and outside need a closed surface")]
    NotWatertight { open_edges: usize, nonmanifold_edges: usize, example: [f64; 3] },
    #[error("design model is not consistently oriented: {conflicting_edges} edges are shared by triangles winding the same way (one at {example:?})")]
    NotOriented { conflicting_edges: usize, example: [f64; 3] },
    #[error("no face of the design model looks at the scanner at {scanner:?}")]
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
#[derive(Debug, Error, PartialEq)]
pub enum PipelineError {
    #[error("scan has no finite points")]
    NoFinitePoints,
    #[error("only {kept} of {total} points lie within {max_distance_mm:.0} mm of the scanned face; is the scanner pose right?")]
    TooFewFacePoints { kept: usize, total: usize, max_distance_mm: f64 },
    #[error("the deviation map would be {width}x{height} pixels; pixel size {pixel_size_mm} mm is too small for a {face_w:.2}x{face_h:.2} m face")]
    RasterTooLarge { width: usize, height: usize, pixel_size_mm: f64, face_w: f64, face_h: f64 },
    #[error("no printed material found on the face")]
    NoMaterial,
    #[error("print plan has no layers")]
    EmptyPlan,
    #[error("design model: {0}")]
    NoScannedFace(String),
}

/// A recording that cannot be replayed as a whole (single bad messages are skipped, counted and
/// reported instead).
#[derive(Debug, Error)]
pub enum RecordingError {
    #[error("cannot read recording {path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("recording is not a readable MCAP file: {0}")]
    Mcap(String),
    #[error("recording has no messages on topic {topic} (topics present: {present})")]
    MissingTopic { topic: String, present: String },
    #[error("no transform from {child} to {parent} on {topic} and none in the params (frames seen: {seen})")]
    NoTransform { parent: String, child: String, topic: String, seen: String },
    #[error("message on {topic} at log time {log_time} is not a valid {type_name}: {reason}")]
    BadMessage { topic: String, log_time: u64, type_name: &'static str, reason: String },
    #[error("cannot write recording: {0}")]
    Write(String),
}

/// Why a replay could not run at all. Problems with single messages or scans are not errors:
/// they are counted in the replay report and the rest is processed.
#[derive(Debug, Error)]
pub enum ReplayError {
    #[error(transparent)]
    Recording(#[from] RecordingError),
    #[error(transparent)]
    Design(#[from] DesignError),
    #[error(transparent)]
    Pipeline(#[from] PipelineError),
    #[error("no design model: pass --design or set design.path in the params file")]
    NoDesign,
    #[error("cannot write {path}: {source}")]
    Write { path: String, source: std::io::Error },
}

/// Labels, detections or a CVAT annotation file that cannot be evaluated.
#[derive(Debug, Error, PartialEq)]
pub enum EvalError {
    #[error("CVAT annotations are not well-formed XML: {0}")]
    Xml(String),
    #[error("CVAT annotations have root element <{0}>, expected <annotations>")]
    NotCvat(String),
    #[error("CVAT <{element}> at line {line} has no {attribute:?} attribute")]
    MissingAttribute { element: &'static str, attribute: &'static str, line: u32 },
    #[error("CVAT <{element}> at line {line}: {attribute}={value:?} is not a {expected}")]
    BadValue { element: &'static str, attribute: &'static str, value: String, line: u32, expected: &'static str },
    #[error("CVAT <polygon> at line {line}: point {point:?} is not a finite x,y pair")]
    BadPoint { point: String, line: u32 },
    #[error("filament {index} has {count} vertices; a polygon needs at least 3")]
    TooFewVertices { index: u32, count: usize },
    #[error("filament {index} has a non-finite vertex {vertex:?}")]
    NonFiniteVertex { index: u32, vertex: [f64; 2] },
    #[error("evaluation parameter {name} = {value}: {reason}")]
    BadParameter { name: &'static str, value: f64, reason: &'static str },
    #[error("evaluation grid would be {cols}x{rows} cells of {cell_size_mm} mm (limit {limit} per side)")]
    GridTooLarge { cols: u64, rows: u64, cell_size_mm: f64, limit: u64 },
}

/// A simulation spec that cannot be simulated.
#[derive(Debug, Error, PartialEq)]
pub enum SimError {
    #[error("simulation parameter {name} = {value}: {reason}")]
    Invalid { name: &'static str, value: String, reason: &'static str },
}
