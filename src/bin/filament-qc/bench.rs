//! `filament-qc bench`: figures for BENCHMARKS.md.

use anyhow::Result;
use filament_qc::bench::accuracy;
use filament_qc::core::config::Method;
use filament_qc::sim::presets;

#[derive(clap::Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    which: Which,
}

#[derive(clap::Subcommand)]
enum Which {
    /// The simulated accuracy suite through both detectors: a markdown table.
    Accuracy {
        /// Seed of every case (the suite is fixed for a seed).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Only cases whose name contains this.
        #[arg(long)]
        only: Option<String>,
        #[command(flatten)]
        params: crate::params::ParamsArgs,
    },
    /// One large scan end to end (MCAP read to outputs): stage times and peak memory.
    Speed(crate::bench_speed::SpeedArgs),
}

pub fn run(args: &BenchArgs) -> Result<()> {
    match &args.which {
        Which::Accuracy { seed, only, params } => {
            let base = params.load()?;
            let mut scores = Vec::new();
            for spec in presets::accuracy_suite() {
                if only.as_ref().is_some_and(|o| !spec.name.contains(o.as_str())) {
                    continue;
                }
                for method in [Method::Paper, Method::Profile] {
                    let started = std::time::Instant::now();
                    let score = accuracy::score_case(&spec, *seed, method, &base).map_err(anyhow::Error::msg)?;
                    eprintln!("{} / {}: {:.1} s", score.case, score.method, started.elapsed().as_secs_f64());
                    scores.push(score);
                }
            }
            print!("{}", accuracy::format_table(&scores));
            Ok(())
        }
        Which::Speed(speed) => crate::bench_speed::run(speed),
    }
}
