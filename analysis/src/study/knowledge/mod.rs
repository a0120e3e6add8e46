//! The shape-knowledge study of CbC: how good must the assumed shape model be?
//!
//! A study spec with a `[knowledge]` part ([`spec::KnowledgeSpec`]) is run by `study run` as
//! this study. For every model of the run (`--only`, or the `[knowledge.quick]` models with
//! `--quick`, else the whole cube) and view, the image is the paper study's (same `[render]`
//! and `[cube]` ⇒ same render key; with `knowledge.images` the paper study's own image store
//! is shared, so nothing is rendered again), the shape-blind methods of `[methods]` run on it
//! as in the paper study, and CbC runs once per knowledge level ([`levels`]): the true model,
//! a decimated one, the neighbouring cells, the nearest corner's base, the ellipsoid and the
//! sphere, and the true model with attitude and range errors. Each row records how far the
//! assumed shape is from the true one ([`mod@shape_error`]).
//!
//! `OUT/` then holds `results.csv/json` (one row per model × view × level),
//! `shape-blind/results.csv/json` (the shape-blind methods' rows), `error_cubes.csv/json`
//! (per level, the mean CEE over views of every model), `crossover.json` (per layer, the shape
//! error where CbC stops being the better choice), `plots/` and `report.md/html`. CbC's rows
//! are cached per image in `OUT/knowledge-estimates/` under the image's render key, CbC's
//! version and each level's fingerprint, so a resumed run estimates only what is missing.

pub mod decimate;
pub mod levels;
pub mod output;
pub mod shape_error;
pub mod spec;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use self::levels::{Assumed, Level};
use self::shape_error::{ShapeError, shape_error};
use super::cube::spec::Coord;
use super::cube::{ModelRecord, plan};
use super::estimates::MethodSet;
use super::executor::{PlanStore, StoredImage, collect_rows, create_dirs, cube_for, execute};
use super::fingerprint;
use super::images::StudyImage;
use super::options::{RunOptions, RunProgress};
use super::outcome::StudyOutcome;
use super::spec::{StudySpec, plan_of};
use super::table::Row;
use super::view::View;
use crate::atomic_write;
use crate::error::{AnalysisError, Result};
use crate::image_io::read_image;
use crate::methods::Context;
use crate::methods::cbc::{Cbc, ShapeModel, ShapePrior, Substitute};
use crate::methods::{self, Method};
use crate::result::EstimateRecord;

/// One CbC estimate at one knowledge level.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KnowledgeRow {
    /// The model's file stem, `l-r-c`.
    pub model: String,
    /// Its cube coordinates.
    pub coords: Coord,
    /// Its name.
    pub name: String,
    /// The view.
    pub view: View,
    /// The level's label (`true`, `decimated`, `row+`, `corner`, `sphere`, `attitude-5`, …).
    pub level: String,
    /// The assumed model (`l-r-c` of a cell, or what was made of the true model).
    pub assumed: String,
    /// Faces of the assumed model.
    pub assumed_faces: usize,
    /// The a-priori attitude error, degrees.
    pub attitude_error_deg: f64,
    /// The a-priori range over the true one.
    pub range_scale: f64,
    /// Volume IoU of the assumed shape with the true one, centres of mass aligned.
    pub iou: f64,
    /// Symmetric Hausdorff distance of the assumed shape from the true one, radii.
    pub hausdorff: f64,
    /// CbC's centre, pixels; `None` when it refused.
    pub u: Option<f64>,
    /// See `u`.
    pub v: Option<f64>,
    /// CbC's centre-of-mass error, pixels.
    pub cee_px: Option<f64>,
    /// CEE over the apparent bounding radius.
    pub cee_rel: Option<f64>,
    /// The best shape-blind method on the same image.
    pub blind_method: Option<String>,
    /// Its CEE, pixels.
    pub blind_cee_px: Option<f64>,
    /// CbC's refusal code, when it declined.
    pub refusal: Option<String>,
    /// The refusal's message.
    pub refusal_message: Option<String>,
}

impl KnowledgeRow {
    /// Whether CbC did better than the best shape-blind method (a refusal never does).
    pub fn cbc_better(&self) -> bool {
        match (self.cee_px, self.blind_cee_px) {
            (Some(c), Some(b)) => c < b,
            (Some(_), None) => true,
            _ => false,
        }
    }
}

/// A level's assumed model, made once per model.
struct AssumedModel {
    model: Arc<ShapeModel>,
    label: String,
    /// What the model's pixels depend on (a cell's recipe, or how it was made from the true one).
    recipe: String,
    error: ShapeError,
}

/// The cache file of one image's CbC rows.
#[derive(Serialize, Deserialize)]
struct Cached {
    render_key: String,
    cbc_version: u32,
    rows: Vec<(String, KnowledgeRow)>,
}

/// Runs the knowledge study of `spec` (which has a `[knowledge]` part).
pub fn run_knowledge(
    spec: &StudySpec,
    spec_path: &Path,
    opts: &RunOptions,
    progress: &(dyn Fn(RunProgress) + Sync),
) -> Result<StudyOutcome> {
    let t_start = Instant::now();
    let k = spec
        .knowledge
        .as_ref()
        .ok_or_else(|| AnalysisError::Invalid("the spec has no [knowledge] part".into()))?;
    if opts.shard.is_some() {
        return Err(AnalysisError::Invalid(
            "a knowledge study runs on one machine: --shard is not supported".into(),
        ));
    }
    let out = &opts.out_dir;
    let cube_dir = out.join("cube");
    let store = k.images_dir(spec_path).unwrap_or_else(|| out.clone());
    let renders = store.join("renders");
    let estimates = store.join("estimates");
    let cbc_cache = out.join("knowledge-estimates");
    create_dirs(&[&cube_dir, &renders, &estimates, &cbc_cache])?;
    super::stale::remove_stale_temporaries(out)?;
    let plan_ = plan_of(spec, opts.quick);
    let views: Vec<View> = opts
        .views
        .clone()
        .unwrap_or_else(|| spec.study.views.clone());
    let cells: Vec<Coord> = plan(&spec.cube)
        .map_err(AnalysisError::Invalid)?
        .iter()
        .map(|m| m.coords)
        .collect();
    let bases: Vec<Coord> = spec.cube.bases.iter().map(|b| b.coords).collect();
    let targets: Vec<Coord> = match (&opts.only, opts.quick) {
        (Some(only), _) => only.clone(),
        (None, true) => k.quick_models(),
        (None, false) => cells.clone(),
    };
    if let Some(c) = targets.iter().find(|c| !cells.contains(c)) {
        return Err(AnalysisError::Invalid(format!(
            "--only: {}-{}-{} is no model of the cube",
            c[0], c[1], c[2]
        )));
    }
    let levels: Vec<(Coord, Vec<Level>)> = targets
        .iter()
        .map(|&c| (c, levels::levels(k, c, &cells, &bases)))
        .collect();
    let mut needed: Vec<Coord> = targets.clone();
    for (_, ls) in &levels {
        for l in ls {
            if let Assumed::Cell(c) = l.assumed {
                needed.push(c);
            }
        }
    }
    needed.sort();
    needed.dedup();

    // 1. The cube: the models studied and the models assumed.
    let t0 = Instant::now();
    let cube = cube_for(
        spec,
        spec.shapes_dir(spec_path),
        &cube_dir,
        Some(needed),
        progress,
    )?;
    let cube_seconds = t0.elapsed().as_secs_f64();
    let records: HashMap<Coord, &ModelRecord> = cube.models.iter().map(|m| (m.coords, m)).collect();

    // 2. Renders and the shape-blind methods, as in the paper study.
    let stores = [PlanStore {
        plan: plan_.clone(),
        renders: renders.clone(),
        estimates,
    }];
    let tasks: Vec<StoredImage> = targets
        .iter()
        .flat_map(|c| {
            let m = records[c];
            views.iter().map(|&v| StoredImage {
                store: 0,
                image: StudyImage::new(m, &cube_dir, v, &plan_),
            })
        })
        .collect();
    let set = MethodSet::new(&spec.methods.run)?;
    let radius = spec.cube.normalisation.radius;
    let ex = execute(&tasks, &stores, None, &set, radius, spec_path, progress);
    let mut timings = ex.timings(cube_seconds);
    let (blind_rows, mut failures) = collect_rows(&tasks, ex.rows);

    // 3. CbC at every level.
    progress(RunProgress::Stage("CbC at every knowledge level"));
    let t2 = Instant::now();
    let mut rows: Vec<KnowledgeRow> = Vec::new();
    let mut estimated = 0;
    for (c, model_levels) in &levels {
        let record = records[c];
        let obj = cube_dir.join(&record.obj);
        let assumed =
            match assumed_models(k, record, &obj, model_levels, &records, &cube_dir, radius) {
                Ok(a) => a,
                Err(e) => {
                    failures.push((record.stem.clone(), e.to_string()));
                    continue;
                }
            };
        for (task, blind) in tasks.iter().zip(&blind_rows) {
            if task.image.model.coords != *c || blind.is_empty() {
                continue;
            }
            let job = CbcJob {
                image: &task.image,
                blind,
                levels: model_levels,
                assumed: &assumed,
                attitude_seed: k.attitude_seed,
            };
            match cbc_rows(&job, &renders, &cbc_cache) {
                Ok((r, n)) => {
                    rows.extend(r);
                    estimated += n;
                }
                Err(e) => failures.push((task.image.name.clone(), e.to_string())),
            }
            progress(RunProgress::Image {
                name: &task.image.name,
            });
        }
    }
    timings.methods += t2.elapsed().as_secs_f64();

    // 4. Tables, plots and the report.
    progress(RunProgress::Stage("tables, plots and report"));
    let t3 = Instant::now();
    let blind: Vec<Row> = blind_rows.into_iter().flatten().collect();
    let level_order: Vec<String> = output::level_order(&rows);
    output::write(
        out,
        spec,
        &plan_,
        &views,
        &rows,
        &blind,
        &level_order,
        &failures,
        opts.quick,
    )?;
    timings.report = t3.elapsed().as_secs_f64();
    timings.total = t_start.elapsed().as_secs_f64();
    let outcome = StudyOutcome {
        images: ex.images,
        rendered: ex.rendered,
        estimated: ex.estimated + estimated,
        rows: rows.len(),
        failures,
        timings,
        out_dir: out.clone(),
    };
    atomic_write::json(&out.join("run.json"), &outcome)?;
    Ok(outcome)
}

/// The assumed model of every level of one model (the true one at `obj`), with its distance
/// from the true shape.
fn assumed_models(
    k: &spec::KnowledgeSpec,
    record: &ModelRecord,
    obj: &Path,
    model_levels: &[Level],
    records: &HashMap<Coord, &ModelRecord>,
    cube_dir: &Path,
    radius: f64,
) -> Result<HashMap<String, AssumedModel>> {
    let truth = Arc::new(ShapeModel::load(obj)?);
    let measure = |m: &ShapeModel| {
        shape_error(
            &truth.mesh,
            &m.mesh,
            radius,
            k.iou_lines,
            k.hausdorff_samples,
            k.seed,
        )
    };
    let exact = ShapeError {
        iou: 1.0,
        hausdorff: 0.0,
        dropped_lines: 0,
    };
    let made: Vec<Result<(String, AssumedModel)>> = model_levels
        .par_iter()
        .filter(|l| l.label == "true" || !matches!(l.assumed, Assumed::True))
        .map(|l| {
            let (model, label, recipe) = match &l.assumed {
                Assumed::True => (
                    truth.clone(),
                    record.stem.clone(),
                    record.recipe_hash.clone(),
                ),
                Assumed::Decimated => {
                    let mesh =
                        decimate::decimate(&truth.mesh, k.decimate_fraction).map_err(|m| {
                            AnalysisError::Invalid(format!("decimating {}: {m}", obj.display()))
                        })?;
                    let report = mesh.edge_report();
                    let path = PathBuf::from(format!(
                        "{} decimated to {} of {} faces",
                        obj.display(),
                        mesh.faces.len(),
                        truth.mesh.faces.len()
                    ));
                    let faces = mesh.faces.len();
                    (
                        Arc::new(ShapeModel::from_mesh(mesh, report, &path)?),
                        format!("{} decimated ({faces} faces)", record.stem),
                        format!("{}|decimated|{}", record.recipe_hash, k.decimate_fraction),
                    )
                }
                Assumed::Cell(c) => {
                    let other = records.get(c).ok_or_else(|| {
                        AnalysisError::Invalid(format!(
                            "the model {}-{}-{} was not built",
                            c[0], c[1], c[2]
                        ))
                    })?;
                    (
                        Arc::new(ShapeModel::load(&cube_dir.join(&other.obj))?),
                        other.stem.clone(),
                        other.recipe_hash.clone(),
                    )
                }
                Assumed::Ellipsoid => (
                    Arc::new(truth.substitute(Substitute::Ellipsoid)?),
                    format!("ellipsoid of {}", record.stem),
                    format!("{}|ellipsoid", record.recipe_hash),
                ),
                Assumed::Sphere => (
                    Arc::new(truth.substitute(Substitute::Sphere)?),
                    format!("sphere of {}", record.stem),
                    format!("{}|sphere", record.recipe_hash),
                ),
            };
            let error = if matches!(l.assumed, Assumed::True) {
                exact
            } else {
                measure(&model)
            };
            Ok((
                l.label.clone(),
                AssumedModel {
                    model,
                    label,
                    recipe,
                    error,
                },
            ))
        })
        .collect();
    made.into_iter().collect()
}

/// One image's CbC work: its levels and their assumed models.
#[derive(Clone, Copy)]
struct CbcJob<'a> {
    image: &'a StudyImage,
    /// The shape-blind methods' rows on the image.
    blind: &'a [Row],
    levels: &'a [Level],
    assumed: &'a HashMap<String, AssumedModel>,
    attitude_seed: u64,
}

/// CbC's rows of every level on one image, from the cache where current; and how many were
/// estimated now.
fn cbc_rows(
    cbc_job: &CbcJob,
    renders: &Path,
    cache_dir: &Path,
) -> Result<(Vec<KnowledgeRow>, usize)> {
    let CbcJob {
        image: job,
        blind,
        levels: model_levels,
        assumed,
        attitude_seed,
    } = *cbc_job;
    let version = methods::entry("cbc").map_or(0, |e| e.version);
    let cache_path = cache_dir.join(format!("{}.json", job.name));
    let cached: HashMap<String, KnowledgeRow> = std::fs::read_to_string(&cache_path)
        .ok()
        .and_then(|t| serde_json::from_str::<Cached>(&t).ok())
        .filter(|c| c.render_key == job.render_key && c.cbc_version == version)
        .map(|c| c.rows.into_iter().collect())
        .unwrap_or_default();
    let best = blind
        .iter()
        .filter(|r| r.cee_px.is_some())
        .min_by(|a, b| a.cee_px.unwrap().total_cmp(&b.cee_px.unwrap()));
    let key_of = |l: &Level| {
        let a = &assumed[if matches!(l.assumed, Assumed::True) {
            "true"
        } else {
            &l.label
        }];
        fingerprint::of_json(&serde_json::json!({
            "level": l, "recipe": a.recipe, "error": a.error,
        }))
    };
    let missing: Vec<&Level> = model_levels
        .iter()
        .filter(|l| !cached.contains_key(&key_of(l)))
        .collect();
    let mut fresh: HashMap<String, KnowledgeRow> = HashMap::new();
    if !missing.is_empty() {
        let sidecar = job
            .current_render(renders)
            .ok_or_else(|| AnalysisError::Sidecar {
                path: job.sidecar_path(renders),
                message: "no current render".into(),
            })?;
        let image = read_image(&job.png_path(renders))?;
        let base = Context::with_geometry_from_sidecar(&sidecar, &job.sidecar_path(renders))?;
        let com = sidecar.com_px.ok_or_else(|| AnalysisError::Sidecar {
            path: job.sidecar_path(renders),
            message: "no com_px".into(),
        })?;
        let bounding = sidecar.bounding_radius_px.unwrap_or(f64::NAN);
        // One CbC for the image's levels: levels with the same template share it.
        let cbc = Cbc::new();
        let threads = rayon::current_num_threads().max(1);
        for part in missing.chunks(threads) {
            let made: Vec<(String, KnowledgeRow)> = part
                .par_iter()
                .map(|l| {
                    let a = &assumed[if matches!(l.assumed, Assumed::True) {
                        "true"
                    } else {
                        &l.label
                    }];
                    let prior = ShapePrior {
                        range_scale: l.range_scale,
                        attitude_error_deg: l.attitude_error_deg,
                        attitude_seed,
                        ..ShapePrior::new(a.model.clone())
                    };
                    let mut ctx = base.clone();
                    ctx.shape = Some(Arc::new(prior));
                    let record = EstimateRecord::of(&cbc.estimate(&image, &ctx), &ctx, Some(com));
                    let model = &job.model;
                    let row = KnowledgeRow {
                        model: model.stem.clone(),
                        coords: model.coords,
                        name: model.name.clone(),
                        view: job.view,
                        level: l.label.clone(),
                        assumed: a.label.clone(),
                        assumed_faces: a.model.mesh.faces.len(),
                        attitude_error_deg: l.attitude_error_deg,
                        range_scale: l.range_scale,
                        iou: a.error.iou,
                        hausdorff: a.error.hausdorff,
                        u: record.u,
                        v: record.v,
                        cee_px: record.cee_px,
                        cee_rel: record.cee_rel(bounding),
                        blind_method: best.map(|r| r.method.clone()),
                        blind_cee_px: best.and_then(|r| r.cee_px),
                        refusal: record.refusal_code,
                        refusal_message: record.refusal_message,
                    };
                    (key_of(l), row)
                })
                .collect();
            fresh.extend(made);
        }
    }
    let computed = fresh.len();
    let mut all = cached;
    all.extend(fresh);
    let rows: Vec<(String, KnowledgeRow)> = model_levels
        .iter()
        .map(|l| {
            let key = key_of(l);
            let mut row = all.remove(&key).expect("every level estimated or cached");
            // The shape-blind methods may have been estimated again since.
            row.blind_method = best.map(|r| r.method.clone());
            row.blind_cee_px = best.and_then(|r| r.cee_px);
            (key, row)
        })
        .collect();
    if computed > 0 {
        atomic_write::json(
            &cache_path,
            &Cached {
                render_key: job.render_key.clone(),
                cbc_version: version,
                rows: rows.clone(),
            },
        )?;
    }
    Ok((rows.into_iter().map(|(_, r)| r).collect(), computed))
}
