//! The executor every run and sweep shares: renders (where not current) and analyses the
//! images of a list of tasks, in parallel but with bounded memory, over one or more plan
//! stores; and the small steps around it (the cube, the output directories, the rows).

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use rayon::prelude::*;
use renderer::geometry::HorizonMap;

use super::cube::spec::Coord;
use super::cube::{BuildOptions, CubeReport, Progress, build_cube};
use super::estimates::{MethodSet, analyse};
use super::images::StudyImage;
use super::options::{RunProgress, Shard};
use super::outcome::Timings;
use super::spec::{RenderPlan, StudySpec};
use super::table::Row;
use crate::error::Result;
use renderer::sidecar::Sidecar;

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
pub(crate) struct StoredImage {
    /// Index into the stores.
    pub store: usize,
    /// The image.
    pub image: StudyImage,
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

impl Executed {
    /// The stages' seconds so far: the cube's (`cube_seconds`), then this execution's renders
    /// and methods; the report's and the total are filled in when the run finishes.
    pub fn timings(&self, cube_seconds: f64) -> Timings {
        Timings {
            cube: cube_seconds,
            render: self.render_seconds,
            methods: self.methods_seconds,
            report: 0.0,
            total: 0.0,
        }
    }
}

/// An image to produce and its store.
type ImageWithStore<'a> = (&'a StudyImage, &'a PlanStore);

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
fn distinct(tasks: &[StoredImage], stores: &[PlanStore]) -> (Vec<usize>, Vec<usize>) {
    let mut first: std::collections::HashMap<(PathBuf, String), usize> = Default::default();
    let mut images = Vec::new();
    let of_task = tasks
        .iter()
        .enumerate()
        .map(|(t, task)| {
            let key = (stores[task.store].renders.clone(), task.image.name.clone());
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
    tasks: &[StoredImage],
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
    let jobs: Vec<(&StudyImage, &PlanStore)> = mine
        .iter()
        .map(|&i| {
            let t = &tasks[images[i]];
            (&t.image, &stores[t.store])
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
    let pending: Vec<(&ImageWithStore, Option<Sidecar>)> = jobs.iter().zip(current).collect();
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
    let inputs: Vec<(&ImageWithStore, &Rendered)> = jobs.iter().zip(&sidecars).collect();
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
    tasks: &[StoredImage],
    results: Vec<Option<std::result::Result<Vec<Row>, String>>>,
) -> (Vec<Vec<Row>>, Vec<(String, String)>) {
    let mut rows = Vec::with_capacity(tasks.len());
    let mut failures = Vec::new();
    for (task, r) in tasks.iter().zip(results) {
        match r {
            Some(Ok(r)) => rows.push(r),
            Some(Err(e)) => {
                failures.push((task.image.name.clone(), e));
                rows.push(Vec::new());
            }
            None => rows.push(Vec::new()),
        }
    }
    (rows, failures)
}

/// The image names of `tasks`, in order.
pub(crate) fn tasks_names(tasks: &[StoredImage]) -> Vec<String> {
    tasks.iter().map(|t| t.image.name.clone()).collect()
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
