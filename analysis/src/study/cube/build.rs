//! Building the whole cube: load (or generate) and normalise the bases, morph the
//! intermediates in parallel, re-normalise and measure every model, and write
//! `l-r-c.obj` + `l-r-c.json` per model, `cube.json` and `contact_sheet.png`.
//!
//! Resumable: a model whose OBJ and record exist, whose record's recipe hash matches the
//! current spec and inputs (settings, seed, weight, and a content hash of each base file), and
//! whose OBJ has the recorded size, is not rebuilt. Every file is written atomically.

use std::path::{Path, PathBuf};
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::layout::{ModelKind, ModelPlan};
use renderer::geometry::ClosestPoint;
use renderer::geometry::analogs::{self, Analog};
use renderer::geometry::detail::apply_detail;
use renderer::geometry::measures::{
    ShapeMeasures, measure, one_sided_hausdorff, one_sided_hausdorff_bounded,
};
use renderer::geometry::refine;

use super::morph::{MorphStats, Target, morph};
use super::normalise::{Normalisation, normalise};
use super::sheet::{Views, render_views, write_contact_sheet};
use super::spec::{Coord, CubeSpec, plan};
use renderer::RenderError;

use crate::error::{AnalysisError, Result};
use renderer::geometry::{MeshReport, TriMesh};
use renderer::output::write_atomically;

/// Where the inputs come from and where the outputs go.
#[derive(Clone, Debug, Default)]
pub struct BuildOptions {
    /// The shapes directory; `None` uses the built-in analogs.
    pub shapes_dir: Option<PathBuf>,
    /// The output directory.
    pub out_dir: PathBuf,
    /// Rebuild every model even when an up-to-date one exists.
    pub force: bool,
}

/// Progress reports of [`build_cube`].
#[derive(Clone, Copy, Debug)]
pub enum Progress<'a> {
    /// A stage begins (human-readable).
    Stage(&'a str),
    /// The plan is known: `total` models, of which `to_build` must be (re)built.
    Planned {
        /// Models in the cube.
        total: usize,
        /// Models to build in this run.
        to_build: usize,
    },
    /// One model was written.
    Built {
        /// Its file stem.
        stem: &'a str,
    },
}

/// The parents of a morphed model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Parents {
    /// S1 (topology donor) name and coordinate.
    pub s1: String,
    /// S1's coordinate.
    pub s1_coords: Coord,
    /// S2 name.
    pub s2: String,
    /// S2's coordinate.
    pub s2_coords: Coord,
    /// Weight on S1.
    pub w: f64,
}

/// Quality figures of one model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quality {
    /// Every edge shared by exactly two faces.
    pub closed: bool,
    /// Edges with one face.
    pub boundary_edges: usize,
    /// Edges with more than two faces.
    pub non_manifold_edges: usize,
    /// The signed volume (normalised) is positive.
    pub volume_positive: bool,
    /// Morphs: volume in the parents' common normalised frame, before re-normalisation.
    pub volume_common_frame: Option<f64>,
    /// Morphs: `w·V(S1) + (1 − w)·V(S2)` in the common frame.
    pub volume_interpolated: Option<f64>,
    /// Morphs: `volume_common_frame / volume_interpolated − 1`. Not an error: interpolating
    /// radii linearly gives less volume than interpolating volumes (`r³` is convex), so this
    /// is negative, the more so the more the parents differ.
    pub volume_change: Option<f64>,
    /// Morphs: `V(projection of S1 onto S2) / V(S2) − 1`, the accuracy of the projection
    /// (overhangs of S2 bridged by the radial projection make it negative).
    pub projection_volume_error: Option<f64>,
    /// Morphs: symmetric vertex-sampled Hausdorff distance to S1 (common frame, in units of the
    /// normalisation radius).
    pub hausdorff_s1: Option<f64>,
    /// Morphs: the same to S2.
    pub hausdorff_s2: Option<f64>,
    /// Morphs: what the operator reported (radial misses, relaxed faces, flipped faces).
    pub morph: Option<MorphStats>,
    /// Bases: faces dropped as degenerate when loading.
    pub degenerate_faces_dropped: usize,
}

/// The record of one model (an element of `cube.json`, and `l-r-c.json` beside the OBJ).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelRecord {
    /// `(layer, row, column)`.
    pub coords: Coord,
    /// File stem `l-r-c`.
    pub stem: String,
    /// Human-readable name; analogs end in "(analog)", stand-ins say so.
    pub name: String,
    /// Built from built-in analog shapes (not real shape models).
    pub analog: bool,
    /// `"base"` or `"morph"`.
    pub kind: String,
    /// Bases: the source file (or `analog:<key>`) and, for analogs, the dimension source.
    pub source: Option<String>,
    /// Bases: the body the file really shows when it stands in for another.
    pub stand_in: Option<String>,
    /// Morphs: the parents and the weight.
    pub parents: Option<Parents>,
    /// Vertex count.
    pub vertices: usize,
    /// Face count.
    pub faces: usize,
    /// Volume of the normalised model.
    pub volume: f64,
    /// Principal moments of the normalised model (unit density), ascending.
    pub principal_moments: [f64; 3],
    /// Shape measures (elongation, irregularity; see [`super::measures`]).
    pub measures: ShapeMeasures,
    /// Quality figures.
    pub quality: Quality,
    /// Bases: volume of the source model in its own units (km³ for real models).
    pub source_volume: Option<f64>,
    /// Bases: source units per normalised unit (the bounding radius of the source model).
    pub source_units_per_unit: Option<f64>,
    /// Bases: the source model's volume centroid in its own frame.
    pub source_centroid: Option<[f64; 3]>,
    /// The OBJ file name.
    pub obj: String,
    /// Its size in bytes (checked when resuming).
    pub obj_bytes: u64,
    /// Hash of everything the model depends on (checked when resuming).
    pub recipe_hash: String,
    /// Seconds spent building it.
    pub seconds: f64,
}

/// Aggregate quality figures of a cube.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Number of models.
    pub models: usize,
    /// Base models.
    pub bases: usize,
    /// Intermediates.
    pub morphs: usize,
    /// Built from analogs.
    pub analog: bool,
    /// Models that are not closed (stems).
    pub not_closed: Vec<String>,
    /// Models whose volume is not positive (stems).
    pub nonpositive_volume: Vec<String>,
    /// Smallest and largest `volume_change` over the morphs.
    pub volume_change_range: [f64; 2],
    /// Smallest and largest `projection_volume_error` over the morphs.
    pub projection_volume_error_range: [f64; 2],
    /// Smallest and largest Hausdorff distance to S1 over the morphs.
    pub hausdorff_s1_range: [f64; 2],
    /// Smallest and largest Hausdorff distance to S2 over the morphs.
    pub hausdorff_s2_range: [f64; 2],
    /// Faces relaxed, summed over the morphs.
    pub relaxed_faces: usize,
    /// Morphs in which some faces were relaxed.
    pub models_with_relaxed_faces: usize,
    /// Faces still stretched after relaxation, summed.
    pub stretched_after: usize,
    /// Radial misses (nearest-point fallbacks), summed.
    pub radial_misses: usize,
    /// Faces whose normal turned against S1's, summed.
    pub flipped_faces: usize,
}

/// What [`build_cube`] did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CubeReport {
    /// The cube's name.
    pub name: String,
    /// The shapes directory, or `None` for analogs.
    pub shapes_dir: Option<String>,
    /// Models built in this run.
    pub built: usize,
    /// Models found up to date and kept.
    pub reused: usize,
    /// Wall-clock seconds of this run.
    pub seconds: f64,
    /// Fingerprint of what the contact sheet shows (models and tile size), if one was written;
    /// a resumed run with nothing to build keeps a sheet with the same fingerprint.
    pub contact_sheet_hash: Option<String>,
    /// Aggregate quality.
    pub summary: Summary,
    /// Every model, in plan order (bases first).
    pub models: Vec<ModelRecord>,
}

enum Source {
    File(PathBuf),
    Analog(&'static Analog),
}

struct BaseInput {
    source: Source,
    fingerprint: String,
}

struct Prepared {
    target: Target,
    refined: Option<TriMesh>,
    norm: Normalisation,
    report: MeshReport,
}

/// 64-bit FNV-1a, as hex: content fingerprints for resuming (not a security hash).
fn fnv64(bytes: &[u8]) -> String {
    let h = bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x100_0000_01b3)
    });
    format!("{h:016x}")
}

fn base_inputs(spec: &CubeSpec, opts: &BuildOptions) -> Result<Vec<BaseInput>> {
    spec.bases
        .par_iter()
        .map(|b| match &opts.shapes_dir {
            Some(dir) => {
                let path = dir.join(&b.file);
                let bytes = std::fs::read(&path).map_err(|e| {
                    if e.kind() == std::io::ErrorKind::NotFound {
                        RenderError::mesh(&path, format!("base model of {} not found", b.name))
                    } else {
                        RenderError::io(&path, e)
                    }
                })?;
                Ok(BaseInput {
                    source: Source::File(path),
                    fingerprint: fnv64(&bytes),
                })
            }
            None => {
                let key = b.analog_key();
                let a = analogs::find(&key).ok_or_else(|| {
                    RenderError::mesh(
                        format!("analog:{key}"),
                        format!("no built-in analog for base {} (known: {})", b.name, {
                            analogs::ANALOGS
                                .iter()
                                .map(|a| a.key)
                                .collect::<Vec<_>>()
                                .join(", ")
                        }),
                    )
                })?;
                Ok(BaseInput {
                    source: Source::Analog(a),
                    fingerprint: fnv64(
                        format!("{a:?}/{}", analogs::ANALOG_SUBDIVISIONS).as_bytes(),
                    ),
                })
            }
        })
        .collect()
}

/// The base's display name (analogs labelled as such).
fn base_name(spec: &CubeSpec, i: usize, analog: bool) -> String {
    let b = &spec.bases[i];
    if analog {
        let key = b.analog_key();
        let name = analogs::find(&key).map_or(b.name.as_str(), |a| a.name);
        format!("{name} (analog)")
    } else {
        b.display_name()
    }
}

/// Version of the construction, part of every recipe hash: bump it whenever a change of the
/// code changes the models, so that resumed runs rebuild them.
pub const RECIPE_VERSION: u32 = 5;

fn recipe_hash(spec: &CubeSpec, inputs: &[BaseInput], m: &ModelPlan) -> String {
    let recipe = match m.kind {
        ModelKind::Base(i) => serde_json::json!({
            "version": RECIPE_VERSION,
            "coords": m.coords,
            "base": inputs[i].fingerprint,
            "seed": spec.seed,
            "normalisation": spec.normalisation,
            "detail": spec.detail,
        }),
        ModelKind::Morph { s1, s2, w } => serde_json::json!({
            "version": RECIPE_VERSION,
            "coords": m.coords,
            "s1": inputs[s1].fingerprint,
            "s2": inputs[s2].fingerprint,
            "w": w,
            "seed": spec.seed,
            "normalisation": spec.normalisation,
            "detail": spec.detail,
            "morph": spec.morph,
        }),
    };
    fnv64(recipe.to_string().as_bytes())
}

fn prepare_base(
    spec: &CubeSpec,
    i: usize,
    input: &BaseInput,
    needs_refined: bool,
) -> Result<Prepared> {
    let (mesh, report, origin) = match &input.source {
        Source::File(path) => {
            let (mesh, report) = TriMesh::load_obj(path)?;
            if !report.is_closed() {
                return Err(RenderError::mesh(
                    path,
                    format!(
                        "base model is not closed ({} boundary edge(s), {} non-manifold \
                         edge(s)): it has no volume centroid to normalise about",
                        report.boundary_edges, report.non_manifold_edges
                    ),
                )
                .into());
            }
            (mesh, report, path.clone())
        }
        Source::Analog(a) => (
            a.mesh(spec.seed),
            MeshReport::default(),
            PathBuf::from(format!("analog:{}", a.key)),
        ),
    };
    let ns = &spec.normalisation;
    let (mut mesh, mut norm) = normalise(&mesh, ns.radius, ns.align_principal_axes, &origin)?;
    if spec.detail.enabled {
        let detailed = apply_detail(&mesh, &spec.detail, spec.seed ^ (0x9E37 + i as u64));
        let (m2, n2) = normalise(&detailed, ns.radius, ns.align_principal_axes, &origin)?;
        mesh = m2;
        norm.moments = n2.moments;
        norm.rotation = n2.rotation * norm.rotation;
        norm.scale *= n2.scale;
    }
    let refined = needs_refined.then(|| refine(&mesh, spec.morph.refine_faces));
    Ok(Prepared {
        target: Target::new(mesh),
        refined,
        norm,
        report,
    })
}

fn read_record(dir: &Path, stem: &str) -> Option<ModelRecord> {
    let text = std::fs::read_to_string(dir.join(format!("{stem}.json"))).ok()?;
    serde_json::from_str(&text).ok()
}

fn up_to_date(dir: &Path, stem: &str, hash: &str) -> Option<ModelRecord> {
    let rec = read_record(dir, stem)?;
    let len = std::fs::metadata(dir.join(&rec.obj)).ok()?.len();
    (rec.recipe_hash == hash && len == rec.obj_bytes).then_some(rec)
}

#[allow(clippy::too_many_arguments)]
fn build_model(
    spec: &CubeSpec,
    m: &ModelPlan,
    prepared: &[Option<Prepared>],
    inputs: &[BaseInput],
    analog: bool,
    hash: String,
    out: &Path,
    tile: Option<u32>,
) -> Result<(ModelRecord, Option<Views>)> {
    let t0 = Instant::now();
    let stem = m.stem();
    let obj = format!("{stem}.obj");
    let origin = out.join(&obj);
    let ns = &spec.normalisation;
    let (mesh, mut quality, kind, source, stand_in, parents, base_info) = match m.kind {
        ModelKind::Base(i) => {
            let p = prepared[i].as_ref().expect("bases to build are prepared");
            let source = match &inputs[i].source {
                Source::File(path) => path.display().to_string(),
                Source::Analog(a) => format!("analog:{} — {}", a.key, a.source),
            };
            let quality = Quality {
                closed: false,
                boundary_edges: 0,
                non_manifold_edges: 0,
                volume_positive: false,
                volume_common_frame: None,
                volume_interpolated: None,
                volume_change: None,
                projection_volume_error: None,
                hausdorff_s1: None,
                hausdorff_s2: None,
                morph: None,
                degenerate_faces_dropped: p.report.degenerate_faces_dropped,
            };
            let stand_in = if analog {
                None
            } else {
                spec.bases[i].stand_in.clone()
            };
            (
                p.target.mesh.clone(),
                quality,
                "base",
                Some(source),
                stand_in,
                None,
                Some(p.norm),
            )
        }
        ModelKind::Morph { s1, s2, w } => {
            let p1 = prepared[s1].as_ref().expect("S1 prepared");
            let p2 = prepared[s2].as_ref().expect("S2 prepared");
            let s1_mesh = p1.refined.as_ref().unwrap_or(&p1.target.mesh);
            let (raw, stats) = morph(s1_mesh, &p2.target, w, &spec.morph.options());
            let v_raw = raw.mass_properties().volume;
            let v1 = p1.target.mesh.mass_properties().volume;
            let v2 = p2.target.mesh.mass_properties().volume;
            let v_interp = w * v1 + (1.0 - w) * v2;
            let cp = ClosestPoint::build(&raw);
            // Vertex i of the morph comes from vertex i of (refined) S1, and refinement keeps
            // S1's own vertices first: those pairs bound the distances to S1 and from S1's
            // vertices to the morph, which speeds up the exact Hausdorff search.
            let gap = |i: usize| raw.vertices[i].distance(s1_mesh.vertices[i]);
            let h1 = || {
                one_sided_hausdorff_bounded(&raw.vertices, p1.target.closest(), gap).max(
                    one_sided_hausdorff_bounded(&p1.target.mesh.vertices, &cp, gap),
                ) / ns.radius
            };
            let h2 = || {
                one_sided_hausdorff(&raw, p2.target.closest())
                    .max(one_sided_hausdorff(&p2.target.mesh, &cp))
                    / ns.radius
            };
            let (h1, h2) = rayon::join(h1, h2);
            let (mesh, _) = normalise(&raw, ns.radius, ns.align_principal_axes, &origin)?;
            let quality = Quality {
                closed: false,
                boundary_edges: 0,
                non_manifold_edges: 0,
                volume_positive: false,
                volume_common_frame: Some(v_raw),
                volume_interpolated: Some(v_interp),
                volume_change: Some(v_raw / v_interp - 1.0),
                projection_volume_error: Some(stats.projected_volume / v2 - 1.0),
                hausdorff_s1: Some(h1),
                hausdorff_s2: Some(h2),
                morph: Some(stats),
                degenerate_faces_dropped: 0,
            };
            let parents = Parents {
                s1: base_name(spec, s1, analog),
                s1_coords: spec.bases[s1].coords,
                s2: base_name(spec, s2, analog),
                s2_coords: spec.bases[s2].coords,
                w,
            };
            (mesh, quality, "morph", None, None, Some(parents), None)
        }
    };
    let edges = mesh.edge_report();
    quality.closed = edges.is_closed();
    quality.boundary_edges = edges.boundary_edges;
    quality.non_manifold_edges = edges.non_manifold_edges;
    let measures = measure(&mesh);
    quality.volume_positive = measures.volume > 0.0;
    let name = match (&parents, m.kind) {
        (Some(p), _) => format!("{:.2}·{} ⊕ {:.2}·{}", p.w, p.s1, 1.0 - p.w, p.s2),
        (None, ModelKind::Base(i)) => base_name(spec, i, analog),
        _ => unreachable!(),
    };
    let views = tile.map(|t| render_views(&mesh, t));
    mesh.write_obj(&origin)?;
    let obj_bytes = std::fs::metadata(&origin)
        .map_err(|e| RenderError::io(&origin, e))?
        .len();
    let record = ModelRecord {
        coords: m.coords,
        stem: stem.clone(),
        name,
        analog,
        kind: kind.into(),
        source,
        stand_in,
        parents,
        vertices: mesh.vertices.len(),
        faces: mesh.faces.len(),
        volume: measures.volume,
        principal_moments: measures.principal_moments,
        measures,
        quality,
        source_volume: base_info.map(|n| n.input_volume),
        source_units_per_unit: base_info.map(|n| 1.0 / n.scale),
        source_centroid: base_info.map(|n| n.centroid.to_array()),
        obj,
        obj_bytes,
        recipe_hash: hash,
        seconds: t0.elapsed().as_secs_f64(),
    };
    let json_path = out.join(format!("{stem}.json"));
    let text = serde_json::to_string_pretty(&record).map_err(|e| AnalysisError::Output {
        path: json_path.clone(),
        message: e.to_string(),
    })?;
    write_atomically(&json_path, |w| {
        std::io::Write::write_all(w, text.as_bytes())
    })?;
    Ok((record, views))
}

/// The contact-sheet fingerprint recorded in an earlier `cube.json`, if any.
fn previous_sheet_hash(path: &Path) -> Option<String> {
    let text = std::fs::read_to_string(path).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    v.get("contact_sheet_hash")?.as_str().map(str::to_owned)
}

fn range(values: impl Iterator<Item = f64>) -> [f64; 2] {
    values.fold([f64::NAN, f64::NAN], |[lo, hi], v| [lo.min(v), hi.max(v)])
}

/// Summarises the records.
pub fn summarise(records: &[ModelRecord], analog: bool) -> Summary {
    let morphs: Vec<&ModelRecord> = records.iter().filter(|r| r.kind == "morph").collect();
    let stats: Vec<MorphStats> = morphs.iter().filter_map(|r| r.quality.morph).collect();
    Summary {
        models: records.len(),
        bases: records.len() - morphs.len(),
        morphs: morphs.len(),
        analog,
        not_closed: records
            .iter()
            .filter(|r| !r.quality.closed)
            .map(|r| r.stem.clone())
            .collect(),
        nonpositive_volume: records
            .iter()
            .filter(|r| !r.quality.volume_positive)
            .map(|r| r.stem.clone())
            .collect(),
        volume_change_range: range(morphs.iter().filter_map(|r| r.quality.volume_change)),
        projection_volume_error_range: range(
            morphs
                .iter()
                .filter_map(|r| r.quality.projection_volume_error),
        ),
        hausdorff_s1_range: range(morphs.iter().filter_map(|r| r.quality.hausdorff_s1)),
        hausdorff_s2_range: range(morphs.iter().filter_map(|r| r.quality.hausdorff_s2)),
        relaxed_faces: stats.iter().map(|s| s.relaxed_faces).sum(),
        models_with_relaxed_faces: stats.iter().filter(|s| s.relaxed_faces > 0).count(),
        stretched_after: stats.iter().map(|s| s.stretched_after).sum(),
        radial_misses: stats.iter().map(|s| s.radial_misses).sum(),
        flipped_faces: stats.iter().map(|s| s.flipped_faces).sum(),
    }
}

/// Builds (or resumes building) the cube described by `spec`.
pub fn build_cube(
    spec: &CubeSpec,
    opts: &BuildOptions,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<CubeReport> {
    let t0 = Instant::now();
    let out = opts.out_dir.as_path();
    std::fs::create_dir_all(out).map_err(|e| RenderError::io(out, e))?;
    let models = plan(spec).map_err(|message| AnalysisError::Spec {
        path: PathBuf::from(&spec.name),
        key: "lines".into(),
        message,
    })?;
    let analog = opts.shapes_dir.is_none();
    progress(Progress::Stage("checking base models"));
    let inputs = base_inputs(spec, opts)?;
    let hashes: Vec<String> = models
        .iter()
        .map(|m| recipe_hash(spec, &inputs, m))
        .collect();
    let existing: Vec<Option<ModelRecord>> = models
        .iter()
        .zip(&hashes)
        .map(|(m, h)| {
            if opts.force {
                None
            } else {
                up_to_date(out, &m.stem(), h)
            }
        })
        .collect();
    let todo: Vec<usize> = (0..models.len())
        .filter(|&k| existing[k].is_none())
        .collect();
    progress(Progress::Planned {
        total: models.len(),
        to_build: todo.len(),
    });
    // Which bases are needed, and which as S1 (refined).
    let mut needed = vec![false; spec.bases.len()];
    let mut as_s1 = vec![false; spec.bases.len()];
    for &k in &todo {
        match models[k].kind {
            ModelKind::Base(i) => needed[i] = true,
            ModelKind::Morph { s1, s2, .. } => {
                needed[s1] = true;
                needed[s2] = true;
                as_s1[s1] = true;
            }
        }
    }
    progress(Progress::Stage("loading and normalising base models"));
    let prepared: Vec<Option<Prepared>> = (0..spec.bases.len())
        .into_par_iter()
        .map(|i| {
            needed[i]
                .then(|| prepare_base(spec, i, &inputs[i], as_s1[i]))
                .transpose()
        })
        .collect::<Result<_>>()?;
    progress(Progress::Stage("building models"));
    let tile = spec
        .contact_sheet
        .enabled
        .then_some(spec.contact_sheet.tile_px);
    let built: Vec<(usize, ModelRecord, Option<Views>)> = todo
        .par_iter()
        .map(|&k| {
            let (rec, views) = build_model(
                spec,
                &models[k],
                &prepared,
                &inputs,
                analog,
                hashes[k].clone(),
                out,
                tile,
            )?;
            progress(Progress::Built { stem: &rec.stem });
            Ok((k, rec, views))
        })
        .collect::<Result<_>>()?;
    drop(prepared);
    let mut records: Vec<Option<ModelRecord>> = existing;
    let mut views: Vec<Option<Views>> = vec![None; models.len()];
    for (k, rec, v) in built {
        records[k] = Some(rec);
        views[k] = v;
    }
    let records: Vec<ModelRecord> = records
        .into_iter()
        .map(|r| r.expect("all models"))
        .collect();
    let sheet_hash = tile.map(|t| {
        let joined: String = records.iter().map(|r| r.recipe_hash.as_str()).collect();
        fnv64(format!("{joined}/{t}/{}", spec.contact_sheet.columns).as_bytes())
    });
    let sheet_path = out.join("contact_sheet.png");
    let sheet_current = todo.is_empty()
        && sheet_path.is_file()
        && previous_sheet_hash(&out.join("cube.json")) == sheet_hash;
    if let (Some(t), false) = (tile, sheet_current) {
        progress(Progress::Stage("contact sheet"));
        let missing: Vec<usize> = (0..models.len()).filter(|&k| views[k].is_none()).collect();
        let rendered: Vec<(usize, Views)> = missing
            .par_iter()
            .map(|&k| {
                let path = out.join(&records[k].obj);
                let (mesh, _) = TriMesh::load_obj(&path)?;
                Ok((k, render_views(&mesh, t)))
            })
            .collect::<Result<_>>()?;
        for (k, v) in rendered {
            views[k] = Some(v);
        }
        let mut order: Vec<usize> = (0..models.len()).collect();
        order.sort_by_key(|&k| models[k].coords);
        let sheet: Vec<(String, Views)> = order
            .iter()
            .map(|&k| (models[k].stem(), views[k].take().expect("rendered")))
            .collect();
        write_contact_sheet(&sheet_path, &sheet, spec.contact_sheet.columns)?;
    }
    let report = CubeReport {
        name: spec.name.clone(),
        shapes_dir: opts.shapes_dir.as_ref().map(|d| d.display().to_string()),
        built: todo.len(),
        reused: models.len() - todo.len(),
        seconds: t0.elapsed().as_secs_f64(),
        contact_sheet_hash: sheet_hash,
        summary: summarise(&records, analog),
        models: records,
    };
    let path = out.join("cube.json");
    let text = serde_json::to_string_pretty(&report).map_err(|e| AnalysisError::Output {
        path: path.clone(),
        message: e.to_string(),
    })?;
    write_atomically(&path, |w| std::io::Write::write_all(w, text.as_bytes()))?;
    Ok(report)
}
