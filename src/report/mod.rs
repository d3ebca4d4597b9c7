//! The inspection report, `DIR/report.html`: one self-contained page (pictures embedded as
//! data URIs, styles inline, no script, nothing fetched) that a print-cell engineer can mail to
//! someone without Foxglove. Per scan: the deviation figure with the detected boundaries, the
//! per-layer table, measured against planned heights along the wall, the warnings and, with
//! labels, the paper's Table 1 and Figure 6 views.
//!
//! It is written as the replay goes: each scan's section goes to a temporary file beside the
//! report and is dropped from memory; [`ReportWriter::finish`] puts the summary on top and
//! copies the sections after it. Memory stays flat however many scans there are.

pub mod html;

use crate::core::pipeline::quality::QualityReport;
use crate::core::pipeline::Filament;
use crate::eval::Evaluation;
use html::{data_uri, esc, mm, pct};
use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// One processed scan, as its section shows it.
pub struct ScanSection<'a> {
    /// 1-based position among the recording's scan messages.
    pub index: usize,
    pub stamp_ns: i64,
    pub figure_png: &'a [u8],
    pub heights_png: &'a [u8],
    pub quality: &'a QualityReport,
    pub filaments: &'a [Filament],
    pub warnings: &'a [String],
    pub points_kept: usize,
    pub evaluation: Option<EvalSection<'a>>,
}

/// A scan's evaluation against its labels, with the Figure 6 chart.
pub struct EvalSection<'a> {
    pub evaluation: &'a Evaluation,
    pub chart_png: &'a [u8],
}

/// What the report's head says about the whole run.
#[derive(Clone, Debug, Default)]
pub struct RunSummary {
    pub recording: String,
    pub design: String,
    pub method: String,
    pub scans_read: usize,
    pub processed: usize,
    pub failed: usize,
    pub skipped: usize,
    pub truncated: Option<String>,
    /// Problems of the run as a whole (skipped messages, truncation), one line each.
    pub notes: Vec<String>,
}

/// The report being written.
pub struct ReportWriter {
    path: PathBuf,
    /// Rows of the overview table, then the sections; both on disk until `finish`.
    rows: BufWriter<File>,
    sections: BufWriter<File>,
}

fn io_context(path: &Path) -> impl FnOnce(std::io::Error) -> std::io::Error + '_ {
    move |e| std::io::Error::new(e.kind(), format!("{}: {e}", path.display()))
}

impl ReportWriter {
    /// Starts a report at `path` (written by [`finish`](Self::finish)); the scratch files are
    /// anonymous temporary files in the same folder.
    pub fn create(path: &Path) -> std::io::Result<Self> {
        let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        let rows = tempfile::tempfile_in(dir).map_err(io_context(dir))?;
        let sections = tempfile::tempfile_in(dir).map_err(io_context(dir))?;
        Ok(Self { path: path.to_path_buf(), rows: BufWriter::new(rows), sections: BufWriter::new(sections) })
    }

    /// Adds one processed scan.
    pub fn scan(&mut self, s: &ScanSection<'_>) -> std::io::Result<()> {
        let q = s.quality;
        let flagged = q.layers.iter().filter(|l| !l.flags.is_empty()).count();
        let verdict = if s.warnings.is_empty() && flagged == 0 { "ok" } else { "warn" };
        let eval_cell = s.evaluation.as_ref().map_or_else(String::new, |e| {
            let sm = &e.evaluation.summary;
            format!("{}/{} detected, mean IoU {}", sm.detected, sm.labelled, html::opt(sm.mean_iou, 2))
        });
        writeln!(
            self.rows,
            "<tr class=\"{verdict}\"><td><a href=\"#scan-{i}\">{i}</a></td><td>{stamp}</td><td>{kept}</td>\
             <td>{found} / {planned}</td><td>{flagged}</td><td>{warnings}</td><td>{eval_cell}</td></tr>",
            i = s.index,
            stamp = s.stamp_ns,
            kept = s.points_kept,
            found = q.measured_layers,
            planned = q.planned_layers,
            warnings = s.warnings.len(),
        )?;
        self.sections.write_all(section_html(s).as_bytes())
    }

    /// Adds a scan that could not be processed.
    pub fn failed(&mut self, index: usize, stamp_ns: i64, reason: &str) -> std::io::Result<()> {
        writeln!(
            self.rows,
            "<tr class=\"bad\"><td><a href=\"#scan-{index}\">{index}</a></td><td>{stamp_ns}</td>\
             <td colspan=\"5\">not processed: {}</td></tr>",
            esc(reason)
        )?;
        writeln!(
            self.sections,
            "<section id=\"scan-{index}\"><h2>Scan {index} <small>stamp {stamp_ns}</small></h2>\
             <p class=\"bad\">Not processed: {}</p></section>",
            esc(reason)
        )
    }

    /// Writes `report.html`: head, summary, overview table, sections.
    pub fn finish(self, summary: &RunSummary) -> std::io::Result<PathBuf> {
        let ctx = io_context(&self.path);
        let mut rows = self.rows.into_inner().map_err(|e| e.into_error())?;
        let mut sections = self.sections.into_inner().map_err(|e| e.into_error())?;
        let mut out = BufWriter::new(File::create(&self.path).map_err(ctx)?);
        out.write_all(html::head("filament-qc inspection report").as_bytes())?;
        out.write_all(summary_html(summary).as_bytes())?;
        out.write_all(
            b"<table class=\"overview\"><tr><th>scan</th><th>stamp [ns]</th><th>face points</th>\
              <th>layers found / planned</th><th>layers flagged</th><th>warnings</th><th>evaluation</th></tr>\n",
        )?;
        rows.seek(SeekFrom::Start(0))?;
        std::io::copy(&mut rows, &mut out)?;
        out.write_all(b"</table>\n")?;
        sections.seek(SeekFrom::Start(0))?;
        std::io::copy(&mut sections, &mut out)?;
        out.write_all(html::foot().as_bytes())?;
        out.flush()?;
        Ok(self.path)
    }
}

fn summary_html(s: &RunSummary) -> String {
    let mut out = String::new();
    // Writing to a String cannot fail; results are ignored for that reason only.
    let _ = write!(
        out,
        "<h1>Inspection report</h1><p class=\"meta\">recording <code>{}</code>, design <code>{}</code>, \
         method <code>{}</code>. Scans read: {}, processed: {}, not processed: {}, messages skipped: {}.</p>",
        esc(&s.recording),
        esc(&s.design),
        esc(&s.method),
        s.scans_read,
        s.processed,
        s.failed,
        s.skipped
    );
    if let Some(t) = &s.truncated {
        let _ = write!(out, "<p class=\"bad\">The recording is truncated: {}</p>", esc(t));
    }
    if !s.notes.is_empty() {
        out.push_str("<ul class=\"warnings\">");
        for n in &s.notes {
            let _ = write!(out, "<li>{}</li>", esc(n));
        }
        out.push_str("</ul>");
    }
    out.push_str(
        "<p class=\"meta\">Deviation: distance of the scanned surface from the design, positive where \
         material stands proud of it. Heights are above the print bed along the scanned face. \
         Flags follow the <code>quality.*</code> tolerances of the run.</p>",
    );
    out
}

fn section_html(s: &ScanSection<'_>) -> String {
    let mut out = String::new();
    let _ = write!(
        out,
        "<section id=\"scan-{i}\"><h2>Scan {i} <small>stamp {stamp} ns, {kept} face points</small></h2>",
        i = s.index,
        stamp = s.stamp_ns,
        kept = s.points_kept
    );
    if !s.warnings.is_empty() {
        out.push_str("<ul class=\"warnings\">");
        for w in s.warnings {
            let _ = write!(out, "<li>{}</li>", esc(w));
        }
        out.push_str("</ul>");
    }
    let _ = write!(
        out,
        "<figure><img alt=\"deviation map of scan {i} with detected boundaries\" src=\"{}\">\
         <figcaption>Deviation from the design with the detected boundaries (black){}; layer numbers at \
         the right, coloured by verdict.</figcaption></figure>",
        data_uri(s.figure_png),
        if s.evaluation.is_some() { " and the labelled ones (magenta)" } else { "" },
        i = s.index
    );
    out.push_str(&layer_table(s.quality, s.filaments));
    let _ = write!(
        out,
        "<figure><img alt=\"measured against planned layer heights of scan {}\" src=\"{}\">\
         <figcaption>Left: each layer's measured top minus its planned height along the wall. Right: \
         planned and measured thickness per layer.</figcaption></figure>",
        s.index,
        data_uri(s.heights_png)
    );
    if let Some(e) = &s.evaluation {
        out.push_str(&evaluation_html(e.evaluation, e.chart_png));
    }
    out.push_str("</section>\n");
    out
}

/// The per-layer table: planned against measured, deviation, coverage, confidence, flags.
pub fn layer_table(q: &QualityReport, filaments: &[Filament]) -> String {
    let mut out = String::from(
        "<table class=\"layers\"><tr><th>layer</th><th>filament</th><th>planned top</th><th>measured top</th>\
         <th>top error</th><th>planned thickness</th><th>measured thickness</th><th>thickness error</th>\
         <th>thickness min..max</th><th>deviation mean (min..max)</th><th>coverage</th><th>confidence</th>\
         <th>flags</th></tr>",
    );
    for l in &q.layers {
        let fil = filaments.iter().find(|f| f.planned_layer == l.layer);
        let verdict = crate::core::pipeline::model::Verdict::of(l.flags);
        let class = if fil.is_none() { "missing" } else { verdict_class(verdict) };
        let names = l.flags.names().join(", ");
        let _ = write!(
            out,
            "<tr class=\"{class}\"><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>\
             <td>{}</td><td>{}..{}</td><td>{} ({}..{})</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            l.layer,
            fil.map_or("-".into(), |f| f.index.to_string()),
            mm(l.planned_top),
            mm(l.measured_top),
            html::signed_mm(l.top_error),
            mm(l.planned_thickness),
            mm(l.measured_thickness),
            html::signed_mm(l.thickness_error),
            mm(l.min_thickness),
            mm(l.max_thickness),
            html::signed_mm(l.deviation_mean),
            html::signed_mm(l.deviation_min),
            html::signed_mm(l.deviation_max),
            pct(l.coverage),
            fil.map_or("-".into(), |f| pct(f.confidence)),
            if names.is_empty() { "-".into() } else { esc(&names) },
        );
    }
    out.push_str(
        "</table><p class=\"meta\">Lengths in mm. Rows: green within tolerance, amber an uncertain \
                  measurement (low coverage, bridged interlayer), red off plan, grey not found.</p>",
    );
    out
}

fn verdict_class(v: crate::core::pipeline::model::Verdict) -> &'static str {
    use crate::core::pipeline::model::Verdict;
    match v {
        Verdict::Good => "ok",
        Verdict::Uncertain => "warn",
        Verdict::OffPlan => "bad",
    }
}

/// The paper's Table 1 (IoU of each labelled filament with the detections it overlaps), the
/// one-to-one matching with its scores, the Figure 6 chart and the boundary error.
pub fn evaluation_html(e: &Evaluation, chart_png: &[u8]) -> String {
    let mut out = String::from("<h3>Against the labels</h3><div class=\"cols\"><div>");
    let _ = write!(
        out,
        "<table class=\"eval\"><caption>Table 1: IoU per labelled filament (overlaps \u{2265} {:.2})</caption>\
         <tr><th>label</th><th>detections</th><th>IoU</th></tr>",
        e.params.table_min_iou
    );
    for row in &e.table {
        let dets: Vec<String> = row.overlaps.iter().map(|o| o.detection.to_string()).collect();
        let ious: Vec<String> = row.overlaps.iter().map(|o| format!("{:.2}", o.iou)).collect();
        let _ = write!(
            out,
            "<tr><td>{}</td><td>{}</td><td>{}</td></tr>",
            row.label,
            if dets.is_empty() { "-".into() } else { dets.join(" ") },
            ious.join(" ")
        );
    }
    out.push_str("</table></div><div>");
    let _ = write!(
        out,
        "<table class=\"eval\"><caption>One-to-one matching (detected at IoU \u{2265} {:.2})</caption>\
         <tr><th>label</th><th>detection</th><th>IoU</th><th>precision</th><th>recall</th><th>F1</th></tr>",
        e.params.match_iou
    );
    for &label in &e.labels {
        match e.pairs.iter().find(|p| p.label == label) {
            Some(p) => {
                let class = if p.detected { "ok" } else { "bad" };
                let _ = write!(
                    out,
                    "<tr class=\"{class}\"><td>{}</td><td>{}</td><td>{:.2}</td><td>{:.2}</td><td>{:.2}</td>\
                     <td>{:.2}</td></tr>",
                    p.label, p.detection, p.iou, p.precision, p.recall, p.f1
                );
            }
            None => {
                let _ = write!(out, "<tr class=\"bad\"><td>{label}</td><td colspan=\"5\">missed</td></tr>");
            }
        }
    }
    out.push_str("</table></div></div>");
    let s = &e.summary;
    let b = &e.boundary;
    let _ = write!(
        out,
        "<p class=\"meta\">labelled {}, detections {}, detected {}, missed {}, spurious {}; mean IoU {}, mean \
         precision {}, mean recall {}. Boundary error: median {} mm, max {} mm over {} samples.</p>",
        s.labelled,
        s.detections,
        s.detected,
        s.missed,
        s.spurious,
        html::opt(s.mean_iou, 3),
        html::opt(s.mean_precision, 3),
        html::opt(s.mean_recall, 3),
        html::opt(b.median_mm, 2),
        html::opt(b.max_mm, 2),
        b.samples
    );
    let _ = write!(
        out,
        "<figure><img alt=\"precision, recall and F1 per labelled filament\" src=\"{}\"><figcaption>Figure 6 view: \
         pixel precision, recall and F1 of each labelled filament against its matched detection.</figcaption>\
         </figure>",
        data_uri(chart_png)
    );
    out
}

/// A page of evaluations only (what `filament-qc evaluate --report` writes): per scan its stamp,
/// Table 1, the matching and the Figure 6 chart.
pub fn evaluation_page(scans: &[(i64, &Evaluation, &[u8])]) -> String {
    let mut out = html::head("filament-qc evaluation");
    out.push_str("<h1>Evaluation against labels</h1>");
    for (stamp, e, png) in scans {
        let _ = write!(out, "<section><h2>Scan <small>stamp {stamp} ns</small></h2>");
        out.push_str(&evaluation_html(e, png));
        out.push_str("</section>\n");
    }
    out.push_str(&html::foot());
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::pipeline::model::{FilamentMeasures, LayerFlags};
    use crate::core::pipeline::quality::LayerQuality;

    fn layer(k: u32, flags: LayerFlags, measured: f64) -> LayerQuality {
        LayerQuality {
            layer: k,
            planned_top: 0.05 * f64::from(k),
            measured_top: measured,
            top_error: measured - 0.05 * f64::from(k),
            planned_thickness: 0.05,
            measured_thickness: 0.049,
            thickness_error: -0.001,
            min_thickness: 0.045,
            max_thickness: 0.052,
            deviation_mean: 0.002,
            deviation_min: -0.001,
            deviation_max: 0.004,
            coverage: 0.9,
            flags,
        }
    }

    fn filament(k: u32) -> Filament {
        let m = FilamentMeasures {
            mean_height: 0.05 * f64::from(k) - 0.025,
            mean_thickness: 0.049,
            min_thickness: 0.045,
            max_thickness: 0.052,
            deviation_mean: 0.002,
            deviation_min: -0.001,
            deviation_max: 0.004,
            deviation_p95: 0.003,
            coverage: 0.9,
        };
        Filament {
            index: k,
            lower_sigma: Vec::new(),
            upper_sigma: Vec::new(),
            lower: vec![],
            upper: vec![],
            measures: m,
            confidence: 0.75,
            planned_layer: k,
            flags: vec![],
        }
    }

    #[test]
    fn layer_table_shows_planned_measured_and_flags() {
        let q = QualityReport {
            planned_layers: 2,
            measured_layers: 1,
            material_top: 0.1,
            path_z_offset: 0.0,
            flags: LayerFlags::NOT_FOUND | LayerFlags::THICKNESS,
            layers: vec![layer(1, LayerFlags::THICKNESS, 0.0512), layer(2, LayerFlags::NOT_FOUND, f64::NAN)],
        };
        let table = layer_table(&q, &[filament(1)]);
        assert!(
            table.contains("<tr class=\"bad\"><td>1</td><td>1</td><td>50.0</td><td>51.2</td><td>+1.2</td>"),
            "{table}"
        );
        assert!(table.contains("75 %") && table.contains("THICKNESS"), "confidence and flag names: {table}");
        assert!(table.contains("<tr class=\"missing\"><td>2</td><td>-</td><td>100.0</td><td>-</td>"), "{table}");
    }

    #[test]
    fn report_puts_the_summary_first_and_keeps_every_section() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("report.html");
        let mut w = ReportWriter::create(&path).expect("create");
        let q = QualityReport {
            planned_layers: 1,
            measured_layers: 1,
            material_top: 0.05,
            path_z_offset: 0.0,
            flags: LayerFlags::NONE,
            layers: vec![layer(1, LayerFlags::NONE, 0.05)],
        };
        let warnings = vec!["sparse <scan>".to_string()];
        let section = ScanSection {
            index: 1,
            stamp_ns: 7,
            figure_png: b"fig",
            heights_png: b"hts",
            quality: &q,
            filaments: &[filament(1)],
            warnings: &warnings,
            points_kept: 1234,
            evaluation: None,
        };
        w.scan(&section).expect("scan");
        w.failed(2, 9, "no transform from wall to scanner").expect("failed");
        let summary =
            RunSummary { recording: "r.mcap".into(), scans_read: 2, processed: 1, failed: 1, ..Default::default() };
        assert_eq!(w.finish(&summary).expect("finish"), path);
        let html = std::fs::read_to_string(&path).expect("read");
        let at = |s: &str| html.find(s).unwrap_or_else(|| panic!("{s:?} missing"));
        assert!(at("Inspection report") < at("<table class=\"overview\">"));
        assert!(at("<table class=\"overview\">") < at("id=\"scan-1\"") && at("id=\"scan-1\"") < at("id=\"scan-2\""));
        assert!(html.contains("sparse &lt;scan&gt;"), "warnings are escaped");
        assert!(html.contains(&data_uri(b"fig")) && html.contains(&data_uri(b"hts")));
        assert!(html.contains("Not processed: no transform from wall to scanner"));
        assert!(html.trim_end().ends_with("</html>"));
        // The scratch files were anonymous: only the report is left in the folder.
        let names: Vec<_> = std::fs::read_dir(dir.path()).expect("dir").map(|e| e.expect("e").file_name()).collect();
        assert_eq!(names, ["report.html"]);
    }
}
