//! Files the replay writes: filaments.json and the deviation-map PNGs with interlayer lines.

use crate::core::pipeline::ScanResult;
use crate::document::FilamentsDocument;
use crate::render;
use crate::replay::ReplayError;
use std::path::Path;

/// Colour range of the deviation PNG: +-15 mm saturates.
const PNG_RANGE: f64 = 0.015;

fn write_err(path: &Path) -> impl FnOnce(std::io::Error) -> ReplayError + '_ {
    move |source| ReplayError::Write { path: path.display().to_string(), source }
}

pub fn write_json(path: &Path, document: &FilamentsDocument) -> Result<(), ReplayError> {
    let text = serde_json::to_string_pretty(document)
        .map_err(|e| std::io::Error::other(e.to_string()))
        .map_err(write_err(path))?;
    std::fs::write(path, text + "\n").map_err(write_err(path))
}

/// The paper's Figure 4/5 view: deviation map in colour, (paper method) edge pixels in grey,
/// interlayer lines in black, the top of the material in green.
pub fn write_deviation_png(path: &Path, result: &ScanResult) -> Result<(), ReplayError> {
    let mut img = render::render_deviation(&result.map, PNG_RANGE);
    // The paper method's opened Canny edges, as in its Figure 4a.
    if let Some(edges) = &result.edges {
        render::overlay_edges(&mut img, edges, [90, 90, 90]);
    }
    for line in &result.lines {
        render::draw_polyline(&mut img, &result.map, &line.polyline, [0, 0, 0]);
    }
    if let Some(top) = result.filaments.last() {
        render::draw_polyline(&mut img, &result.map, &top.upper, [0, 160, 0]);
    }
    img.save(path).map_err(|e| std::io::Error::other(e.to_string())).map_err(write_err(path))
}
