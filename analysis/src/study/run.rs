//! `study run`: from the spec to the report, in four timed stages.
//!
//! 1. **cube**: build or reuse the shape cube in `OUT/cube/` ([`build_cube`]);
//! 2. **render**: every model × view into `OUT/renders/` ([`ImageJob::render`]), in parallel,
//!    skipping current renders;
//! 3. **methods**: every method on every image ([`analyse`]), reusing `OUT/estimates/`;
//! 4. **report**: `results.csv/json`, error cubes, final cubes, plots, `report.md/html`.
//!
//! Every file is written atomically, so a killed run leaves only complete files and a rerun
//! does only what is missing. A failing image (unreadable model, render error) does not stop
//! the others: it is listed in the outcome and the report, and the run then fails.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use rayon::prelude::*;
use serde::Serialize;

use super::cube::spec::Coord;
use super::cube::{BuildOptions, CubeReport, ModelRecord, Progress, build_cube};
use super::cubes::{ErrorCube, FinalCell, error_cubes, final_cube};
use super::estimates::{MethodSet, analyse, is_paper_form};
use super::images::ImageJob;
use super::spec::{RenderPlan, StudySpec};
use super::table::{Row, write_json, write_results};
use super::view::View;
use super::{plots, report};
use crate::error::Result;
use renderer::sidecar::Sidecar;

/// What to run of a study, and where.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// The output directory.
    pub out_dir: PathBuf,
    /// Smoke run: the spec's `[render.quick]` resolution and samples.
    pub quick: bool,
    /// Only these models (cube coordinates).
    pub only: Option<Vec<Coord>>,
    /// Only these views (default: the spec's).
    pub views: Option<Vec<View>>,
}

/// Progress reports of [`run_study`].
#[derive(Clone, Copy, Debug)]
pub enum RunProgress<'a> {
    /// A stage begins.
    Stage(&'a str),
    /// The images are known: `total`, of which `to_render` need rendering.
    Images {
        /// Images in the run.
        total: usize,
        /// Images without a current render.
        to_render: usize,
    },
    /// One image finished a stage (rendered or analysed).
    Image {
        /// Its name.
        name: &'a str,
    },
}

/// Wall-clock seconds of each stage.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Timings {
    /// Building or checking the cube.
    pub cube: f64,
    /// Rendering.
    pub render: f64,
    /// The methods.
    pub methods: f64,
    /// Tables, plots and the report.
    pub report: f64,
    /// All of it.
    pub total: f64,
}

/// What a run did.
#[derive(Clone, Debug, Serialize)]
pub struct StudyOutcome {
    /// Images in the run.
    pub images: usize,
    /// Images rendered now (the rest were current).
    pub rendered: usize,
    /// Method results computed now (the rest came from the store).
    pub estimated: usize,
    /// Rows of the results table.
    pub rows: usize,
    /// Images that failed, with the error.
    pub failures: Vec<(String, String)>,
    /// Stage times.
    pub timings: Timings,
    /// The output directory.
    pub out_dir: PathBuf,
}

/// Everything the tables, plots and report are made from.
pub struct StudyResults<'a> {
    /// The spec.
    pub spec: &'a StudySpec,
    /// The render plan used (quick or full).
    pub plan: &'a RenderPlan,
    /// The cube's report (names, kinds, shape measures).
    pub cube: &'a CubeReport,
    /// The views run.
    pub views: &'a [View],
    /// The methods run, in order.
    pub methods: &'a [String],
    /// One row per model × view × method.
    pub rows: &'a [Row],
    /// Error cubes (per method: views, then the mean).
    pub cubes: &'a [ErrorCube],
    /// The final cube over the paper's methods.
    pub final_paper: &'a [FinalCell],
    /// The final cube over every method run.
    pub final_all: &'a [FinalCell],
    /// Images that failed.
    pub failures: &'a [(String, String)],
    /// Stage times so far.
    pub timings: Timings,
    /// Whether this is a `--quick` run.
    pub quick: bool,
}

/// Runs the study `spec` (read from `spec_path`) as `opts` says.
pub fn run_study(
    spec: &StudySpec,
    spec_path: &Path,
    opts: &RunOptions,
    progress: &(dyn Fn(RunProgress) + Sync),
) -> Result<StudyOutcome> {
    let t_start = Instant::now();
    let out = &opts.out_dir;
    let cube_dir = out.join("cube");
    let renders = out.join("renders");
    let estimates = out.join("estimates");
    for d in [&cube_dir, &renders, &estimates] {
        std::fs::create_dir_all(d).map_err(|e| crate::AnalysisError::io(d, e))?;
    }
    let plan = if opts.quick {
        spec.render.quick()
    } else {
        spec.render.clone()
    };
    let views: Vec<View> = opts
        .views
        .clone()
        .unwrap_or_else(|| spec.study.views.clone());
    let set = MethodSet::new(&spec.methods.run)?;

    // 1. The cube.
    progress(RunProgress::Stage("shape cube"));
    let t0 = Instant::now();
    let build = BuildOptions {
        shapes_dir: spec.shapes_dir(spec_path),
        out_dir: cube_dir.clone(),
        force: false,
        only: opts.only.clone(),
    };
    let cube = build_cube(&spec.cube, &build, &|p| {
        if let Progress::Stage(s) = p {
            progress(RunProgress::Stage(s));
        }
    })?;
    let cube_seconds = t0.elapsed().as_secs_f64();
    // With `only`, the builder has built (and reports) just those models.
    let models: Vec<&ModelRecord> = cube.models.iter().collect();
    let jobs: Vec<ImageJob> = models
        .iter()
        .flat_map(|m| views.iter().map(|&v| ImageJob::new(m, &cube_dir, v, &plan)))
        .collect();

    // 2. Renders.
    progress(RunProgress::Stage("rendering"));
    let t1 = Instant::now();
    // Each sidecar is read once: to find the current renders, and then for the methods.
    let current: Vec<Option<Sidecar>> = jobs
        .par_iter()
        .map(|j| j.current_render(&renders))
        .collect();
    let to_render = current.iter().filter(|s| s.is_none()).count();
    progress(RunProgress::Images {
        total: jobs.len(),
        to_render,
    });
    let radius = spec.cube.normalisation.radius;
    let rendered = AtomicUsize::new(0);
    let sidecars: Vec<std::result::Result<Sidecar, String>> = jobs
        .par_iter()
        .zip(current)
        .map(|(job, current)| {
            let r = match current {
                Some(s) => Ok(s),
                None => job.render(&plan, radius, spec_path, &renders).inspect(|_| {
                    rendered.fetch_add(1, Ordering::Relaxed);
                }),
            };
            progress(RunProgress::Image { name: &job.name });
            r.map_err(|e| e.to_string())
        })
        .collect();
    let render_seconds = t1.elapsed().as_secs_f64();

    // 3. Methods.
    progress(RunProgress::Stage("methods"));
    let t2 = Instant::now();
    let estimated = AtomicUsize::new(0);
    let analysed: Vec<std::result::Result<Vec<Row>, String>> = jobs
        .par_iter()
        .zip(&sidecars)
        .map(|(job, sidecar)| {
            let sidecar = sidecar.as_ref().map_err(Clone::clone)?;
            let r = analyse(job, sidecar, &set, &renders, &estimates);
            progress(RunProgress::Image { name: &job.name });
            let (rows, n) = r.map_err(|e| e.to_string())?;
            estimated.fetch_add(n, Ordering::Relaxed);
            Ok(rows)
        })
        .collect();
    let methods_seconds = t2.elapsed().as_secs_f64();
    let mut rows = Vec::new();
    let mut failures = Vec::new();
    for (job, r) in jobs.iter().zip(analysed) {
        match r {
            Ok(mut r) => rows.append(&mut r),
            Err(e) => failures.push((job.name.clone(), e)),
        }
    }

    // 4. Tables, plots, report.
    progress(RunProgress::Stage("tables, plots and report"));
    let t3 = Instant::now();
    let methods = spec.methods.run.clone();
    let paper: Vec<String> = methods
        .iter()
        .filter(|m| is_paper_form(m))
        .cloned()
        .collect();
    let cubes = error_cubes(&rows, &methods, &views);
    let final_paper = final_cube(&cubes, &paper);
    let final_all = final_cube(&cubes, &methods);
    write_results(out, &rows)?;
    write_json(&out.join("error_cubes.json"), &cubes)?;
    write_json(
        &out.join("final_cube.json"),
        &serde_json::json!({"paper_methods": final_paper, "all_methods": final_all}),
    )?;
    super::export::write_cube_tables(out, &cubes, &final_paper, &final_all, &methods)?;
    let mut timings = Timings {
        cube: cube_seconds,
        render: render_seconds,
        methods: methods_seconds,
        report: 0.0,
        total: 0.0,
    };
    let results = StudyResults {
        spec,
        plan: &plan,
        cube: &cube,
        views: &views,
        methods: &methods,
        rows: &rows,
        cubes: &cubes,
        final_paper: &final_paper,
        final_all: &final_all,
        failures: &failures,
        timings,
        quick: opts.quick,
    };
    let figures = plots::write_all(out, &results, &renders)?;
    timings.report = t3.elapsed().as_secs_f64();
    timings.total = t_start.elapsed().as_secs_f64();
    let results = StudyResults { timings, ..results };
    report::write(out, &results, &figures)?;
    let outcome = StudyOutcome {
        images: jobs.len(),
        rendered: rendered.into_inner(),
        estimated: estimated.into_inner(),
        rows: rows.len(),
        failures,
        timings,
        out_dir: out.clone(),
    };
    write_json(&out.join("run.json"), &outcome)?;
    Ok(outcome)
}
