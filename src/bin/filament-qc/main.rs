//! The filament-qc command line: parses arguments and hands each subcommand to its module,
//! which calls the library. Nothing here computes.

use clap::{Parser, Subcommand};

mod bench;
mod bench_speed;
mod evaluate;
mod logging;
mod node;
mod params;
mod progress;
mod replay;
mod simulate;

/// Scan-sized buffers mapped with transparent huge pages and unmapped when freed
/// (`filament_qc::malloc`): fewer page faults for buffers that are made afresh every scan.
#[global_allocator]
static ALLOCATOR: filament_qc::malloc::ScanBuffers = filament_qc::malloc::ScanBuffers;

#[derive(Parser)]
#[command(name = "filament-qc", version, about = "Filament extraction from TLS scans of shotcrete 3D-printed walls")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Process every scan of an MCAP recording: filaments.json and deviation-map PNGs.
    Replay(replay::ReplayArgs),
    /// Generate a synthetic wall and TLS scans with ground truth as a recording.
    Simulate(simulate::SimulateArgs),
    /// Score detections (filaments.json) against labels (ground-truth JSON or CVAT XML).
    Evaluate(evaluate::EvaluateArgs),
    /// The live ROS 2 node: scans and printing path in, filaments, quality and markers out.
    Node(node::NodeArgs),
    /// Benchmarks that print figures (accuracy on the simulated suite, speed).
    Bench(bench::BenchArgs),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let ros_log_level = match &cli.command {
        Command::Node(args) => filament_qc::ros::args::log_level(&args.ros_args),
        _ => None,
    };
    logging::init(ros_log_level.as_deref());
    let outcome = match &cli.command {
        Command::Replay(args) => replay::run(args),
        Command::Simulate(args) => simulate::run(args),
        Command::Evaluate(args) => evaluate::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Node(args) => node::run(args),
    };
    match outcome {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
