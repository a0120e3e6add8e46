//! Running the methods on one rendered image, with a per-image cache in `estimates/` so that
//! a resumed study (or one that adds a method) computes only what it does not have.
//!
//! `estimates/l-r-c_view.json` holds the image's render key, [`METHODS_VERSION`] and its rows,
//! each with its method's registry version; a cached row is reused when all of them still match
//! (same pixels, same code of that method).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::images::StudyImage;
use super::table::{Row, RowSelection};
use crate::atomic_write;
use crate::error::{AnalysisError, Result};
use crate::image_io::read_image;
use crate::methods::Context;
use crate::methods::cbc::{ShapeModel, ShapePrior};
use crate::methods::{self, Method};
use crate::result::EstimateRecord;
use crate::selection::ShapeFeatures;
use crate::sidecar::Sidecar;

/// Bump when the rows' schema or the way every method is called changes; a single method's
/// change bumps its own `version` in the method registry instead.
pub const METHODS_VERSION: u32 = 1;

/// The refusal code of a selection method's row before the study's selection stage has
/// chosen its method.
pub const NOT_EVALUATED: &str = "not_evaluated";

/// The cache file of one image.
#[derive(Debug, Serialize, Deserialize)]
struct Cached {
    render_key: String,
    methods_version: u32,
    rows: Vec<CachedRow>,
}

/// A row with the registry version of the method that made it.
#[derive(Debug, Serialize, Deserialize)]
struct CachedRow {
    /// Rows stored before methods had versions are version 1.
    #[serde(default = "first_version")]
    version: u32,
    #[serde(flatten)]
    row: Row,
}

fn first_version() -> u32 {
    1
}

fn method_version(name: &str) -> u32 {
    methods::entry(name).map_or(0, |e| e.version)
}

/// The methods of a study, built once and shared by every image.
pub struct MethodSet {
    methods: Vec<Box<dyn Method>>,
    /// The shape models CbC correlates with, read once per file: in a study, each image's own
    /// model (the true model, the geometry exact).
    shapes: Mutex<HashMap<PathBuf, Arc<ShapePrior>>>,
}

impl MethodSet {
    /// Builds the named methods.
    pub fn new(names: &[String]) -> Result<MethodSet> {
        let methods = names
            .iter()
            .map(|n| methods::by_name(n, &methods::Options::default()))
            .collect::<Result<_>>()?;
        Ok(MethodSet {
            methods,
            shapes: Mutex::default(),
        })
    }

    /// The exact prior of the model in `path` (read once).
    fn true_shape(&self, path: &Path) -> Result<Arc<ShapePrior>> {
        if let Some(p) = self.shapes.lock().expect("shape cache lock").get(path) {
            return Ok(p.clone());
        }
        let prior = Arc::new(ShapePrior::new(Arc::new(ShapeModel::load(path)?)));
        let mut shapes = self.shapes.lock().expect("shape cache lock");
        // The models of a study are many; keep those of the images being analysed.
        if shapes.len() >= 16 {
            shapes.clear();
        }
        shapes.insert(path.to_owned(), prior.clone());
        Ok(prior)
    }

    /// The methods' names, in order.
    pub fn names(&self) -> Vec<&'static str> {
        self.methods.iter().map(|m| m.name()).collect()
    }
}

/// Whether the method `name` is the paper's form (CoB, IWC, the binarised CLS of its Fig. 1b,
/// and the geometric ellipse fit on all limb points) or one of this project's variants, as the
/// method registry labels it.
pub fn is_paper_form(name: &str) -> bool {
    methods::entry(name).is_some_and(|e| e.paper)
}

/// Runs every method of `set` on the image of `job` in `renders` (its PNG; `sidecar` is its
/// ground truth), reusing the rows cached in `cache_dir`. Returns the rows (in the set's order)
/// and how many were computed now.
pub fn analyse(
    job: &StudyImage,
    sidecar: &Sidecar,
    set: &MethodSet,
    renders: &Path,
    cache_dir: &Path,
) -> Result<(Vec<Row>, usize)> {
    let cache_path = cache_dir.join(format!("{}.json", job.name));
    let cached: Vec<Row> = std::fs::read_to_string(&cache_path)
        .ok()
        .and_then(|t| serde_json::from_str::<Cached>(&t).ok())
        .filter(|c| c.render_key == job.render_key && c.methods_version == METHODS_VERSION)
        .map(|c| {
            c.rows
                .into_iter()
                .filter(|r| r.version == method_version(&r.row.method))
                .map(|r| r.row)
                .collect()
        })
        .unwrap_or_default();
    let names = set.names();
    if names.iter().all(|n| cached.iter().any(|r| r.method == *n)) {
        let rows = names
            .iter()
            .map(|n| {
                cached
                    .iter()
                    .find(|r| r.method == *n)
                    .cloned()
                    .expect("present")
            })
            .collect();
        return Ok((rows, 0));
    }
    let png = job.png_path(renders);
    let image = read_image(&png)?;
    let ctx = if set.methods.iter().any(|m| {
        methods::uses_shape_model(m.name()) && !cached.iter().any(|r| r.method == m.name())
    }) {
        let mut ctx = Context::with_geometry_from_sidecar(sidecar, &job.sidecar_path(renders))?;
        ctx.shape = Some(set.true_shape(&job.obj)?);
        ctx
    } else {
        Context::from_sidecar(sidecar)
    };
    let com = sidecar.com_px.ok_or_else(|| AnalysisError::Sidecar {
        path: job.sidecar_path(renders),
        message: "no com_px".into(),
    })?;
    let bounding = sidecar.bounding_radius_px.unwrap_or(f64::NAN);
    let true_range = sidecar.range.unwrap_or(f64::NAN);
    let mut computed = 0;
    let rows: Vec<Row> = set
        .methods
        .iter()
        .map(|m| {
            if let Some(r) = cached.iter().find(|r| r.method == m.name()) {
                return r.clone();
            }
            computed += 1;
            let t0 = Instant::now();
            // A selection method is evaluated once every image's methods have run
            // (`study::selection`); here it records the image's shape features.
            let (record, selection) = if methods::is_selection(m.name()) {
                let features = ShapeFeatures::of(&image);
                let record = match &features {
                    Err(refusal) => EstimateRecord::refused(refusal.code(), refusal.to_string()),
                    Ok(_) => EstimateRecord::refused(
                        NOT_EVALUATED,
                        "chosen by the study's selection stage, once every image's methods have run",
                    ),
                };
                let selection = RowSelection {
                    features: features.ok(),
                    chosen_method: None,
                    predicted_cell: None,
                    nearest: None,
                };
                (record, Some(selection))
            } else {
                (EstimateRecord::of(&m.estimate(&image, &ctx), &ctx, Some(com)), None)
            };
            let seconds = t0.elapsed().as_secs_f64();
            let model = &job.model;
            Row {
                model: model.stem.clone(),
                coords: model.coords,
                name: model.name.clone(),
                kind: model.kind,
                view: job.view,
                method: m.name().to_string(),
                paper_form: is_paper_form(m.name()),
                u: record.u,
                v: record.v,
                com_u: com[0],
                com_v: com[1],
                cee_px: record.cee_px,
                cee_rel: record.cee_rel(bounding),
                radius_px: record.radius_px,
                range: record.range,
                true_range,
                bounding_radius_px: bounding,
                seconds,
                refusal: record.refusal_code,
                refusal_message: record.refusal_message,
                selection,
            }
        })
        .collect();
    // Keep the cached rows of methods this run does not use, for a later run that does.
    let mut kept = rows.clone();
    kept.extend(
        cached
            .into_iter()
            .filter(|c| !names.contains(&c.method.as_str())),
    );
    atomic_write::json(
        &cache_path,
        &Cached {
            render_key: job.render_key.clone(),
            methods_version: METHODS_VERSION,
            rows: kept
                .into_iter()
                .map(|row| CachedRow {
                    version: method_version(&row.method),
                    row,
                })
                .collect(),
        },
    )?;
    Ok((rows, computed))
}
