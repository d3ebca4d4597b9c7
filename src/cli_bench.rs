//! `filament-qc bench`: figures for BENCHMARKS.md.

use anyhow::Result;
use filament_qc::bench::accuracy;
use filament_qc::config::Method;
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
        params: crate::ParamsArgs,
    },
    /// One large scan end to end (MCAP read to outputs): stage times and peak memory.
    Speed(crate::cli_bench_speed::SpeedArgs),
    /// Many scans through the live node over DDS (private loopback-only network namespace):
    /// node RSS every 50 scans, scans sent vs processed vs dropped. `--replay`: through replay.
    Soak {
        #[arg(long, default_value_t = 500)]
        scans: usize,
        /// Approximate points per scan.
        #[arg(long, default_value_t = 229_000)]
        points: usize,
        /// Scans per second (0: as fast as they can be published).
        #[arg(long, default_value_t = 2.0)]
        rate: f64,
        /// Replay recordings of 50 and of N scans instead, printing their peak RSS.
        #[arg(long)]
        replay: bool,
        /// Run the node under this program, e.g. "heaptrack -o /tmp/node" (profiling only:
        /// the RSS printed is then the wrapper's).
        #[arg(long)]
        node_wrapper: Option<String>,
        /// Node arguments after `--ros-args`, e.g. `-- -p worker.queue_policy:=oldest`.
        #[arg(last = true)]
        node_args: Vec<String>,
    },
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
        Which::Speed(speed) => crate::cli_bench_speed::run(speed),
        Which::Soak { scans, points, rate, replay, node_wrapper, node_args } => {
            use filament_qc::bench::soak::{self, SoakOptions, Through};
            let through = if *replay { Through::Replay } else { Through::Node };
            let o = SoakOptions {
                scans: *scans,
                points: *points,
                rate: *rate,
                through,
                node_args: node_args.clone(),
                node_wrapper: node_wrapper.iter().flat_map(|w| w.split_whitespace()).map(String::from).collect(),
                ..SoakOptions::default()
            };
            std::process::exit(soak::run(&o).map_err(anyhow::Error::msg)?)
        }
    }
}
