//! `filament-qc bench`: figures for BENCHMARKS.md.

use anyhow::{bail, Result};
use filament_qc::bench::{accuracy, suite};
use filament_qc::core::config::Method;
use filament_qc::sim::{presets, PathReference, Phenomenon};

#[derive(clap::Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    which: Which,
}

#[derive(clap::Subcommand)]
enum Which {
    /// The randomised accuracy suite (fresh seeds from 1000 by default) through the detectors:
    /// markdown tables on stdout, progress on stderr. `--presets`: the named preset walls.
    Accuracy(AccuracyArgs),
    /// One large scan end to end (MCAP read to outputs): stage times and peak memory.
    Speed(crate::bench_speed::SpeedArgs),
    /// Many scans through the live node over DDS (private loopback-only network namespace):
    /// node RSS every 50 scans, scans sent vs processed vs dropped. `--replay`: through replay.
    Soak(SoakArgs),
}

#[derive(clap::Args)]
struct SoakArgs {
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
}

#[derive(clap::Args)]
struct AccuracyArgs {
    /// Walls per phenomenon.
    #[arg(long, default_value_t = 20)]
    walls: usize,
    /// Run on the tuning seeds (1..=99) instead of the report seeds (1000 on).
    #[arg(long)]
    tuning: bool,
    /// Only these phenomena (repeatable, or comma-separated); default all.
    #[arg(long, value_delimiter = ',')]
    phenomenon: Vec<String>,
    /// Only this detector: paper or profile; default both, side by side.
    #[arg(long)]
    method: Option<String>,
    /// Override every wall's path z reference: top, centre, or a standoff in metres.
    #[arg(long)]
    path_reference: Option<String>,
    /// The named preset walls instead (the earlier suite), each with `--seed`.
    #[arg(long)]
    presets: bool,
    /// Seed of every preset case (with `--presets`).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// With `--presets`: only cases whose name contains this.
    #[arg(long)]
    only: Option<String>,
    #[command(flatten)]
    params: crate::params::ParamsArgs,
}

fn methods(name: Option<&str>) -> Result<Vec<Method>> {
    Ok(match name {
        None => vec![Method::Paper, Method::Profile],
        Some("paper") => vec![Method::Paper],
        Some("profile") => vec![Method::Profile],
        Some(other) => bail!("unknown --method {other:?}: use paper or profile (or leave it out for both)"),
    })
}

fn path_reference(text: &str) -> Result<PathReference> {
    Ok(match text {
        "top" => PathReference::Top,
        "centre" | "center" => PathReference::Centre,
        other => match other.parse::<f64>() {
            Ok(d) if d.is_finite() && d.abs() <= 1.0 => PathReference::Standoff(d),
            _ => bail!("unknown --path-reference {other:?}: use top, centre, or a standoff in metres (within ±1)"),
        },
    })
}

fn phenomena(names: &[String]) -> Result<Vec<Phenomenon>> {
    if names.is_empty() {
        return Ok(Phenomenon::ALL.to_vec());
    }
    names
        .iter()
        .map(|n| {
            Phenomenon::from_name(n).ok_or_else(|| {
                let known: Vec<&str> = Phenomenon::ALL.iter().map(|p| p.name()).collect();
                anyhow::anyhow!("unknown --phenomenon {n:?}; known: {}", known.join(", "))
            })
        })
        .collect()
}

fn run_soak(args: &SoakArgs) -> Result<()> {
    use filament_qc::bench::soak::{self, SoakOptions, Through};
    let o = SoakOptions {
        scans: args.scans,
        points: args.points,
        rate: args.rate,
        through: if args.replay { Through::Replay } else { Through::Node },
        node_args: args.node_args.clone(),
        node_wrapper: args.node_wrapper.iter().flat_map(|w| w.split_whitespace()).map(String::from).collect(),
        ..SoakOptions::default()
    };
    std::process::exit(soak::run(&o).map_err(anyhow::Error::msg)?)
}

fn run_presets(args: &AccuracyArgs) -> Result<()> {
    let base = args.params.load()?;
    let mut scores = Vec::new();
    for spec in presets::accuracy_suite() {
        if args.only.as_ref().is_some_and(|o| !spec.name.contains(o.as_str())) {
            continue;
        }
        for method in methods(args.method.as_deref())? {
            let started = std::time::Instant::now();
            let score = accuracy::score_case(&spec, args.seed, method, &base).map_err(anyhow::Error::msg)?;
            eprintln!("{} / {}: {:.1} s", score.case, score.method, started.elapsed().as_secs_f64());
            scores.push(score);
        }
    }
    print!("{}", accuracy::format_table(&scores));
    Ok(())
}

fn run_accuracy(args: &AccuracyArgs) -> Result<()> {
    if args.presets {
        return run_presets(args);
    }
    let options = suite::SuiteOptions {
        phenomena: phenomena(&args.phenomenon)?,
        walls: args.walls,
        tuning: args.tuning,
        methods: methods(args.method.as_deref())?,
        path_reference: args.path_reference.as_deref().map(path_reference).transpose()?,
    };
    let seeds = options.seeds().map_err(anyhow::Error::msg)?;
    let base = args.params.load()?;
    eprintln!(
        "bench accuracy: {} phenomena x {} walls on {} seeds {}..={}",
        options.phenomena.len(),
        options.walls,
        if options.tuning { "tuning" } else { "report" },
        seeds.first().copied().unwrap_or(0),
        seeds.last().copied().unwrap_or(0)
    );
    let started = std::time::Instant::now();
    let results = suite::run_suite(&options, &base, &|line| eprintln!("{line}")).map_err(anyhow::Error::msg)?;
    eprintln!("bench accuracy: done in {:.0} s", started.elapsed().as_secs_f64());
    print!("{}", suite::format_suite(&results, &options));
    Ok(())
}

pub fn run(args: &BenchArgs) -> Result<()> {
    match &args.which {
        Which::Accuracy(accuracy) => run_accuracy(accuracy),
        Which::Speed(speed) => crate::bench_speed::run(speed),
        Which::Soak(soak) => run_soak(soak),
    }
}
