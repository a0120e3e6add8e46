//! `render-scene SCENE.toml... [--out DIR] [--spp N] [--threads N] [--quiet] [--resolved]`
//!
//! With `--resolved`, prints each scene fully resolved (defaults filled in, Sun direction,
//! camera frame, mesh path and centre of mass) as one line of JSON and renders nothing.
//!
//! Renders every scene given into `DIR/NAME.exr`, `DIR/NAME.png` and `DIR/NAME.json`, with a
//! progress bar per image and one summary line per image. A scene that fails is reported and
//! the others still render; the exit status is non-zero if any failed.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Result;
use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};
use renderer::error::about_file;
use renderer::render::{RenderOptions, render_world};
use renderer::scene::SceneSpec;
use renderer::world::World;

#[derive(Parser, Debug)]
#[command(
    version,
    about = "Render small-body scenes with shapecube's path tracer"
)]
struct Args {
    /// Scene files (TOML).
    #[arg(required = true)]
    scenes: Vec<PathBuf>,
    /// Output directory.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Samples per pixel, overriding every scene's `render.spp`.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1_048_576))]
    spp: Option<u32>,
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1024))]
    threads: Option<u32>,
    /// No progress bars.
    #[arg(long)]
    quiet: bool,
    /// Print each scene resolved, as one JSON line, instead of rendering it.
    #[arg(long)]
    resolved: bool,
}

fn main() -> ExitCode {
    let args = Args::parse();
    if let Err(e) = renderer::threads::set_global(args.threads.map(|n| n as usize)) {
        eprintln!("error: {e}");
        return ExitCode::FAILURE;
    }
    let mut failures = 0;
    for scene in &args.scenes {
        let done = if args.resolved {
            print_resolved(scene)
        } else {
            render_one(scene, &args)
        };
        if let Err(e) = done {
            failures += 1;
            eprintln!("error: {}", format!("{e:#}").trim_end());
        }
    }
    if failures > 0 {
        eprintln!("{failures} of {} scene(s) failed", args.scenes.len());
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}

fn print_resolved(path: &Path) -> Result<()> {
    let spec = SceneSpec::load(path)?;
    let world = World::new(spec).map_err(|e| about_file(path, "preparing", e))?;
    println!("{}", serde_json::to_string(&world.resolved())?);
    Ok(())
}

fn render_one(path: &Path, args: &Args) -> Result<()> {
    let spec = SceneSpec::load(path)?;
    let world = World::new(spec).map_err(|e| about_file(path, "preparing", e))?;
    let spp = args.spp.unwrap_or(world.spec.render.spp);
    let pixel_passes = world.camera.width as u64
        * world.camera.height as u64
        * renderer::integrator::pass_count(&world, spp);
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::new(pixel_passes);
        b.set_style(
            ProgressStyle::with_template(
                "{prefix:>24} [{bar:40}] {percent:>3}% {elapsed_precise} eta {eta}",
            )
            .expect("static template")
            .progress_chars("=> "),
        );
        b.set_prefix(world.spec.name.clone());
        b
    };
    let options = RenderOptions {
        out_dir: args.out.clone(),
        spp: args.spp,
        model_metadata: None,
    };
    let summary = render_world(&world, &options, &|n| bar.inc(n))
        .map_err(|e| about_file(path, "rendering", e))?;
    bar.finish_and_clear();
    for w in &summary.warnings {
        eprintln!("warning: {}: {w}", path.display());
    }
    let sampling = &summary.sidecar.sampling;
    let adaptive = sampling
        .as_ref()
        .filter(|_| world.spec.render.is_adaptive());
    let samples = match adaptive {
        Some(s) => format!(
            "adaptive ≤ {} spp (mean {:.1}, {:.1} on the body; CoB ± {:.4} px, IWC ± {:.4} px)",
            s.spp_max,
            s.mean_spp,
            s.mean_spp_on_body,
            s.cob_error_px[0].hypot(s.cob_error_px[1]),
            s.iwc_error_px[0].hypot(s.iwc_error_px[1])
        ),
        None => format!("{} spp", summary.spp),
    };
    println!(
        "{}: {:.2} s, {}×{} px, {samples}, {:.1} Mrays ({:.2} Mrays/s), {} bounce(s) -> {}",
        summary.name,
        summary.seconds,
        world.camera.width,
        world.camera.height,
        summary.rays.total() as f64 / 1e6,
        summary.mrays_per_second(),
        world.spec.render.max_bounces,
        summary.files[0].with_extension("{exr,png,json}").display()
    );
    if let Some(t) = &summary.sidecar.timings {
        println!("  {}", stage_seconds(t));
    }
    Ok(())
}

/// The stages' seconds of a render, on one line: `load 1.23 s, BVH …, render … s`.
fn stage_seconds(t: &renderer::sidecar::TimingsRecord) -> String {
    let mut parts = Vec::new();
    for (name, value) in [
        ("load", t.load_s),
        ("mass properties", t.mass_properties_s),
        ("BVH", t.bvh_s),
        ("horizon map", t.horizon_setup_s),
    ] {
        if let Some(v) = value {
            parts.push(format!("{name} {v:.2} s"));
        }
    }
    if let (Some(cpu), Some(probed), Some(faces)) = (
        t.horizon_probe_cpu_s,
        t.horizon_entries_probed,
        t.horizon_faces,
    ) {
        parts.push(format!(
            "horizon probes {cpu:.2} CPU s ({probed} entries for {faces} faces)"
        ));
    }
    parts.push(format!("render {:.2} s", t.render_s));
    format!("stages: {}", parts.join(", "))
}
