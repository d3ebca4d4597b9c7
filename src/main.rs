//! The filament-qc command line: thin adapters over the library.

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use filament_qc::config::Config;
use filament_qc::replay::{self, ReplayOptions};
use std::path::{Path, PathBuf};

mod cli_bench;
mod cli_bench_speed;
mod cli_eval;
mod cli_node;
mod cli_sim;

const DEFAULT_PARAMS: &str = "launch-config/filament_qc.yaml";
const NODE_NAME: &str = "filament_qc";

#[derive(Parser)]
#[command(name = "filament-qc", version, about = "Filament extraction from TLS scans of shotcrete 3D-printed walls")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Process every scan of an MCAP recording: filaments.json and deviation-map PNGs.
    Replay(ReplayArgs),
    /// Generate a synthetic wall and TLS scans with ground truth as a recording.
    Simulate(cli_sim::SimulateArgs),
    /// Score detections (filaments.json) against labels (ground-truth JSON or CVAT XML).
    Evaluate(cli_eval::EvaluateArgs),
    /// The live ROS 2 node: scans and printing path in, filaments, quality and markers out.
    Node(cli_node::NodeArgs),
    /// Benchmarks that print figures (accuracy on the simulated suite).
    Bench(cli_bench::BenchArgs),
}

#[derive(clap::Args)]
struct ReplayArgs {
    /// Recording (MCAP, as rosbag2 writes it).
    #[arg(default_value = "recordings/demo.mcap")]
    recording: PathBuf,
    /// Design model (STL, OBJ or PLY, metres, design frame). Default: design.path of the params,
    /// else the recording's `<name>_design.stl` beside it.
    #[arg(long)]
    design: Option<PathBuf>,
    /// Output folder.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Instead of processing: play the recording onto ROS 2 topics (like `ros2 bag play`), to
    /// drive a live `filament-qc node`. Uses ROS_DOMAIN_ID and the params' topic names.
    #[arg(long)]
    publish: bool,
    /// With --publish: playback speed relative to the recorded pace.
    #[arg(long, default_value_t = 1.0)]
    rate: f64,
    /// With --publish: seconds given to DDS discovery before the first message and after the last.
    #[arg(long, default_value_t = 2.0)]
    wait: f64,
    #[command(flatten)]
    params: ParamsArgs,
}

#[derive(clap::Args)]
pub struct ParamsArgs {
    /// ROS 2 params file (the live node's); default launch-config/filament_qc.yaml if present.
    #[arg(long)]
    params: Option<PathBuf>,
    /// Parameter override, as `--ros-args -p`: NAME:=VALUE (repeatable).
    #[arg(short = 'p', long = "param", value_name = "NAME:=VALUE")]
    overrides: Vec<String>,
}

impl ParamsArgs {
    pub fn load(&self) -> Result<Config> {
        let path = match &self.params {
            Some(p) => Some(p.clone()),
            None => Some(PathBuf::from(DEFAULT_PARAMS)).filter(|p| p.exists()),
        };
        let base = match path {
            Some(p) => {
                let text =
                    std::fs::read_to_string(&p).with_context(|| format!("cannot read params file {}", p.display()))?;
                Config::from_ros_params_yaml(&text, &p.display().to_string(), NODE_NAME)?
            }
            None => Config::default(),
        };
        Ok(base.with_overrides(&self.overrides)?)
    }
}

fn default_design(recording: &Path) -> Option<PathBuf> {
    let stem = recording.file_stem()?.to_string_lossy().to_string();
    let candidate = recording.with_file_name(format!("{stem}_design.stl"));
    candidate.exists().then_some(candidate)
}

fn run_publish(args: &ReplayArgs) -> Result<()> {
    use filament_qc::ros::player::{play, PlayOptions};
    let config = args.params.load()?;
    let bytes = std::fs::read(&args.recording).with_context(|| format!("cannot read {}", args.recording.display()))?;
    let domain_id = match std::env::var("ROS_DOMAIN_ID") {
        Ok(d) => d.parse().with_context(|| format!("ROS_DOMAIN_ID={d:?} is not a domain number"))?,
        Err(_) => 0,
    };
    let valid = args.rate > 0.0 && args.rate.is_finite() && args.wait >= 0.0 && args.wait.is_finite();
    if !valid {
        bail!("--rate must be > 0 and --wait >= 0 (got {} and {})", args.rate, args.wait);
    }
    let options = PlayOptions {
        topics: config.topics.clone(),
        rate: args.rate,
        wait: std::time::Duration::from_secs_f64(args.wait),
        domain_id,
        socket_receive_buffer: usize::try_from(config.dds.socket_receive_buffer).unwrap_or(usize::MAX),
    };
    let report = play(&bytes, &options)?;
    println!(
        "published {} scan(s), {} transform(s), a path of {} poses from {}",
        report.scans,
        report.transforms,
        report.path_poses,
        args.recording.display()
    );
    for s in &report.skipped {
        eprintln!("warning: {s}");
    }
    Ok(())
}

fn run_replay(args: &ReplayArgs) -> Result<()> {
    if args.publish {
        return run_publish(args);
    }
    let config = args.params.load()?;
    let design =
        args.design.clone().or_else(
            || {
                if config.design.path.is_empty() {
                    default_design(&args.recording)
                } else {
                    None
                }
            },
        );
    let options = ReplayOptions { recording: args.recording.clone(), design, out: args.out.clone(), config };
    let report = replay::run(&options)?;
    for scan in &report.document.scans {
        println!("scan stamp {} ({} filaments):", scan.stamp_ns, scan.filaments.len());
        print!("{}", filament_qc::report::filament_table(scan));
    }
    for path in &report.written {
        println!("wrote {}", path.display());
    }
    if let Some(t) = &report.truncated {
        eprintln!("warning: recording is truncated: {t}");
    }
    if !report.skipped.is_empty() || !report.failed.is_empty() {
        eprintln!(
            "warning: {} message(s) skipped, {} scan(s) not processed (see log above)",
            report.skipped.len(),
            report.failed.len()
        );
    }
    if report.document.scans.is_empty() {
        let why =
            report.failed.first().map(|f| f.reason.clone()).or_else(|| report.skipped.first().map(|m| m.to_string()));
        bail!("no scan of {} could be processed: {}", args.recording.display(), why.unwrap_or_default());
    }
    Ok(())
}

fn main() -> std::process::ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info,rustdds=warn")),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    let outcome = match &cli.command {
        Command::Replay(args) => run_replay(args),
        Command::Simulate(args) => cli_sim::run(args),
        Command::Evaluate(args) => cli_eval::run(args),
        Command::Bench(args) => cli_bench::run(args),
        Command::Node(args) => cli_node::run(args),
    };
    match outcome {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
