//! `analyze IMAGE... [--methods cob,iwc,cls,ef] [--json | --csv] [--phase-deg A --azimuth-deg Z]`
//!
//! Runs centroiding methods on PNG (8/16-bit), JPEG or EXR images and prints one result per image and
//! method (docs/conventions.md §6). Each image's sidecar (same stem, `.json`) gives the lighting, the
//! focal length, the body's size and the true centre; command-line values override it.
//!
//! `--methods cbc --shape-model FILE` correlates with a render of the assumed shape model at each
//! image's recorded geometry (camera, Sun, attitude: the sidecar must record them), with the
//! a-priori errors and the template's BRDF of the `--cbc-*` options.
//!
//! `--methods auto --selector FILE` classifies each image's shape from its features and runs the
//! method the selector (a study's `selector.json`) chooses for it; the result names the method
//! chosen and the cube cell predicted (`chosen_method`, `predicted_cell`).
//!
//! `--undistort` moves each estimate through the inverse of the lens model the sidecar records
//! (docs/conventions.md §1) to where a pinhole with the same intrinsics would image it, and
//! states its error against the sidecar's `com_px_pinhole`: the estimates and errors are then
//! in the undistorted frame, which the output names (`frame`). Without it they are in the
//! image as taken (the distorted frame when the camera has a lens).

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context as _, Result, bail};
use clap::Parser;
use rayon::prelude::*;

use analysis::AnalysisError;
use analysis::methods::auto::Auto;
use analysis::methods::cbc::{ShapeModel, ShapePrior, Substitute};
use analysis::methods::{self, Context, DEFAULT_METHODS, Method, Options, REGISTRY};
use analysis::overlay::write_overlay;
use analysis::result::{EstimateRecord, MethodResult};
use analysis::selection::Selector;
use analysis::selection::selector::cell_name;
use analysis::sidecar::Sidecar;
use analysis::{Lighting, read_image};

#[derive(Parser, Debug)]
#[command(
    name = "analyze",
    version,
    about = "Estimate a small body's centre in images with CoB, IWC, CLS, EF and (given its shape model) CbC",
    after_help = "Methods (--list-methods describes them): cob, cob-raw, iwc, iwc-raw, cls, \
                  cls-bin, ef, ef-algebraic, ef-trim, cob-pc, iwc-pc, cob-pc-ls, iwc-pc-ls, cbc \
                  (with --shape-model), auto and auto-all (with --selector).\n\
                  A method that cannot estimate reports an `error` and its `error_code`, and no \
                  numbers; the exit status is non-zero only when an image or sidecar cannot be read."
)]
struct Args {
    /// Images to analyse (.png 8/16-bit, .jpg, .exr); each one's sidecar NAME.json is read if
    /// present.
    #[arg(required_unless_present = "list_methods")]
    images: Vec<PathBuf>,
    /// List the methods (name, paper form or project variant, description) and exit.
    #[arg(long)]
    list_methods: bool,
    /// Comma-separated methods to run.
    #[arg(long, value_delimiter = ',', default_values_t = DEFAULT_METHODS.iter().map(|s| s.to_string()))]
    methods: Vec<String>,
    /// Print a JSON array of results.
    #[arg(long, conflicts_with = "csv")]
    json: bool,
    /// Print a CSV table with a header row.
    #[arg(long)]
    csv: bool,
    /// Phase angle in degrees (overrides the sidecar; needs --azimuth-deg).
    #[arg(long, requires = "azimuth_deg", allow_negative_numbers = true)]
    phase_deg: Option<f64>,
    /// Sun azimuth in degrees, from image +u toward image up (overrides the sidecar).
    #[arg(long, requires = "phase_deg", allow_negative_numbers = true)]
    azimuth_deg: Option<f64>,
    /// Focal length in pixels, for the range estimate (overrides the sidecar).
    #[arg(long)]
    f_px: Option<f64>,
    /// The body's radius in the scene's unit, for the range estimate (overrides the sidecar).
    #[arg(long)]
    body_radius: Option<f64>,
    /// A fixed background level for cob/iwc, subtracted over the whole frame, in place of the
    /// level they measure from the image (the raw forms cob-raw/iwc-raw ignore it).
    #[arg(long)]
    background: Option<f32>,
    /// The assumed shape model CbC correlates with (any mesh format the renderer reads: OBJ, PLY,
    /// ICQ, plate tables), in the frame the sidecar's attitude refers to.
    #[arg(long, value_name = "FILE")]
    shape_model: Option<PathBuf>,
    /// The template's reflectance model as JSON (e.g. '{"model": "lambert", "albedo": 0.2}');
    /// default: the scene's, from the sidecar.
    #[arg(long, value_name = "JSON")]
    cbc_brdf: Option<String>,
    /// The a-priori range over the recorded one (CbC renders its template there, then searches
    /// the scale).
    #[arg(long, default_value_t = 1.0)]
    cbc_range_scale: f64,
    /// The a-priori attitude's error in degrees, a rotation about an axis drawn from
    /// --cbc-attitude-seed.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    cbc_attitude_deg: f64,
    /// Seed of the attitude error's axis.
    #[arg(long, default_value_t = 0)]
    cbc_attitude_seed: u64,
    /// Correlate with a stand-in for the shape model instead: the sphere of its volume or the
    /// ellipsoid of its inertia, about its centre of mass.
    #[arg(long, value_enum)]
    cbc_substitute: Option<SubstituteArg>,
    /// The selector `auto` and `auto-all` choose their method with: a study's `selector.json`
    /// (or `selector-all.json`).
    #[arg(long, value_name = "FILE")]
    selector: Option<PathBuf>,
    /// Map each estimate through the inverse of the sidecar's lens model and state its error
    /// against the pinhole projection of the centre of mass (`com_px_pinhole`): results in the
    /// undistorted frame. A pinhole camera's estimates are unchanged.
    #[arg(long)]
    undistort: bool,
    /// Write each image with the estimates (red) and the true centre (green cross) to DIR.
    #[arg(long, value_name = "DIR")]
    overlay: Option<PathBuf>,
}

/// `--cbc-substitute`.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum SubstituteArg {
    /// The sphere of the model's volume.
    Sphere,
    /// The ellipsoid of the model's mass and principal moments of inertia.
    Ellipsoid,
}

/// The results for one image, or why the image could not be read.
struct ImageOutcome {
    results: Vec<MethodResult>,
    unreadable: Option<String>,
}

fn main() {
    if let Err(e) = run() {
        eprintln!("analyze: {}", format!("{e:#}").trim_end());
        std::process::exit(1);
    }
}

fn run() -> Result<()> {
    let args = Args::parse();
    if args.list_methods {
        for e in REGISTRY {
            println!("{:13} {:8} {}", e.name, e.form(), e.description);
        }
        return Ok(());
    }
    let options = Options {
        background: args.background,
    };
    let methods: Vec<Box<dyn Method>> = args
        .methods
        .iter()
        .map(|name| methods::by_name(name.trim(), &options))
        .collect::<Result<_, _>>()?;
    let shape = shape_prior(&args)?;
    let selector = selector(&args)?;
    if let Some(dir) = &args.overlay {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create overlay directory {}", dir.display()))?;
    }
    let outcomes: Vec<ImageOutcome> = args
        .images
        .par_iter()
        .map(|path| analyse(path, &methods, &args, shape.as_ref(), selector.as_ref()))
        .collect();

    let results: Vec<&MethodResult> = outcomes.iter().flat_map(|o| &o.results).collect();
    if args.json {
        if args.undistort {
            let tagged: Vec<serde_json::Value> = results
                .iter()
                .map(|r| {
                    let mut v = serde_json::to_value(r)?;
                    v["frame"] = UNDISTORTED_FRAME.into();
                    Ok(v)
                })
                .collect::<Result<_, serde_json::Error>>()?;
            println!("{}", serde_json::to_string_pretty(&tagged)?);
        } else {
            println!("{}", serde_json::to_string_pretty(&results)?);
        }
    } else if args.csv {
        let mut table = MethodResult::csv_table();
        if selector.is_some() {
            table = table
                .column("chosen_method", |r| {
                    r.chosen_method.clone().unwrap_or_default()
                })
                .column("predicted_cell", |r| {
                    r.predicted_cell.clone().unwrap_or_default()
                });
        }
        if args.undistort {
            table = table.column("frame", |_| UNDISTORTED_FRAME.to_string());
        }
        println!("{}", table.header());
        for r in &results {
            println!("{}", table.line(r));
        }
    } else {
        if args.undistort {
            println!(
                "estimates and cee_px in the undistorted frame (pinhole with the lens's intrinsics)"
            );
        }
        print_table(&results);
    }
    let failed: Vec<&str> = outcomes
        .iter()
        .filter_map(|o| o.unreadable.as_deref())
        .collect();
    if !failed.is_empty() {
        bail!(
            "{} of {} inputs could not be read:\n  {}",
            failed.len(),
            outcomes.len(),
            failed.join("\n  ")
        );
    }
    Ok(())
}

/// The assumed shape model and a-priori errors of the `--shape-model` and `--cbc-*` options.
fn shape_prior(args: &Args) -> Result<Option<Arc<ShapePrior>>> {
    let Some(path) = &args.shape_model else {
        return Ok(None);
    };
    let mut model = ShapeModel::load(path)?;
    if let Some(kind) = args.cbc_substitute {
        model = model.substitute(match kind {
            SubstituteArg::Sphere => Substitute::Sphere,
            SubstituteArg::Ellipsoid => Substitute::Ellipsoid,
        })?;
    }
    let brdf = args
        .cbc_brdf
        .as_deref()
        .map(|text| {
            serde_json::from_str(text)
                .with_context(|| format!("--cbc-brdf {text:?} is not a reflectance model"))
        })
        .transpose()?;
    let prior = ShapePrior {
        brdf,
        range_scale: args.cbc_range_scale,
        attitude_error_deg: args.cbc_attitude_deg,
        attitude_seed: args.cbc_attitude_seed,
        ..ShapePrior::new(Arc::new(model))
    };
    prior.check()?;
    Ok(Some(Arc::new(prior)))
}

/// The `--selector` file, read and checked. Without one, `auto` and `auto-all` decline every
/// image (`no_selector`), as CbC does without a shape model.
fn selector(args: &Args) -> Result<Option<Arc<Selector>>> {
    args.selector
        .as_deref()
        .map(|path| {
            let s = Selector::load(path, |m| methods::entry(m).map(|e| e.version))?;
            Ok(Arc::new(s))
        })
        .transpose()
}

/// The largest difference between the image's phase angle and the selector's training phase,
/// degrees, at which the selector still applies.
const SELECTOR_PHASE_TOLERANCE_DEG: f64 = 1.0;

/// Whether `method` renders the body at the image's geometry (and so needs it).
fn needs_geometry(method: &dyn Method) -> bool {
    methods::uses_shape_model(method.name())
}

fn analyse(
    path: &Path,
    methods: &[Box<dyn Method>],
    args: &Args,
    shape: Option<&Arc<ShapePrior>>,
    selector: Option<&Arc<Selector>>,
) -> ImageOutcome {
    let name = path.display().to_string();
    let failure = |error: AnalysisError| ImageOutcome {
        results: methods
            .iter()
            .map(|m| MethodResult::failed(&name, m.name(), &error))
            .collect(),
        unreadable: Some(error.to_string()),
    };
    let image = match read_image(path) {
        Ok(img) => img,
        Err(e) => return failure(e.into()),
    };
    let beside = match Sidecar::beside(path) {
        Ok(s) => s,
        Err(e) => return failure(e.into()),
    };
    let found = beside.is_some();
    let sidecar = beside.unwrap_or_default();
    let mut ctx = Context::from_sidecar(&sidecar);
    // The geometry is read only for the methods that need it, so that a sidecar without it
    // still serves the others; its problem is reported as theirs and makes the run fail.
    let mut geometry_error: Option<AnalysisError> = None;
    if methods.iter().any(|m| needs_geometry(m.as_ref())) {
        let sidecar_path = analysis::sidecar::sidecar_path(path);
        let geometry = if found {
            Context::with_geometry_from_sidecar(&sidecar, &sidecar_path)
        } else {
            Err(AnalysisError::Sidecar {
                path: sidecar_path,
                message: "not found: CbC renders its template at the image's recorded geometry"
                    .into(),
            })
        };
        match geometry {
            Ok(c) => ctx.scene = c.scene,
            Err(e) => geometry_error = Some(e),
        }
        ctx.shape = shape.cloned();
    }
    if let (Some(phase), Some(az)) = (args.phase_deg, args.azimuth_deg) {
        ctx.lighting = Some(Lighting::new(phase, az));
    }
    ctx.f_px = args.f_px.or(ctx.f_px);
    ctx.body_radius = args.body_radius.or(ctx.body_radius);
    ctx.selector = selector.cloned();
    // A selector's final cube holds at the phase angle it was trained at.
    let selector_error = selector.and_then(|s| {
        let phase = ctx.lighting.map(|l| l.phase_deg)?;
        let trained = s.trained_on.phase_deg;
        ((phase - trained).abs() > SELECTOR_PHASE_TOLERANCE_DEG).then(|| {
            AnalysisError::Invalid(format!(
                "the image's phase angle is {phase:.1}°, the selector was trained at {trained:.1}° \
             (study {:?}): its choices do not hold here",
                s.trained_on.study
            ))
        })
    });
    let ctx: Context = ctx;
    // The estimates (and seconds) of the methods run so far on this image: a selection method
    // whose choice is among them takes that estimate rather than running the method again.
    let mut done: Vec<(&'static str, EstimateOutcome, f64)> = Vec::new();
    let results: Vec<MethodResult> = methods
        .iter()
        .map(|m| {
            if let Some(e) = geometry_error
                .as_ref()
                .filter(|_| needs_geometry(m.as_ref()))
            {
                return MethodResult::failed(&name, m.name(), e);
            }
            let selecting = methods::is_selection(m.name());
            if let Some(e) = selector_error.as_ref().filter(|_| selecting) {
                return MethodResult::failed(&name, m.name(), e);
            }
            let start = Instant::now();
            // A selection method's choice comes with its estimate (the features once); its
            // seconds are its own and the chosen method's, as in a study.
            let mut reused = 0.0;
            let (choice, outcome) = if selecting {
                Auto::choose_and_estimate_with(&image, &ctx, |chosen| {
                    // The selection runs its method with the default options: the estimates
                    // made with a given background (`--background`) are not its.
                    if args.background.is_some() {
                        return None;
                    }
                    let (_, outcome, seconds) = done.iter().find(|d| d.0 == chosen)?;
                    reused = *seconds;
                    Some(*outcome)
                })
            } else {
                (None, m.estimate(&image, &ctx))
            };
            let seconds = start.elapsed().as_secs_f64() + reused;
            if !selecting {
                done.push((m.name(), outcome, seconds));
            }
            let mut result = if args.undistort {
                undistorted_result(&name, m.name(), outcome, &ctx, &sidecar, seconds)
            } else {
                MethodResult::new(&name, m.name(), &outcome, &ctx, sidecar.com_px, seconds)
            };
            if let Some(choice) = choice {
                result.chosen_method = Some(choice.method);
                result.predicted_cell = Some(cell_name(choice.predicted_cell));
            }
            result
        })
        .collect();
    if let Some(dir) = &args.overlay {
        let stem = path.file_stem().unwrap_or_default().to_string_lossy();
        let out = dir.join(format!("{stem}.png"));
        if let Err(e) = write_overlay(&image, &results, sidecar.com_px, &out) {
            return ImageOutcome {
                results,
                unreadable: Some(format!("overlay {}: {e}", out.display())),
            };
        }
    }
    ImageOutcome {
        results,
        unreadable: geometry_error.map(|e| e.to_string()),
    }
}

/// A method's estimate for one image, or why there is none.
type EstimateOutcome = std::result::Result<methods::Estimate, analysis::Refusal>;

/// How `--undistort`'s output names its frame.
const UNDISTORTED_FRAME: &str = "undistorted";

/// The result of `outcome` moved to the undistorted frame of the sidecar's lens (a pinhole
/// camera's unchanged), its error against the pinhole projection of the centre of mass; an
/// estimate the inverse model does not converge at is reported as an error.
fn undistorted_result(
    name: &str,
    method: &str,
    outcome: std::result::Result<methods::Estimate, analysis::Refusal>,
    ctx: &Context,
    sidecar: &Sidecar,
    seconds: f64,
) -> MethodResult {
    let Some(lens) = sidecar.lens else {
        return MethodResult::new(name, method, &outcome, ctx, sidecar.com_px, seconds);
    };
    let truth = sidecar.com_px_pinhole;
    match outcome {
        Ok(e) => match lens.undistorted_pixel([e.u, e.v]) {
            Some([u, v]) => {
                let moved = Ok(methods::Estimate { u, v, ..e });
                MethodResult::new(name, method, &moved, ctx, truth, seconds)
            }
            None => {
                let message = format!(
                    "the estimate ({:.3}, {:.3}) does not undistort: the {} model's inverse does not converge there",
                    e.u,
                    e.v,
                    lens.distortion.name()
                );
                let record = EstimateRecord {
                    background: e.background,
                    ..EstimateRecord::refused("undistort", message)
                };
                MethodResult::of_record(name, method, record, seconds)
            }
        },
        Err(_) => MethodResult::new(name, method, &outcome, ctx, truth, seconds),
    }
}

fn print_table(results: &[&MethodResult]) {
    let num = |x: Option<f64>, prec: usize| x.map_or("-".to_string(), |x| format!("{x:.prec$}"));
    let width = results
        .iter()
        .map(|r| r.image.len())
        .max()
        .unwrap_or(5)
        .max(5);
    println!(
        "{:width$}  {:12}  {:>10}  {:>10}  {:>9}  {:>11}  {:>8}  {:>8}  error / note",
        "image", "method", "u", "v", "radius_px", "range", "cee_px", "seconds"
    );
    for r in results {
        println!(
            "{:width$}  {:12}  {:>10}  {:>10}  {:>9}  {:>11}  {:>8}  {:>8.4}  {}",
            r.image,
            r.method,
            num(r.u, 3),
            num(r.v, 3),
            num(r.radius_px, 2),
            num(r.range, 4),
            num(r.cee_px, 3),
            r.seconds,
            match (&r.chosen_method, &r.predicted_cell, &r.error) {
                (_, _, Some(e)) => e.clone(),
                (Some(m), Some(c), None) => format!("chose {m} (predicted cell {c})"),
                _ => String::new(),
            }
        );
    }
}
