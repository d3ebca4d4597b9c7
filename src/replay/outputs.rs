//! Files the replay writes: filaments.json ([`crate::document::DocumentWriter`]); per scan the
//! plain deviation PNG (one pixel per map cell: the image labels are drawn on in CVAT) and the
//! deviation figure (scales, colour bar, layer numbers, boundaries); results.mcap
//! ([`super::results_mcap`]) and report.html ([`crate::report`]). Each scan's outputs are
//! written when it is done; nothing of it is kept but its file names.

use crate::core::config::Config;
use crate::core::pipeline::model::Verdict;
use crate::core::pipeline::ScanResult;
use crate::core::scan::ScanError;
use crate::document::{DocumentWriter, FilamentsDocument, ScanFilaments};
use crate::eval::{self, EvalParams, Evaluation, PolygonSet};
use crate::recording::{RecordingSummary, ScanMessage};
use crate::render::figure::{self, Figure, LayerMark};
use crate::render::plots::{self, LayerTrace, Scores};
use crate::render::{self, RenderError};
use crate::replay::results_mcap::{Counts, ResultsWriter, ScanRecord};
use crate::replay::ReplayError;
use crate::report::{self, EvalSection, ReportWriter, RunSummary, ScanSection};
use image::RgbImage;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Colour range of the plain deviation PNG: +-15 mm saturates (kept fixed so that labelling
/// sessions see the same colours from scan to scan; the figure's range comes from the data).
const PNG_RANGE: f64 = 0.015;
/// The detections' document, written scan by scan.
const JSON: &str = "filaments.json";
/// Sampling step of the measured tops in the height plot: the boundaries' own vertex spacing.
const TRACE_STEP: f64 = 0.005;

fn write_err(path: &Path) -> impl FnOnce(std::io::Error) -> ReplayError + '_ {
    move |source| ReplayError::Write { path: path.display().to_string(), source }
}

fn render_err(path: &Path) -> impl FnOnce(RenderError) -> ReplayError + '_ {
    move |e| ReplayError::Write { path: path.display().to_string(), source: std::io::Error::other(e.to_string()) }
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

/// The verdict of each planned layer that has a filament, by filament.
fn verdict_of(result: &ScanResult, planned_layer: u32) -> Verdict {
    let layer = planned_layer.checked_sub(1).and_then(|k| result.quality.layers.get(k as usize));
    layer.map_or(Verdict::Uncertain, |l| Verdict::of(l.flags))
}

/// The deviation figure of a scan: detected boundaries (interlayer lines and the top of the
/// material), the labelled ones if given, planned layer numbers at the side.
pub fn deviation_figure(
    title: &str,
    result: &ScanResult,
    labels: Option<&ScanFilaments>,
) -> Result<RgbImage, RenderError> {
    let mut detected: Vec<&[[f64; 2]]> = result.lines.iter().map(|l| l.polyline.as_slice()).collect();
    if let Some(top) = result.filaments.last() {
        detected.push(&top.upper);
    }
    let labelled: Vec<&[[f64; 2]]> =
        labels.map(|l| l.filaments.iter().map(|f| f.upper.as_slice()).collect()).unwrap_or_default();
    let layers: Vec<LayerMark> = result
        .filaments
        .iter()
        .map(|f| LayerMark {
            v: f.measures.mean_height,
            text: format!("L{}", f.planned_layer),
            rgb: verdict_of(result, f.planned_layer).rgb(),
        })
        .collect();
    let fig = Figure {
        map: &result.map,
        title,
        range: figure::data_range(&result.map),
        detected: &detected,
        labelled: &labelled,
        layers: &layers,
    };
    figure::deviation_figure(&fig)
}

/// Each found layer's measured top along the wall against its planned top, and its thickness.
pub fn layer_traces(result: &ScanResult) -> Vec<LayerTrace> {
    let width = result.face.width;
    let steps = (width / TRACE_STEP).ceil().max(1.0) as usize;
    result
        .filaments
        .iter()
        .filter_map(|f| {
            let l = result.quality.layers.get(f.planned_layer.checked_sub(1)? as usize)?;
            let measured_top = (0..=steps)
                .map(|i| {
                    let u = (i as f64 * TRACE_STEP).min(width);
                    [u, crate::core::geometry::polyline_at(&f.upper, u)]
                })
                .collect();
            Some(LayerTrace {
                layer: l.layer,
                planned_top: l.planned_top,
                measured_top,
                planned_thickness: l.planned_thickness,
                measured_thickness: l.measured_thickness,
                rgb: Verdict::of(l.flags).rgb(),
            })
        })
        .collect()
}

/// Everything the replay writes, scan by scan.
pub struct ScanOutputs {
    out: PathBuf,
    document: DocumentWriter<BufWriter<File>>,
    results: ResultsWriter,
    report: ReportWriter,
    labels: Option<FilamentsDocument>,
    eval_params: EvalParams,
    pub written: Vec<PathBuf>,
    pub counts: Counts,
    /// Evaluations that could not be made (no labels for the stamp, bad polygons), one line each.
    pub eval_problems: Vec<String>,
}

impl ScanOutputs {
    pub fn create(
        out: &Path,
        config: &Config,
        summary: &RecordingSummary,
        labels: Option<FilamentsDocument>,
    ) -> Result<Self, ReplayError> {
        let tf = crate::msgs::tf2_msgs::TFMessage { transforms: summary.transforms.clone() };
        let results_path = out.join("results.mcap");
        let results = ResultsWriter::create(&results_path, config, tf, summary.path.clone())?;
        let report_path = out.join("report.html");
        let report = ReportWriter::create(&report_path).map_err(write_err(&report_path))?;
        let json_path = out.join(JSON);
        let json = File::create(&json_path).map_err(write_err(&json_path))?;
        let document = DocumentWriter::new(BufWriter::new(json)).map_err(write_err(&json_path))?;
        Ok(Self {
            out: out.to_path_buf(),
            document,
            results,
            report,
            labels,
            eval_params: EvalParams::default(),
            written: Vec::new(),
            counts: Counts::default(),
            eval_problems: Vec::new(),
        })
    }

    fn labels_for(&self, stamp_ns: i64) -> Option<&ScanFilaments> {
        self.labels.as_ref()?.scans.iter().find(|s| s.stamp_ns == stamp_ns)
    }

    /// A unique file name for this scan's `prefix_<stamp>[_<index>].png` (drivers that leave the
    /// stamp at 0 must not have their scans overwrite each other).
    fn png_path(&self, prefix: &str, stamp_ns: i64, index: usize) -> PathBuf {
        let path = self.out.join(format!("{prefix}_{stamp_ns}.png"));
        if self.written.contains(&path) {
            self.out.join(format!("{prefix}_{stamp_ns}_{index}.png"))
        } else {
            path
        }
    }

    /// The input scan into results.mcap, its point data given apart from the message.
    pub fn input_scan(&mut self, scan: &ScanMessage, payload: &[u8]) -> Result<(), ReplayError> {
        self.results.input(scan, payload)
    }

    /// Writes the scan's filaments, PNGs, messages in results.mcap and report section.
    #[allow(clippy::too_many_arguments)]
    pub fn processed(
        &mut self,
        index: usize,
        scan: &ScanMessage,
        result: &ScanResult,
        detected: &ScanFilaments,
        timings: &[(&'static str, Duration)],
        dropped: (usize, usize),
    ) -> Result<(), ReplayError> {
        let stamp_ns = detected.stamp_ns;
        let mut clock = StepClock::start();
        let labels = self.labels_for(stamp_ns).cloned();
        if self.labels.is_some() && labels.is_none() {
            self.eval_problems.push(format!("scan {index} (stamp {stamp_ns}): no labels with this stamp"));
        }
        let evaluation = labels.as_ref().and_then(|l| self.evaluate(stamp_ns, l, detected));
        let title = format!("scan {index}, stamp {stamp_ns} ns: deviation from the design");
        let png = self.png_path("deviation", stamp_ns, index);
        let figure_path = self.png_path("figure", stamp_ns, index);
        let fig = deviation_figure(&title, result, labels.as_ref()).map_err(render_err(&figure_path))?;
        clock.step("figure");

        self.counts.scans_processed += 1;
        let counts = self.counts;
        let json_path = self.out.join(JSON);
        let report_path = self.out.join("report.html");
        let record = ScanRecord { scan, result, view: &fig, timings, dropped };
        let (document, results) = (&mut self.document, &mut self.results);
        // results.mcap's messages are built and compressed while the files' pictures are encoded:
        // each side is mostly serial (PNG deflate, one chunk at a time), and the cell waits for
        // both.
        let (files, mcap) = rayon::join(
            || -> Result<_, ReplayError> {
                document.scan(detected).map_err(write_err(&json_path))?;
                write_deviation_png(&png, result)?;
                // Encoded once: the same bytes are the file and the report's picture.
                let figure_png = render::png_bytes(&fig).map_err(render_err(&figure_path))?;
                std::fs::write(&figure_path, &figure_png).map_err(write_err(&figure_path))?;
                let heights =
                    plots::layer_heights(&layer_traces(result), result.face.width).map_err(render_err(&report_path))?;
                let heights_png = render::png_bytes(&heights).map_err(render_err(&report_path))?;
                let chart_png = match &evaluation {
                    Some(e) => Some(render::png_bytes(&scores_chart(e)?).map_err(render_err(&report_path))?),
                    None => None,
                };
                Ok((figure_png, heights_png, chart_png))
            },
            || results.scan(&record, counts),
        );
        let (figure_png, heights_png, chart_png) = files?;
        mcap?;
        self.written.push(png);
        self.written.push(figure_path);
        drop(fig);
        clock.step("filaments.json, PNGs and results.mcap");

        let section = ScanSection {
            index,
            stamp_ns,
            figure_png: &figure_png,
            heights_png: &heights_png,
            quality: &result.quality,
            filaments: &result.filaments,
            warnings: &result.warnings,
            points_kept: result.c2m.kept,
            evaluation: evaluation
                .as_ref()
                .zip(chart_png.as_deref())
                .map(|(evaluation, chart_png)| EvalSection { evaluation, chart_png }),
        };
        self.report.scan(&section).map_err(write_err(&report_path))?;
        clock.step("report section");
        tracing::debug!("scan {index} (stamp {stamp_ns}) written: {}", clock.steps.join(", "));
        Ok(())
    }

    fn evaluate(&mut self, stamp_ns: i64, labels: &ScanFilaments, detected: &ScanFilaments) -> Option<Evaluation> {
        match eval::evaluate(&PolygonSet::from(labels), &PolygonSet::from(detected), &self.eval_params) {
            Ok(e) => Some(e),
            Err(e) => {
                self.eval_problems.push(format!("scan {stamp_ns}: labels not evaluated: {e}"));
                None
            }
        }
    }

    /// A scan that could not be processed: its input and an ERROR status in results.mcap, a
    /// line in the report.
    pub fn failed(&mut self, index: usize, scan: &ScanMessage, error: &ScanError) -> Result<(), ReplayError> {
        self.counts.scans_failed += 1;
        self.results.failed(scan, error, self.counts)?;
        let report_path = self.out.join("report.html");
        self.report.failed(index, scan.shell.header.stamp.to_ns(), &error.to_string()).map_err(write_err(&report_path))
    }

    /// Closes results.mcap and filaments.json and writes report.html; returns every file
    /// written.
    pub fn finish(mut self, summary: &RunSummary) -> Result<Vec<PathBuf>, ReplayError> {
        let mut summary = summary.clone();
        summary.notes.extend(self.eval_problems.iter().cloned());
        self.written.push(self.results.finish()?);
        let report_path = self.out.join("report.html");
        self.written.push(self.report.finish(&summary).map_err(write_err(&report_path))?);
        let json_path = self.out.join(JSON);
        self.document.finish().map_err(write_err(&json_path))?;
        self.written.push(json_path);
        Ok(self.written)
    }
}

/// Milliseconds per output step, for the debug log (where the time beside the pipeline goes).
struct StepClock {
    at: Instant,
    steps: Vec<String>,
}

impl StepClock {
    fn start() -> Self {
        Self { at: Instant::now(), steps: Vec::new() }
    }

    fn step(&mut self, name: &str) {
        self.steps.push(format!("{name} {:.0} ms", self.at.elapsed().as_secs_f64() * 1e3));
        self.at = Instant::now();
    }
}

fn scores_chart(e: &Evaluation) -> Result<RgbImage, ReplayError> {
    let scores: Vec<Scores> =
        e.pairs.iter().map(|p| Scores { label: p.label, precision: p.precision, recall: p.recall, f1: p.f1 }).collect();
    plots::scores_chart(&scores)
        .map_err(|e| ReplayError::Write { path: "report.html".into(), source: std::io::Error::other(e.to_string()) })
}

/// `filament-qc evaluate --report`: the evaluations of a run as their own page.
pub fn write_evaluation_page(path: &Path, scans: &[(i64, Evaluation)]) -> Result<(), ReplayError> {
    let mut charts = Vec::new();
    for (_, e) in scans {
        charts.push(render::png_bytes(&scores_chart(e)?).map_err(render_err(path))?);
    }
    let rows: Vec<(i64, &Evaluation, &[u8])> =
        scans.iter().zip(&charts).map(|((stamp, e), png)| (*stamp, e, png.as_slice())).collect();
    std::fs::write(path, report::evaluation_page(&rows)).map_err(write_err(path))
}
