//! `study run`: from the spec to the report, in four timed stages.
//!
//! 1. **cube**: build or reuse the shape cube in `OUT/cube/` ([`build_cube`]);
//! 2. **render**: every model × view into `OUT/renders/` ([`ImageJob::render`]), in parallel,
//!    skipping current renders;
//! 3. **methods**: every method on every image ([`analyse`]), reusing `OUT/estimates/`;
//! 4. **report**: `results.csv/json`, error cubes, final cubes, plots, `report.md/html`.
//!
//! Every file is written atomically, so a killed run leaves only complete files and a rerun
//! does only what is missing. With `--shard K/N` only the share of the images [`Shard`] names
//! is rendered and analysed, and its rows are written to `OUT/shards/` for `study report`
//! (stage 4 then runs there, on the rows of every shard). A failing image (unreadable model, render error) does not stop
//! the others: it is listed in the outcome and the report, and the run then fails.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use rayon::prelude::*;
use renderer::geometry::HorizonMap;
use serde::Serialize;

use super::cube::spec::Coord;
use super::cube::{BuildOptions, CubeReport, Progress, build_cube};
use super::cubes::{ErrorCube, FinalCell, error_cubes, final_cube};
use super::estimates::{MethodSet, analyse, is_paper_form};
use super::images::ImageJob;
use super::shard::{Shard, ShardEntry, ShardFile};
use super::spec::{RenderPlan, StudySpec};
use super::table::{Row, write_json, write_results, write_timings};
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
    /// Only this share of the images (`--shard K/N`): its rows go to `OUT/shards/`, and
    /// `study report` makes the tables of all shards.
    pub shard: Option<Shard>,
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
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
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

/// One render plan of a run and where its images live.
#[derive(Clone, Debug)]
pub(crate) struct PlanStore {
    /// The plan.
    pub plan: RenderPlan,
    /// Its renders.
    pub renders: PathBuf,
    /// Its estimates cache.
    pub estimates: PathBuf,
}

/// One image a run needs: a model × view of one plan store. Tasks of equal store and name are
/// one image, rendered and analysed once.
#[derive(Clone, Debug)]
pub(crate) struct Task {
    /// Index into the stores.
    pub store: usize,
    /// The image.
    pub job: ImageJob,
}

/// What [`execute`] did.
pub(crate) struct Executed {
    /// Per task: its rows, or why it failed; `None` for the tasks of other shards.
    pub rows: Vec<Option<std::result::Result<Vec<Row>, String>>>,
    /// Images in this shard (distinct images).
    pub images: usize,
    /// Images rendered now.
    pub rendered: usize,
    /// Method results computed now.
    pub estimated: usize,
    /// Seconds rendering.
    pub render_seconds: f64,
    /// Seconds running methods.
    pub methods_seconds: f64,
}

/// An image to produce and its store.
type Job<'a> = (&'a ImageJob, &'a PlanStore);
/// A render's sidecar, or why it failed.
type Rendered = std::result::Result<Sidecar, String>;

/// `f` over `items` in parallel, in order, with at most two items per worker thread in
/// flight (an item is one image, or a model's images rendered one at a time). The renderer
/// and the methods are parallel inside; a plain parallel map over the images lets a thread
/// waiting inside one image start another (work stealing), so that hundreds of images hold
/// their buffers at once (a 432-image sweep reached 22 GB and was killed).
fn bounded_map<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let chunk = 2 * rayon::current_num_threads().max(1);
    let mut out = Vec::with_capacity(items.len());
    for part in items.chunks(chunk) {
        out.extend(part.par_iter().map(&f).collect::<Vec<R>>());
    }
    out
}

/// At most this many images of one model are rendered one after another by one worker.
const MAX_GROUP: usize = 12;

/// The indices of images grouped by model (`models`: each image's OBJ file), groups in the
/// order of their first image, at most [`MAX_GROUP`] to a group.
fn same_model_groups<'a>(models: impl IntoIterator<Item = &'a Path>) -> Vec<Vec<usize>> {
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let mut open: std::collections::HashMap<&Path, usize> = Default::default();
    for (i, model) in models.into_iter().enumerate() {
        match open.get(model) {
            Some(&g) if groups[g].len() < MAX_GROUP => groups[g].push(i),
            _ => {
                open.insert(model, groups.len());
                groups.push(vec![i]);
            }
        }
    }
    groups
}

/// The distinct images of `tasks` (first occurrences, in task order) and, per task, its image.
fn distinct(tasks: &[Task], stores: &[PlanStore]) -> (Vec<usize>, Vec<usize>) {
    let mut first: std::collections::HashMap<(PathBuf, String), usize> = Default::default();
    let mut images = Vec::new();
    let of_task = tasks
        .iter()
        .enumerate()
        .map(|(t, task)| {
            let key = (stores[task.store].renders.clone(), task.job.name.clone());
            *first.entry(key).or_insert_with(|| {
                images.push(t);
                images.len() - 1
            })
        })
        .collect();
    (images, of_task)
}

/// Renders (where not current) and analyses the images of `tasks` in `shard` (all without
/// one): image `i` of the distinct images, in task order, belongs to shard `i mod N`.
pub(crate) fn execute(
    tasks: &[Task],
    stores: &[PlanStore],
    shard: Option<Shard>,
    set: &MethodSet,
    radius: f64,
    spec_path: &Path,
    progress: &(dyn Fn(RunProgress) + Sync),
) -> Executed {
    let (images, of_task) = distinct(tasks, stores);
    let mine: Vec<usize> = (0..images.len())
        .filter(|&i| shard.is_none_or(|s| s.owns(i)))
        .collect();
    let jobs: Vec<(&ImageJob, &PlanStore)> = mine
        .iter()
        .map(|&i| {
            let t = &tasks[images[i]];
            (&t.job, &stores[t.store])
        })
        .collect();

    progress(RunProgress::Stage("rendering"));
    let t1 = Instant::now();
    // Each sidecar is read once: to find the current renders, and then for the methods.
    let current: Vec<Option<Sidecar>> = jobs
        .par_iter()
        .map(|(j, s)| j.current_render(&s.renders))
        .collect();
    let to_render = current.iter().filter(|s| s.is_none()).count();
    progress(RunProgress::Images {
        total: jobs.len(),
        to_render,
    });
    let rendered = AtomicUsize::new(0);
    let pending: Vec<(&Job, Option<Sidecar>)> = jobs.iter().zip(current).collect();
    // The images of one model go together, one after another, so that its horizon map is
    // built once for them all (the renders inside are parallel).
    let groups = same_model_groups(jobs.iter().map(|(job, _)| job.obj.as_path()));
    let rendered_groups: Vec<Vec<(usize, Rendered)>> = bounded_map(&groups, |group| {
        let mut horizon: Option<Arc<HorizonMap>> = None;
        let mut out = Vec::with_capacity(group.len());
        for &i in group {
            let ((job, store), current) = &pending[i];
            let r = match current.clone() {
                Some(s) => Ok(s),
                None => job
                    .render(
                        &store.plan,
                        radius,
                        spec_path,
                        &store.renders,
                        horizon.clone(),
                    )
                    .map(|(sidecar, map)| {
                        rendered.fetch_add(1, Ordering::Relaxed);
                        horizon = map.or(horizon.take());
                        sidecar
                    }),
            };
            progress(RunProgress::Image { name: &job.name });
            out.push((i, r.map_err(|e| e.to_string())));
        }
        out
    });
    let mut sidecars: Vec<Option<Rendered>> = vec![None; jobs.len()];
    for (i, r) in rendered_groups.into_iter().flatten() {
        sidecars[i] = Some(r);
    }
    let sidecars: Vec<Rendered> = sidecars
        .into_iter()
        .map(|r| r.expect("every image is in one group"))
        .collect();
    let render_seconds = t1.elapsed().as_secs_f64();

    progress(RunProgress::Stage("methods"));
    let t2 = Instant::now();
    let estimated = AtomicUsize::new(0);
    let inputs: Vec<(&Job, &Rendered)> = jobs.iter().zip(&sidecars).collect();
    let analysed: Vec<std::result::Result<Vec<Row>, String>> =
        bounded_map(&inputs, |((job, store), sidecar)| {
            let sidecar = sidecar.as_ref().map_err(Clone::clone)?;
            let r = analyse(job, sidecar, set, &store.renders, &store.estimates);
            progress(RunProgress::Image { name: &job.name });
            let (rows, n) = r.map_err(|e| e.to_string())?;
            estimated.fetch_add(n, Ordering::Relaxed);
            Ok(rows)
        });
    let methods_seconds = t2.elapsed().as_secs_f64();
    let mut by_image: Vec<Option<std::result::Result<Vec<Row>, String>>> = vec![None; images.len()];
    for (&i, r) in mine.iter().zip(analysed) {
        by_image[i] = Some(r);
    }
    Executed {
        rows: of_task.iter().map(|&i| by_image[i].clone()).collect(),
        images: jobs.len(),
        rendered: rendered.into_inner(),
        estimated: estimated.into_inner(),
        render_seconds,
        methods_seconds,
    }
}

/// Builds (or reuses) the cube's models of a run in `cube_dir`.
pub(crate) fn cube_for(
    spec: &StudySpec,
    shapes_dir: Option<PathBuf>,
    cube_dir: &Path,
    only: Option<Vec<Coord>>,
    progress: &(dyn Fn(RunProgress) + Sync),
) -> Result<CubeReport> {
    progress(RunProgress::Stage("shape cube"));
    let build = BuildOptions {
        shapes_dir,
        out_dir: cube_dir.to_owned(),
        force: false,
        only,
    };
    build_cube(&spec.cube, &build, &|p| {
        if let Progress::Stage(s) = p {
            progress(RunProgress::Stage(s));
        }
    })
}

/// Creates `dirs`.
pub(crate) fn create_dirs(dirs: &[&Path]) -> Result<()> {
    for d in dirs {
        std::fs::create_dir_all(d).map_err(|e| crate::AnalysisError::io(d, e))?;
    }
    Ok(())
}

/// The rows of every task, and the failed images, from per-task results (all present).
pub(crate) fn collect_rows(
    tasks: &[Task],
    results: Vec<Option<std::result::Result<Vec<Row>, String>>>,
) -> (Vec<Vec<Row>>, Vec<(String, String)>) {
    let mut rows = Vec::with_capacity(tasks.len());
    let mut failures = Vec::new();
    for (task, r) in tasks.iter().zip(results) {
        match r {
            Some(Ok(r)) => rows.push(r),
            Some(Err(e)) => {
                failures.push((task.job.name.clone(), e));
                rows.push(Vec::new());
            }
            None => rows.push(Vec::new()),
        }
    }
    (rows, failures)
}

/// The run's plan: quick or full.
pub(crate) fn plan_of(spec: &StudySpec, quick: bool) -> RenderPlan {
    if quick {
        spec.render.quick()
    } else {
        spec.render.clone()
    }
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
    let tasks: Vec<Task> = cube
        .models
        .iter()
        .flat_map(|m| {
            views.iter().map(|&v| Task {
                store: 0,
                job: ImageJob::new(m, &cube_dir, v, &plan),
            })
        })
        .collect();

    // 2 and 3. Renders and methods.
    let radius = spec.cube.normalisation.radius;
    let ex = execute(
        &tasks, &stores, opts.shard, &set, radius, spec_path, progress,
    );
    let timings = Timings {
        cube: cube_seconds,
        render: ex.render_seconds,
        methods: ex.methods_seconds,
        report: 0.0,
        total: 0.0,
    };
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

/// The image names of `tasks`, in order.
pub(crate) fn tasks_names(tasks: &[Task]) -> Vec<String> {
    tasks.iter().map(|t| t.job.name.clone()).collect()
}

/// What a shard of a run or a sweep (`kind`) writes instead of tables: its rows, by task, in
/// `DIR/shards/K-of-N.json` (`opts.out_dir`); returns the shard's outcome.
#[allow(clippy::too_many_arguments)]
pub(crate) fn write_shard(
    kind: &str,
    spec: &StudySpec,
    shapes_dir: Option<PathBuf>,
    opts: &RunOptions,
    shard: Shard,
    names: Vec<String>,
    ex: Executed,
    mut timings: Timings,
    t_start: Instant,
) -> Result<StudyOutcome> {
    let entries = ex
        .rows
        .into_iter()
        .enumerate()
        .filter_map(|(task, r)| r.map(|r| ShardEntry::new(task, r)))
        .collect();
    let failures_of = names.clone();
    let file = ShardFile::new(kind, spec, shapes_dir, opts, shard, names, entries);
    timings.total = t_start.elapsed().as_secs_f64();
    let outcome = StudyOutcome {
        images: ex.images,
        rendered: ex.rendered,
        estimated: ex.estimated,
        rows: file.row_count(),
        failures: file.failures(&failures_of),
        timings,
        out_dir: opts.out_dir.clone(),
    };
    file.write(&opts.out_dir, timings)?;
    Ok(outcome)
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
    let cubes = error_cubes(&rows, &methods, views);
    let final_paper = final_cube(&cubes, &paper);
    let final_all = final_cube(&cubes, &methods);
    write_results(out, &rows)?;
    write_timings(out, &rows)?;
    write_json(&out.join("error_cubes.json"), &cubes)?;
    write_json(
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
    write_json(&out.join("run.json"), &outcome)?;
    Ok(outcome)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn images_are_grouped_by_model_in_first_order_and_bounded() {
        let paths: Vec<PathBuf> = ["a", "b", "a", "c", "b", "a"]
            .iter()
            .map(PathBuf::from)
            .collect();
        let groups = same_model_groups(paths.iter().map(PathBuf::as_path));
        assert_eq!(groups, vec![vec![0, 2, 5], vec![1, 4], vec![3]]);
        // A model with more images than a group holds gets several groups.
        let many = vec![PathBuf::from("m"); 2 * MAX_GROUP + 1];
        let groups = same_model_groups(many.iter().map(PathBuf::as_path));
        assert_eq!(
            groups.iter().map(Vec::len).collect::<Vec<_>>(),
            vec![MAX_GROUP, MAX_GROUP, 1]
        );
        assert_eq!(groups.concat(), (0..2 * MAX_GROUP + 1).collect::<Vec<_>>());
        assert!(same_model_groups(std::iter::empty()).is_empty());
    }
}
