//! `filament-qc bench speed`: one large simulated scan end to end — MCAP file read to
//! filaments.json and PNG written — several times: stage medians, points/s, peak memory
//! against the raw cloud.

use anyhow::Result;
use filament_qc::bench::speed::{self, SeriesRow, SpeedCase};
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
    #[command(flatten)]
    params: crate::params::ParamsArgs,
}

pub fn run(args: &SpeedArgs) -> Result<()> {
    let config: Config = args.params.load()?;
    let sizes: Vec<usize> = if args.series.is_empty() {
        vec![args.points]
    } else {
        args.series.iter().map(|m| (m * 1e6).round().max(1.0) as usize).collect()
    };
    let mut rows = Vec::new();
    for &points in &sizes {
        // One size at a time: its recording is removed before the next is simulated.
        let case = SpeedCase::simulate(points, args.seed).map_err(anyhow::Error::msg)?;
        println!(
            "scan: {} points ({:.1} MB raw at 16 B/point), spacing {:.2} mm, MCAP {:.1} MB; simulated in {:.1} s",
            case.points,
            case.raw_bytes() / 1e6,
            case.spacing_m * 1e3,
            case.mcap_bytes as f64 / 1e6,
            case.simulated_in.as_secs_f64()
        );
        let measure = speed::measure(&case, &config, args.repeat, &mut |i, run| {
            println!("{}", speed::format_run(i, run, case.points))
        })
        .map_err(anyhow::Error::msg)?;
        print!("{}", speed::format_medians(&measure));
        rows.extend(SeriesRow::of(&measure));
    }
    if !args.series.is_empty() {
        println!("\nscaling series ({} run(s) per size):", args.repeat);
        print!("{}", speed::format_series(&rows));
    }
    Ok(())
}
