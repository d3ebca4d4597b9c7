//! `filament-qc simulate`: a synthetic wall as recording + design mesh + ground-truth labels.

use anyhow::{bail, Context, Result};
use filament_qc::config::TopicsConfig;
use filament_qc::design::to_binary_stl;
use filament_qc::report::FilamentsDocument;
use filament_qc::sim::{self, presets, WallSpec};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct SimulateArgs {
    /// Case: demo, paper, or one of the accuracy suite's (nominal, planned_variation,
    /// sag_and_bulking, faded, noisy_sparse, misregistration, in_progress, large_wall).
    #[arg(long, default_value = "demo")]
    preset: String,
    /// A wall of the randomised suite instead of a preset: its phenomenon (baseline,
    /// flat_groove, texture, ..., see `bench accuracy`); the seed picks the wall. Also writes
    /// <name>_spec.json.
    #[arg(long)]
    phenomenon: Option<String>,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output folder: <name>.mcap, <name>_design.stl, <name>_labels.json.
    #[arg(long, default_value = "out/sim")]
    out: PathBuf,
    /// File name stem (default: the preset name).
    #[arg(long)]
    name: Option<String>,
}

pub fn spec_by_name(name: &str) -> Result<WallSpec> {
    let mut all = presets::accuracy_suite();
    all.push(WallSpec::paper());
    all.push(WallSpec::demo());
    let names: Vec<String> = all.iter().map(|s| s.name.clone()).collect();
    match all.into_iter().find(|s| s.name == name) {
        Some(spec) => Ok(spec),
        None => bail!("unknown preset {name:?} (known: {})", names.join(", ")),
    }
}

pub fn run(args: &SimulateArgs) -> Result<()> {
    let spec = match &args.phenomenon {
        Some(name) => match sim::Phenomenon::from_name(name) {
            Some(p) => WallSpec::randomised(p, args.seed),
            None => {
                let known: Vec<&str> = sim::Phenomenon::ALL.iter().map(|p| p.name()).collect();
                bail!("unknown phenomenon {name:?} (known: {})", known.join(", "))
            }
        },
        None => spec_by_name(&args.preset)?,
    };
    let case = sim::simulate(&spec, args.seed)?;
    let stem = args.name.clone().unwrap_or_else(|| spec.name.replace('#', "_"));
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    let bytes = sim::recording::case_recording(&case, &TopicsConfig::default())?;
    let (vertices, triangles) = case.design_mesh();
    let labels = FilamentsDocument::new(case.scans.iter().map(|s| s.labels.clone()).collect());
    let mut files = vec![
        (format!("{stem}.mcap"), bytes),
        (format!("{stem}_design.stl"), to_binary_stl(&vertices, &triangles)),
        (format!("{stem}_labels.json"), (serde_json::to_string_pretty(&labels)? + "\n").into_bytes()),
    ];
    if args.phenomenon.is_some() {
        files.push((format!("{stem}_spec.json"), (serde_json::to_string_pretty(&spec)? + "\n").into_bytes()));
    }
    for (name, data) in files {
        let path = args.out.join(name);
        std::fs::write(&path, &data).with_context(|| format!("cannot write {}", path.display()))?;
        println!("wrote {} ({} bytes)", path.display(), data.len());
    }
    let points: usize = case.scans.iter().map(|s| s.points.len()).sum();
    println!("{}: {} scan(s), {} points, seed {}", spec.name, case.scans.len(), points, args.seed);
    Ok(())
}
