//! The `filaments.json` document (schema `filament-qc/filaments/v1`). Ground-truth labels use
//! the same document, so evaluation reads detections and labels with one parser.
//! [`DocumentWriter`] writes one scan at a time, so a replay need not hold the whole document.

use crate::core::geometry::Face;
use crate::core::pipeline::model::{FilamentFlag, FilamentMeasures};
use crate::core::pipeline::{Filament, ScanResult};
use serde::{Deserialize, Serialize};

pub const FILAMENTS_SCHEMA: &str = "filament-qc/filaments/v1";

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FilamentsDocument {
    pub schema: String,
    pub scans: Vec<ScanFilaments>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScanFilaments {
    /// Header stamp of the scan: sec * 1e9 + nanosec.
    pub stamp_ns: i64,
    pub frame_id: String,
    pub face: FaceFrame,
    pub filaments: Vec<FilamentRecord>,
    /// Planned layers below the material top for which no filament was found.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub missing_layers: Vec<u32>,
    /// Estimated height of the printing path's z above the layer top (metres), when the
    /// detector estimates it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path_z_offset: Option<f64>,
}

/// Places face coordinates in the design frame: (u, v) -> origin + u * u_axis + v * v_axis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FaceFrame {
    pub origin: [f64; 3],
    pub u_axis: [f64; 3],
    pub v_axis: [f64; 3],
    /// Face extent in metres (u, v); optional for labels made elsewhere.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size: Option<[f64; 2]>,
}

impl From<&Face> for FaceFrame {
    fn from(f: &Face) -> Self {
        let frame = f.frame_at_start();
        Self { origin: frame.origin, u_axis: frame.u_axis, v_axis: frame.v_axis, size: Some([f.width, f.height]) }
    }
}

/// One filament: the region between its lower and upper boundary polylines ([u, v] metres, u
/// increasing). Measures are optional so that label files need only the geometry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FilamentRecord {
    pub index: u32,
    pub lower: Vec<[f64; 2]>,
    pub upper: Vec<[f64; 2]>,
    /// 1-sigma uncertainty (metres) of each point of `lower` / `upper`, when estimated.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub lower_sigma: Vec<f64>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub upper_sigma: Vec<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub measures: Option<FilamentMeasures>,
    /// How much of the filament's two edges was seen rather than bridged (0..1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub confidence: Option<f64>,
    /// 1-based planned layer this filament was matched to.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub planned_layer: Option<u32>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub flags: Vec<FilamentFlag>,
}

impl FilamentsDocument {
    pub fn new(scans: Vec<ScanFilaments>) -> Self {
        Self { schema: FILAMENTS_SCHEMA.to_string(), scans }
    }

    /// A filaments.json document (detections or labels) from its file.
    pub fn read(path: &std::path::Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        serde_json::from_str(&text).map_err(|e| format!("{} is not a filaments.json document: {e}", path.display()))
    }
}

/// Writes a [`FilamentsDocument`] scan by scan, byte for byte as `serde_json::to_string_pretty`
/// writes the whole document (plus a final newline): a replay of thousands of scans then holds
/// one scan's filaments, not all of them (about 70 kB each), and the file is the same one the
/// schema, the golden tests and other tools read. Pretty JSON escapes every newline inside a
/// string, so indenting a scan's own pretty text line by line nests it exactly as serde would.
pub struct DocumentWriter<W: std::io::Write> {
    out: W,
    scans: usize,
}

impl<W: std::io::Write> DocumentWriter<W> {
    /// Writes the head of the document: its schema and the opening of `scans`.
    pub fn new(mut out: W) -> std::io::Result<Self> {
        let schema = serde_json::to_string(FILAMENTS_SCHEMA).map_err(std::io::Error::other)?;
        write!(out, "{{\n  \"schema\": {schema},\n  \"scans\": [")?;
        Ok(Self { out, scans: 0 })
    }

    /// Appends one scan.
    pub fn scan(&mut self, scan: &ScanFilaments) -> std::io::Result<()> {
        let text = serde_json::to_string_pretty(scan).map_err(std::io::Error::other)?;
        self.out.write_all(if self.scans == 0 { b"\n" } else { b",\n" })?;
        for (i, line) in text.lines().enumerate() {
            if i > 0 {
                self.out.write_all(b"\n")?;
            }
            self.out.write_all(b"    ")?;
            self.out.write_all(line.as_bytes())?;
        }
        self.scans += 1;
        Ok(())
    }

    /// Closes `scans` and the document; returns the writer, flushed.
    pub fn finish(mut self) -> std::io::Result<W> {
        self.out.write_all(if self.scans == 0 { b"]\n}\n" } else { b"\n  ]\n}\n" })?;
        self.out.flush()?;
        Ok(self.out)
    }
}

impl FilamentRecord {
    /// A filament with geometry only (labels, evaluation).
    pub fn geometry(index: u32, lower: Vec<[f64; 2]>, upper: Vec<[f64; 2]>) -> Self {
        Self {
            index,
            lower,
            upper,
            lower_sigma: Vec::new(),
            upper_sigma: Vec::new(),
            measures: None,
            confidence: None,
            planned_layer: None,
            flags: Vec::new(),
        }
    }

    pub fn from_filament(f: &Filament) -> Self {
        Self {
            index: f.index,
            lower: f.lower.clone(),
            upper: f.upper.clone(),
            lower_sigma: f.lower_sigma.clone(),
            upper_sigma: f.upper_sigma.clone(),
            measures: Some(f.measures.clone()),
            confidence: Some(f.confidence),
            planned_layer: Some(f.planned_layer),
            flags: f.flags.clone(),
        }
    }
}

impl ScanFilaments {
    /// The filaments of one processed scan, in the design frame `frame_id`.
    pub fn from_result(stamp_ns: i64, frame_id: &str, result: &ScanResult) -> Self {
        Self {
            stamp_ns,
            frame_id: frame_id.to_string(),
            face: FaceFrame::from(&result.face),
            filaments: result.filaments.iter().map(FilamentRecord::from_filament).collect(),
            missing_layers: result.quality.missing_layers(),
            path_z_offset: Some(result.path_z_offset),
        }
    }
}

/// A fixed-width text table of a scan's filaments, for people at a terminal.
pub fn filament_table(scan: &ScanFilaments) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:>3} {:>9} {:>27} {:>27} {:>6}",
        "#", "centre", "thickness mean/min/max", "deviation mean/min/max", "cover"
    );
    let _ = writeln!(out, "{:>3} {:>9} {:>27} {:>27} {:>6}", "", "mm", "mm", "mm", "%");
    for f in &scan.filaments {
        match &f.measures {
            Some(m) => {
                let _ = writeln!(
                    out,
                    "{:>3} {:>9.1} {:>9.1}{:>9.1}{:>9.1} {:>9.1}{:>9.1}{:>9.1} {:>6.0}",
                    f.index,
                    m.mean_height * 1e3,
                    m.mean_thickness * 1e3,
                    m.min_thickness * 1e3,
                    m.max_thickness * 1e3,
                    m.deviation_mean * 1e3,
                    m.deviation_min * 1e3,
                    m.deviation_max * 1e3,
                    m.coverage * 100.0
                );
            }
            None => {
                let _ = writeln!(out, "{:>3} (no measures)", f.index);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scan(stamp_ns: i64, filaments: u32) -> ScanFilaments {
        let record = |i: u32| {
            let mut f = FilamentRecord::geometry(i, vec![[0.0, 0.01 * i as f64], [0.5, 0.011]], vec![[0.0, 0.02]]);
            f.upper_sigma = vec![1e-4];
            f.confidence = Some(0.75);
            f.planned_layer = Some(i + 1);
            f
        };
        ScanFilaments {
            stamp_ns,
            frame_id: "wall \"A\"\n".into(),
            face: FaceFrame {
                origin: [0.0, -1.5, f64::NAN],
                u_axis: [1.0, 0.0, 0.0],
                v_axis: [0.0, 0.0, 1.0],
                size: None,
            },
            filaments: (0..filaments).map(record).collect(),
            missing_layers: if filaments == 0 { vec![1, 2] } else { Vec::new() },
            path_z_offset: (filaments > 1).then_some(0.002),
        }
    }

    fn streamed(doc: &FilamentsDocument) -> String {
        let mut w = DocumentWriter::new(Vec::new()).expect("head");
        for s in &doc.scans {
            w.scan(s).expect("scan");
        }
        String::from_utf8(w.finish().expect("finish")).expect("utf-8")
    }

    #[test]
    fn the_streamed_document_is_the_pretty_document_byte_for_byte() {
        for scans in [vec![], vec![scan(1, 0)], vec![scan(1, 2), scan(-5, 0), scan(i64::MAX, 1)]] {
            let doc = FilamentsDocument::new(scans);
            let whole = serde_json::to_string_pretty(&doc).expect("json") + "\n";
            assert_eq!(streamed(&doc), whole);
        }
    }
}
