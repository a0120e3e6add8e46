//! `study run`: from the spec to the report, in four timed stages.
//!
//! 1. **cube**: build or reuse the shape cube in `OUT/cube/` ([`build_cube`](super::cube::build_cube));
//! 2. **render**: every model × view into `OUT/renders/` ([`StudyImage::render`]), in parallel,
//!    skipping current renders;
//! 3. **methods**: every method on every image ([`analyse`](super::estimates::analyse)), reusing `OUT/estimates/`;
//! 4. **report**: the selection methods' evaluation ([`selection`](super::selection)),
//!    `results.csv/json`, error cubes, final cubes, plots, `report.md/html`.
//!
//! Every file is written atomically, so a killed run leaves only complete files and a rerun
//! does only what is missing. With `--shard K/N` only the share of the images [`Shard`](super::options::Shard) names
//! is rendered and analysed, and its rows are written to `OUT/shards/` for `study report`
//! (stage 4 then runs there, on the rows of every shard). A failing image (unreadable model, render error) does not stop
//! the others: it is listed in the outcome and the report, and the run then fails.

use std::path::Path;
use std::time::Instant;

use super::cube::CubeReport;
use super::error_cubes::{error_cubes, final_cube};
use super::estimates::{MethodSet, is_paper_form};
use super::executor::{
    PlanStore, StoredImage, collect_rows, create_dirs, cube_for, execute, tasks_names,
};
use super::images::StudyImage;
pub use super::options::{RunOptions, RunProgress};
pub use super::outcome::{StudyOutcome, Timings};
pub use super::results::StudyResults;
use super::shard::write_shard;
use super::spec::{RenderPlan, StudySpec, plan_of};
use super::table::{Row, write_results, write_timings};
use super::view::View;
use super::{plots, report};
use crate::atomic_write;
use crate::error::Result;

/// Runs the study `spec` (read from `spec_path`) as `opts` says.
pub fn run_study(
    spec: &StudySpec,
    spec_path: &Path,
    opts: &RunOptions,
    progress: &(dyn Fn(RunProgress) + Sync),
) -> Result<StudyOutcome> {
    if spec.knowledge.is_some() {
        return super::knowledge::run_knowledge(spec, spec_path, opts, progress);
    }
    let t_start = Instant::now();
    let out = &opts.out_dir;
    let cube_dir = out.join("cube");
    let renders = out.join("renders");
    let estimates = out.join("estimates");
    create_dirs(&[&cube_dir, &renders, &estimates])?;
    super::stale::remove_stale_temporaries(out)?;
    let plan = plan_of(spec, opts.quick);
    let views: Vec<View> = opts
        .views
        .clone()
        .unwrap_or_else(|| spec.study.views.clone());
    let set = MethodSet::new(&spec.methods.run)?;

    // 1. The cube.
    let t0 = Instant::now();
    let shapes_dir = spec.shapes_dir(spec_path);
    let cube = cube_for(
        spec,
        shapes_dir.clone(),
        &cube_dir,
        opts.only.clone(),
        progress,
    )?;
    let cube_seconds = t0.elapsed().as_secs_f64();
    // With `only`, the builder has built (and reports) just those models.
    let stores = [PlanStore {
        plan: plan.clone(),
        renders,
        estimates,
    }];
    let tasks: Vec<StoredImage> = cube
        .models
        .iter()
        .flat_map(|m| {
            views.iter().map(|&v| StoredImage {
                store: 0,
                image: StudyImage::new(m, &cube_dir, v, &plan),
            })
        })
        .collect();

    // 2 and 3. Renders and methods.
    let radius = spec.cube.normalisation.radius;
    let ex = execute(
        &tasks, &stores, opts.shard, &set, radius, spec_path, progress,
    );
    let timings = ex.timings(cube_seconds);
    if let Some(shard) = opts.shard {
        let names = tasks_names(&tasks);
        return write_shard(
            "run", spec, shapes_dir, opts, shard, names, ex, timings, t_start,
        );
    }
    let (rows, failures) = collect_rows(&tasks, ex.rows);
    let rows: Vec<Row> = rows.into_iter().flatten().collect();
    let outcome = StudyOutcome {
        images: ex.images,
        rendered: ex.rendered,
        estimated: ex.estimated,
        rows: rows.len(),
        failures,
        timings,
        out_dir: out.clone(),
    };
    finish_run(
        spec, &plan, &cube, &views, rows, outcome, opts.quick, t_start, progress,
    )
}

/// Stage 4 of a run: tables, plots and the report in `outcome.out_dir`, from all the rows (of
/// one run, or merged from its shards); writes `run.json` and returns the outcome.
#[allow(clippy::too_many_arguments)]
pub(crate) fn finish_run(
    spec: &StudySpec,
    plan: &RenderPlan,
    cube: &CubeReport,
    views: &[View],
    rows: Vec<Row>,
    mut outcome: StudyOutcome,
    quick: bool,
    t_start: Instant,
    progress: &(dyn Fn(RunProgress) + Sync),
) -> Result<StudyOutcome> {
    let out = outcome.out_dir.clone();
    let out = &out;
    let renders = out.join("renders");
    progress(RunProgress::Stage("tables, plots and report"));
    let t3 = Instant::now();
    let methods = spec.methods.run.clone();
    let paper: Vec<String> = methods
        .iter()
        .filter(|m| is_paper_form(m))
        .cloned()
        .collect();
    // The selection methods choose among the others: they have error cubes of their own, but
    // do not compete in the final cube.
    let (rows, selection) = super::selection::evaluate(out, spec, plan, cube, rows)?;
    let competing: Vec<String> = methods
        .iter()
        .filter(|m| !crate::methods::is_selection(m))
        .cloned()
        .collect();
    let cubes = error_cubes(&rows, &methods, views);
    let final_paper = final_cube(&cubes, &paper);
    let final_all = final_cube(&cubes, &competing);
    write_results(out, &rows)?;
    write_timings(out, &rows)?;
    atomic_write::json(&out.join("error_cubes.json"), &cubes)?;
    if !selection.is_empty() {
        atomic_write::json(&out.join("selection.json"), &selection)?;
    }
    atomic_write::json(
        &out.join("final_cube.json"),
        &serde_json::json!({"paper_methods": final_paper, "all_methods": final_all}),
    )?;
    super::export::write_cube_tables(out, &cubes, &final_paper, &final_all, &methods)?;
    let mut timings = outcome.timings;
    let results = StudyResults {
        spec,
        plan,
        cube,
        views,
        methods: &methods,
        rows: &rows,
        cubes: &cubes,
        final_paper: &final_paper,
        final_all: &final_all,
        failures: &outcome.failures,
        selection: &selection,
        timings,
        quick,
    };
    let figures = plots::write_all(out, &results, &renders)?;
    timings.report = t3.elapsed().as_secs_f64();
    timings.total = t_start.elapsed().as_secs_f64();
    let results = StudyResults { timings, ..results };
    report::write(out, &results, &figures)?;
    outcome.timings = timings;
    outcome.rows = rows.len();
    atomic_write::json(&out.join("run.json"), &outcome)?;
    Ok(outcome)
}
