//! `study`: the shapecube study harness.
//!
//! Subcommands (one enum variant and one function each):
//! - `study cube SPEC [--shapes DIR] --out DIR [--only L-R-C,...]`: build the shape hyper-cube
//!   (base models, morphed intermediates, `cube.json`, contact sheet), or only the models at the
//!   given coordinates. Without `--shapes` the built-in analog shapes are used and labelled as
//!   such. Resumes: up-to-date models are kept.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::OnceLock;

use analysis::study::cube::{BuildOptions, CubeSpec, Progress, build_cube, parse_coords};
use anyhow::Context;
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

#[derive(Parser)]
#[command(name = "study", version, about = "shapecube study harness")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Build the shape hyper-cube described by a cube spec (e.g. scenes/cube.toml).
    Cube(CubeArgs),
}

#[derive(Args)]
struct CubeArgs {
    /// The cube spec (TOML).
    spec: PathBuf,
    /// Directory of the base shape models (OBJ); without it, built-in analog shapes are used.
    #[arg(long)]
    shapes: Option<PathBuf>,
    /// Output directory (one `l-r-c.obj` + `l-r-c.json` per model, `cube.json`,
    /// `contact_sheet.png`).
    #[arg(long)]
    out: PathBuf,
    /// Rebuild every model, even those found up to date.
    #[arg(long)]
    force: bool,
    /// Build (and list in cube.json) only the models at these coordinates, e.g. `1-5-5,9-9-5`
    /// (or `1,5,5`); a later full build reuses them.
    #[arg(long, value_name = "L-R-C,...")]
    only: Option<String>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Cube(args) => cube(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn set_threads(threads: Option<usize>) -> anyhow::Result<()> {
    if let Some(n) = threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build_global()
            .context("cannot set up the thread pool")?;
    }
    Ok(())
}

fn cube(args: CubeArgs) -> anyhow::Result<()> {
    set_threads(args.threads)?;
    let only = args
        .only
        .as_deref()
        .map(parse_coords)
        .transpose()
        .map_err(|e| anyhow::anyhow!("--only: {e}"))?;
    let spec = CubeSpec::load(&args.spec)?;
    if args.shapes.is_none() {
        eprintln!("no --shapes directory: using the built-in ANALOG shapes (not the real models)");
    }
    let opts = BuildOptions {
        shapes_dir: args.shapes.clone(),
        out_dir: args.out.clone(),
        force: args.force,
        only,
    };
    let selected = opts.only.is_some();
    let bar: OnceLock<ProgressBar> = OnceLock::new();
    let progress = |p: Progress| match p {
        Progress::Stage(s) => match bar.get() {
            Some(b) => b.set_message(s.to_string()),
            None => eprintln!("{s}"),
        },
        Progress::Planned { total, to_build } => {
            if selected {
                eprintln!("{total} models selected, {to_build} to build");
            } else {
                eprintln!("{total} models in the cube, {to_build} to build");
            }
            let b = ProgressBar::new(to_build as u64);
            b.set_style(
                ProgressStyle::with_template("{bar:40} {pos}/{len} models  {elapsed}  {msg}")
                    .expect("valid template"),
            );
            let _ = bar.set(b);
        }
        Progress::Built { stem } => {
            if let Some(b) = bar.get() {
                b.inc(1);
                b.set_message(stem.to_string());
            }
        }
    };
    let report = build_cube(&spec, &opts, &progress)
        .with_context(|| format!("building the cube of {}", args.spec.display()))?;
    if let Some(b) = bar.get() {
        b.finish_and_clear();
    }
    let s = &report.summary;
    println!(
        "{} models ({} bases, {} intermediates){}: {} built, {} up to date, {:.1} s",
        s.models,
        s.bases,
        s.morphs,
        if s.analog { " from ANALOG shapes" } else { "" },
        report.built,
        report.reused,
        report.seconds
    );
    for m in report.models.iter().filter(|m| m.stand_in.is_some()) {
        println!("note: {} is {}", m.stem, m.name);
    }
    println!(
        "volume change vs weight-interpolated parents: {:+.3} % .. {:+.3} %",
        100.0 * s.volume_change_range[0],
        100.0 * s.volume_change_range[1]
    );
    println!(
        "projection volume error (w = 0 vs S2): {:+.3} % .. {:+.3} %",
        100.0 * s.projection_volume_error_range[0],
        100.0 * s.projection_volume_error_range[1]
    );
    println!(
        "Hausdorff to S1: {:.4} .. {:.4}, to S2: {:.4} .. {:.4} (units of the size)",
        s.hausdorff_s1_range[0],
        s.hausdorff_s1_range[1],
        s.hausdorff_s2_range[0],
        s.hausdorff_s2_range[1]
    );
    println!(
        "relaxed faces: {} in {} models ({} still stretched); radial misses: {}; flipped faces: {}",
        s.relaxed_faces,
        s.models_with_relaxed_faces,
        s.stretched_after,
        s.radial_misses,
        s.flipped_faces
    );
    if s.not_closed.is_empty() && s.nonpositive_volume.is_empty() {
        println!("every model is closed with positive volume");
    } else {
        println!(
            "NOT closed: {:?}; non-positive volume: {:?}",
            s.not_closed, s.nonpositive_volume
        );
    }
    println!("wrote {}", args.out.join("cube.json").display());
    Ok(())
}
