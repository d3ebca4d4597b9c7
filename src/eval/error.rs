//! Labels, detections or annotation files that cannot be evaluated.

use thiserror::Error;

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
