//! `study`: the shapecube study harness.
//!
//! Subcommands (one enum variant and one function each):
//! - `study run SPEC --out DIR [--quick] [--only l-r-c,...] [--views x,y,z]`: the whole study
//!   of a study spec (e.g. `scenes/studies/paper.toml`): cube, renders, methods, tables, error
//!   and final cubes, plots, report. Resumes: current renders and estimates are kept.
//! - `study sweep SPEC --out DIR [--quick] [--only …] [--views …]`: a sensitivity sweep (the
//!   spec's `[sweep]`, e.g. `scenes/sweeps/phase.toml`): one study run per swept value, CEE
//!   against the value per method and layer, where each method stops being usable.
//! - `--shard K/N` (run and sweep): only image `i` with `i mod N = K` (K from 0); the rows go to
//!   `DIR/shards/K-of-N.json`, and `study report DIR…` merges the shards of one or more output
//!   directories into the tables, plots and report of one run.
//! - `study cube SPEC [--shapes DIR] --out DIR [--only L-R-C,...]`: build the shape hyper-cube
//!   (base models, morphed intermediates, `cube.json`, contact sheet), or only the models at the
//!   given coordinates. Without `--shapes` the built-in analog shapes are used and labelled as
//!   such. Resumes: up-to-date models are kept.
//! - `study scene SPEC --only L-R-C,... [--view x,y,z] [--quick] --out DIR`: the scene of each
//!   of those study images as a `render-scene` TOML (`DIR/l-r-c_view.toml`, the model's OBJ
//!   beside it), which renders the study's PNG and EXR byte for byte.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::OnceLock;

use analysis::study::cube::{BuildOptions, Progress, build_cube, parse_coords};
use analysis::study::scene_files::{SceneFilesOptions, write_scene_files};
use analysis::study::{
    RunOptions, RunProgress, Shard, StudyOutcome, StudySpec, View, merge, run_study, run_sweep,
};
use anyhow::Context;
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use renderer::error::about_file;

#[derive(Parser)]
#[command(name = "study", version, about = "shapecube study harness")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a whole study (cube, renders, methods, tables, plots, report) from a study spec.
    Run(RunArgs),
    /// Run a sensitivity sweep: the study once per value of the spec's `[sweep]` setting.
    Sweep(RunArgs),
    /// Merge the shards (`--shard K/N`) of a run or sweep into its tables, plots and report.
    Report(ReportArgs),
    /// Build the shape hyper-cube of a study spec (its `[cube]`, e.g. scenes/studies/paper.toml).
    Cube(CubeArgs),
    /// Write the scene of study images as render-scene TOML files (model OBJ beside them):
    /// `render-scene DIR/l-r-c_view.toml` gives the study's image byte for byte.
    Scene(SceneArgs),
}

#[derive(Args)]
struct SceneArgs {
    /// The study spec (TOML), e.g. scenes/studies/paper.toml.
    spec: PathBuf,
    /// Output directory: `l-r-c_view.toml` per image, `l-r-c.obj` per model, and `cube/`
    /// (the cube builder's, reused on a rerun).
    #[arg(long)]
    out: PathBuf,
    /// The models, by cube coordinates: `1-5-5,9-5-5` (or `1,5,5;9,5,5`).
    #[arg(long, value_name = "L-R-C,...")]
    only: String,
    /// The views: `x,y,z` (default: the spec's).
    #[arg(long, value_name = "V,...")]
    view: Option<String>,
    /// The scenes of a `--quick` run: the spec's [render.quick] resolution and samples.
    #[arg(long)]
    quick: bool,
    /// Worker threads for building the models (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
}

#[derive(Args)]
struct RunArgs {
    /// The study spec (TOML), e.g. scenes/studies/paper.toml.
    spec: PathBuf,
    /// Output directory (cube/, renders/, estimates/, plots/, tables and report).
    #[arg(long)]
    out: PathBuf,
    /// Smoke run: the spec's [render.quick] resolution and samples (256², 4 spp by default).
    #[arg(long)]
    quick: bool,
    /// Only these models, by cube coordinates: `1-5-5,9-5-5` (or `1,5,5;9,5,5`).
    #[arg(long)]
    only: Option<String>,
    /// Only these views: `x,y,z`.
    #[arg(long)]
    views: Option<String>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Only shard K of N (K from 0): image i is shard i mod N's. Merge with `study report`.
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
}

#[derive(Args)]
struct ReportArgs {
    /// Output directories holding shard files (`DIR/shards/K-of-N.json`).
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Where to write the merged tables, plots and report (default: the first directory).
    #[arg(long)]
    out: Option<PathBuf>,
}

#[derive(Args)]
struct CubeArgs {
    /// The study spec (TOML) whose `[cube]` is built, e.g. scenes/studies/paper.toml.
    spec: PathBuf,
    /// Directory of the base shape models (OBJ), instead of the spec's `study.shapes`; with
    /// neither, the built-in analog shapes are used.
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
        Command::Run(args) => run(args, false),
        Command::Sweep(args) => run(args, true),
        Command::Report(args) => report(args),
        Command::Cube(args) => cube(args),
        Command::Scene(args) => scene(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", format!("{e:#}").trim_end());
            ExitCode::FAILURE
        }
    }
}

fn set_threads(threads: Option<usize>) -> anyhow::Result<()> {
    renderer::threads::set_global(threads).map_err(anyhow::Error::msg)
}

/// The `--only L-R-C,...` selection, if given.
fn parse_only(text: Option<&str>) -> anyhow::Result<Option<Vec<[u8; 3]>>> {
    text.map(parse_coords)
        .transpose()
        .map_err(|e| anyhow::anyhow!("--only: {e}"))
}

/// A `--views`/`--view` list `x,y,z`, if given.
fn parse_views(option: &str, text: Option<&str>) -> anyhow::Result<Option<Vec<View>>> {
    text.map(|t| {
        t.split(',')
            .map(|v| {
                View::parse(v).ok_or_else(|| anyhow::anyhow!("{option}: {v:?} is not x, y or z"))
            })
            .collect::<anyhow::Result<Vec<View>>>()
    })
    .transpose()
}

/// Says so on stderr when the spec names no shapes directory: the models are then built-in
/// analogs, not the real ones.
fn warn_if_analog(spec: &StudySpec) {
    if spec.study.shapes.is_none() {
        eprintln!(
            "the spec names no shapes: using the built-in ANALOG shapes (not the real models)"
        );
    }
}

fn scene(args: SceneArgs) -> anyhow::Result<()> {
    set_threads(args.threads)?;
    let spec = StudySpec::load(&args.spec)?;
    let cells = parse_coords(&args.only).map_err(|e| anyhow::anyhow!("--only: {e}"))?;
    let views =
        parse_views("--view", args.view.as_deref())?.unwrap_or_else(|| spec.study.views.clone());
    warn_if_analog(&spec);
    let opts = SceneFilesOptions {
        out_dir: args.out.clone(),
        quick: args.quick,
        cells,
        views,
    };
    let progress = |p: RunProgress| {
        if let RunProgress::Stage(s) = p {
            eprintln!("{s}");
        }
    };
    let written = write_scene_files(&spec, &args.spec, &opts, &progress)
        .map_err(|e| about_file(&args.spec, "writing the scenes of", e))?;
    for path in &written {
        println!("wrote {}", path.display());
    }
    println!(
        "render one with `render-scene {} --out DIR`",
        written[0].display()
    );
    Ok(())
}

fn run(args: RunArgs, sweep: bool) -> anyhow::Result<()> {
    set_threads(args.threads)?;
    let spec = StudySpec::load(&args.spec)?;
    match (sweep, spec.sweep.is_some()) {
        (false, true) => anyhow::bail!(
            "{} has a [sweep] part: run it with `study sweep` (or remove [sweep] to run its base study)",
            args.spec.display()
        ),
        (true, false) => anyhow::bail!(
            "{} has no [sweep] part: a plain study runs with `study run`",
            args.spec.display()
        ),
        _ => {}
    }
    let shard = args
        .shard
        .as_deref()
        .map(Shard::parse)
        .transpose()
        .map_err(|e| anyhow::anyhow!("--shard: {e}"))?;
    let only = parse_only(args.only.as_deref())?;
    let views = parse_views("--views", args.views.as_deref())?;
    warn_if_analog(&spec);
    let opts = RunOptions {
        out_dir: args.out.clone(),
        quick: args.quick,
        only,
        views,
        shard,
    };
    let what = if sweep { "sweep" } else { "study" };
    let outcome = with_progress(|progress| {
        if sweep {
            run_sweep(&spec, &args.spec, &opts, progress)
        } else {
            run_study(&spec, &args.spec, &opts, progress)
        }
    })
    .map_err(|e| about_file(&args.spec, &format!("running the {what}"), e))?;
    print_outcome(&outcome);
    match shard {
        Some(s) => println!(
            "wrote shard {s}: {}; merge every shard with `study report {}`",
            analysis::study::shard::ShardFile::path(&args.out, s).display(),
            args.out.display()
        ),
        None => println!("wrote {}", args.out.join("report.html").display()),
    }
    fail_on_failures(&outcome)
}

fn report(args: ReportArgs) -> anyhow::Result<()> {
    let out = args.out.clone().unwrap_or_else(|| args.dirs[0].clone());
    let outcome = with_progress(|progress| merge(&args.dirs, &out, progress))
        .context("merging the shards")?;
    print_outcome(&outcome);
    println!("wrote {}", out.join("report.html").display());
    fail_on_failures(&outcome)
}

fn print_outcome(outcome: &StudyOutcome) {
    let t = outcome.timings;
    println!(
        "{} images ({} rendered now), {} rows ({} estimated now); cube {:.1} s, renders {:.1} s, methods {:.1} s, report {:.1} s, total {:.1} s",
        outcome.images,
        outcome.rendered,
        outcome.rows,
        outcome.estimated,
        t.cube,
        t.render,
        t.methods,
        t.report,
        t.total
    );
}

fn fail_on_failures(outcome: &StudyOutcome) -> anyhow::Result<()> {
    if !outcome.failures.is_empty() {
        for (name, e) in &outcome.failures {
            eprintln!("failed: {name}: {e}");
        }
        anyhow::bail!("{} image(s) failed", outcome.failures.len());
    }
    Ok(())
}

/// Runs `f` with a progress bar on stderr.
fn with_progress<T>(
    f: impl FnOnce(&(dyn Fn(RunProgress) + Sync)) -> analysis::Result<T>,
) -> analysis::Result<T> {
    let bar: OnceLock<ProgressBar> = OnceLock::new();
    let stage: std::sync::Mutex<String> = std::sync::Mutex::new(String::new());
    let progress = |p: RunProgress| match p {
        RunProgress::Stage(s) => {
            if let Some(b) = bar.get() {
                b.set_position(0);
                b.set_message(s.to_string());
            } else {
                eprintln!("{s}");
            }
            *stage.lock().expect("not poisoned") = s.to_string();
        }
        RunProgress::Images { total, to_render } => {
            eprintln!("{total} images, {to_render} to render");
            let b = ProgressBar::new(total as u64);
            b.set_style(
                ProgressStyle::with_template(
                    "{msg:12} {bar:40} {pos}/{len} images  {elapsed} (ETA {eta})",
                )
                .expect("valid template"),
            );
            b.set_message(stage.lock().expect("not poisoned").clone());
            let _ = bar.set(b);
        }
        RunProgress::Image { .. } => {
            if let Some(b) = bar.get() {
                b.inc(1);
            }
        }
    };
    let r = f(&progress);
    if let Some(b) = bar.get() {
        b.finish_and_clear();
    }
    r
}

fn cube(args: CubeArgs) -> anyhow::Result<()> {
    set_threads(args.threads)?;
    let only = parse_only(args.only.as_deref())?;
    let study = StudySpec::load(&args.spec)?;
    let shapes = args.shapes.clone().or_else(|| study.shapes_dir(&args.spec));
    let spec = study.cube;
    if shapes.is_none() {
        eprintln!("no shapes directory: using the built-in ANALOG shapes (not the real models)");
    }
    let opts = BuildOptions {
        shapes_dir: shapes,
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
        .map_err(|e| about_file(&args.spec, "building the cube of", e))?;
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
