//! Filaments: the regions between consecutive interlayer lines, with per-filament measures.

use crate::pipeline::lines::InterlayerLine;
use crate::pipeline::raster::DeviationMap;
use crate::report::FilamentMeasures;

#[derive(Clone, Debug, PartialEq)]
pub struct Filament {
    /// 1-based, bottom first.
    pub index: u32,
    pub lower: Vec<[f64; 2]>,
    pub upper: Vec<[f64; 2]>,
    pub measures: FilamentMeasures,
}

pub fn between_lines(lines: &[InterlayerLine], map: &DeviationMap, material_top: f64, width: f64) -> Vec<Filament> {
    let _ = (lines, map, material_top, width);
    unimplemented!("filaments")
}
