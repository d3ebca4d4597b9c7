//! `filament-qc evaluate`: detections (filaments.json) against labels, scan by scan.

use anyhow::{bail, Context, Result};
use filament_qc::document::FilamentsDocument;
use filament_qc::eval::{self, EvalParams, PolygonSet};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct EvaluateArgs {
    /// Labels: a filaments.json-schema file (e.g. the simulator's ground truth).
    #[arg(long, required_unless_present = "cvat")]
    labels: Option<PathBuf>,
    /// Labels as a CVAT "CVAT for images 1.1" XML export drawn on the deviation PNGs
    /// (images named deviation_<stamp_ns>.png).
    #[arg(long, conflicts_with = "labels")]
    cvat: Option<PathBuf>,
    /// Pixel size of the PNGs the CVAT polygons were drawn on.
    #[arg(long, default_value_t = 0.001)]
    pixel_size: f64,
    /// Detections: the filaments.json that replay wrote.
    #[arg(long, default_value = "out/filaments.json")]
    detections: PathBuf,
    /// Also write the full evaluation as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Also write the paper's Table 1 and Figure 6 views as a self-contained HTML page here
    /// (`replay --labels` puts them in report.html beside the deviation maps).
    #[arg(long)]
    report: Option<PathBuf>,
    /// IoU at which a label counts as detected.
    #[arg(long, default_value_t = 0.5)]
    match_iou: f64,
}

fn read_document(path: &std::path::Path) -> Result<FilamentsDocument> {
    FilamentsDocument::read(path).map_err(anyhow::Error::msg)
}

/// Label sets keyed by scan stamp.
fn read_labels(args: &EvaluateArgs) -> Result<Vec<(i64, PolygonSet)>> {
    if let Some(path) = &args.cvat {
        let xml = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
        let images = eval::from_cvat_xml(&xml, args.pixel_size)?;
        return images
            .into_iter()
            .map(|img| {
                let stamp = img
                    .name
                    .trim_start_matches("deviation_")
                    .trim_end_matches(".png")
                    .parse::<i64>()
                    .with_context(|| format!("CVAT image {:?} is not named deviation_<stamp_ns>.png", img.name))?;
                Ok((stamp, img.labels))
            })
            .collect();
    }
    let path = args.labels.as_ref().context("--labels or --cvat is required")?;
    Ok(read_document(path)?.scans.iter().map(|s| (s.stamp_ns, PolygonSet::from(s))).collect())
}

/// When the detections carry boundary sigmas: how often the labelled boundary lies within 2σ.
fn print_calibration(labels: &PolygonSet, detections: &filament_qc::document::ScanFilaments, e: &eval::Evaluation) {
    if detections.filaments.iter().all(|f| f.upper_sigma.is_empty()) {
        return;
    }
    let records: Vec<_> = labels.polygons.iter().map(|p| p.to_record()).collect();
    let pairs: Vec<_> = e
        .pairs
        .iter()
        .filter(|p| p.detected)
        .filter_map(|p| {
            let label = records.iter().find(|r| r.index == p.label)?;
            Some((label, detections.filaments.iter().find(|f| f.index == p.detection)?))
        })
        .collect();
    let c = eval::calibration::calibration_of_pairs(&pairs, &e.grid);
    match (c.fraction_within(2.0), c.median_sigma_mm()) {
        (Some(within), Some(sigma)) => println!(
            "\nBoundary sigma calibration: |error| <= 2 sigma in {:.1} % of {} columns; median sigma {sigma:.2} mm",
            100.0 * within,
            c.samples.len()
        ),
        _ => println!("\nBoundary sigma calibration: no matched boundary carries sigmas"),
    }
}

pub fn run(args: &EvaluateArgs) -> Result<()> {
    let labels = read_labels(args)?;
    let detections = read_document(&args.detections)?;
    let params = EvalParams { match_iou: args.match_iou, ..EvalParams::default() };
    let mut all = Vec::new();
    let mut for_report = Vec::new();
    for scan in &detections.scans {
        let Some((_, label_set)) = labels.iter().find(|(stamp, _)| *stamp == scan.stamp_ns) else {
            eprintln!("warning: no labels for scan {}", scan.stamp_ns);
            continue;
        };
        let evaluation = eval::evaluate(label_set, &PolygonSet::from(scan), &params)?;
        println!("== scan {}", scan.stamp_ns);
        print!("{}", eval::format_report(&evaluation));
        print_calibration(label_set, scan, &evaluation);
        all.push(serde_json::json!({"stamp_ns": scan.stamp_ns, "evaluation": evaluation}));
        if args.report.is_some() {
            for_report.push((scan.stamp_ns, evaluation));
        }
    }
    if all.is_empty() {
        bail!("no scan of {} has labels", args.detections.display());
    }
    if let Some(path) = &args.report {
        filament_qc::replay::outputs::write_evaluation_page(path, &for_report)?;
        println!("wrote {}", path.display());
    }
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&all)? + "\n")
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}
