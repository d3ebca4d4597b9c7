//! `filament-qc bench speed`: one large simulated scan end to end — MCAP file read to
//! filaments.json and PNG written — several times: stage medians, points/s, peak memory
//! against the raw cloud.

use anyhow::Result;
use filament_qc::bench::speed::{self, references, SeriesRow, SpeedCase};
use filament_qc::core::config::Config;

#[derive(clap::Args)]
pub struct SpeedArgs {
    /// Approximate number of points in the scan.
    #[arg(long, default_value_t = 4_800_000)]
    points: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Replays of the same file; medians are taken over all of them.
    #[arg(long, default_value_t = 5)]
    repeat: usize,
    /// Scaling series instead of one size: the whole measure per size, in millions of points
    /// (e.g. 0.25,1,5,20), one simulated scan at a time; then a table.
    #[arg(long, value_delimiter = ',')]
    series: Vec<f64>,
    /// Skip the references (CloudCompare's C2M, OpenCV's image stages). They run once, at the
    /// size nearest --points, and are skipped with a note where they are not installed.
    #[arg(long)]
    no_references: bool,
    /// The CloudCompare executable (Debian package cloudcompare).
    #[arg(long, default_value = "CloudCompare")]
    cloudcompare: String,
    /// Subdivision levels of the design box for CloudCompare's second mesh (each splits every
    /// triangle in four: 6 gives 49 152 triangles); 0 runs the 12-triangle box only.
    #[arg(long, default_value_t = 6)]
    fine_levels: u32,
    /// A Python 3 with opencv-python-headless and numpy (bench/opencv_stages.py), and mcap and
    /// mcap-ros2-support too (bench/paper_opencv.py).
    #[arg(long, default_value = "python3")]
    python: String,
    #[command(flatten)]
    params: crate::params::ParamsArgs,
}

pub fn run(args: &SpeedArgs) -> Result<()> {
    // The memory policy of the replay it measures (`filament-qc replay` sets the same).
    filament_qc::malloc::return_large_buffers_to_the_os();
    let config: Config = args.params.load()?;
    let sizes: Vec<usize> = if args.series.is_empty() {
        vec![args.points]
    } else {
        args.series.iter().map(|m| (m * 1e6).round().max(1.0) as usize).collect()
    };
    // The references run once, at the size nearest --points.
    let nearest = |n: usize| (n as f64 / args.points as f64).ln().abs();
    let reference_size =
        sizes.iter().copied().min_by(|a, b| nearest(*a).total_cmp(&nearest(*b))).filter(|_| !args.no_references);
    let mut rows = Vec::new();
    for &points in &sizes {
        // One size at a time: its recording is removed before the next is simulated.
        let with_refs = reference_size == Some(points);
        let case = SpeedCase::simulate(points, args.seed, with_refs).map_err(anyhow::Error::msg)?;
        println!(
            "scan: {} points ({:.1} MB raw at 16 B/point), spacing {:.2} mm, MCAP {:.1} MB; simulated in {:.1} s",
            case.points,
            case.raw_bytes() / 1e6,
            case.spacing_m * 1e3,
            case.mcap_bytes as f64 / 1e6,
            case.simulated_in.as_secs_f64()
        );
        let (measure, map) = speed::measure(&case, &config, args.repeat, with_refs, &mut |i, run| {
            println!("{}", speed::format_run(i, run, case.points))
        })
        .map_err(anyhow::Error::msg)?;
        print!("{}", speed::format_medians(&measure));
        rows.extend(SeriesRow::of(&measure));
        if with_refs {
            run_references(args, &config, &case, &measure, map.as_ref());
        }
    }
    if !args.series.is_empty() {
        println!("\nscaling series ({} run(s) per size):", args.repeat);
        print!("{}", speed::format_series(&rows));
    }
    Ok(())
}

/// The references on this case; a reference that cannot run prints its note instead.
fn run_references(
    args: &SpeedArgs,
    config: &Config,
    case: &SpeedCase,
    measure: &speed::Measure,
    map: Option<&references::CapturedMap>,
) {
    println!("references on this scan, same process:");
    if let Some(input) = &case.c2m_input {
        match references::cloudcompare_c2m(input, &case.design, config, &args.cloudcompare, args.fine_levels) {
            Ok(rows) => print!("{}", references::format_c2m(&rows)),
            Err(note) => println!("  {note}"),
        }
    }
    let scripts = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("bench");
    let script = scripts.join("opencv_stages.py");
    match map.map(|m| references::opencv_stages(m, config, &args.python, &script, case.dir())) {
        Some(Ok(stages)) => print!("{}", references::format_image_stages(&stages)),
        Some(Err(note)) => println!("  {note}"),
        None => println!("  OpenCV image stages skipped: no deviation map captured"),
    }
    let paper = scripts.join("paper_opencv.py");
    match (
        references::paper_opencv(&case.recording, &case.design, config, &args.python, &paper, 3),
        measure.end_to_end(),
    ) {
        (Ok(p), Some(ours)) => print!("{}", references::format_paper(&p, &ours, method_name(config))),
        (Err(note), _) => println!("  {note}"),
        (Ok(_), None) => {}
    }
}

fn method_name(config: &Config) -> &'static str {
    filament_qc::bench::accuracy::method_name(config.method)
}
