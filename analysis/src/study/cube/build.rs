//! Building the whole cube: load (or generate) and normalise the bases, morph the
//! intermediates in parallel, re-normalise and measure every model, and write
//! `l-r-c.obj` + `l-r-c.json` per model, `cube.json` and `contact_sheet.png`.
//!
//! Resumable (see [`super::resume`]): a model whose OBJ and record exist and whose record's
//! recipe hash matches the current spec and inputs is not rebuilt. Every file is written
//! atomically. [`BuildOptions::only`] restricts a run to some models (for a quick look or a
//! test); `cube.json` then lists only those, and a later full run reuses them.

use std::path::{Path, PathBuf};
use std::time::Instant;

use rayon::prelude::*;

use super::layout::{ModelKind, ModelPlan, stem};
use super::morph::{MorphStats, Target, morph};
use super::normalise::{Normalisation, normalise};
use super::records::{CubeReport, ModelRecord, Parents, Quality, RecordKind, summarise};
use super::resume::{fnv64, previous_sheet_hash, recipe_hash, sheet_hash, up_to_date};
use super::sheet::{Views, render_views, write_contact_sheet};
use super::spec::{Coord, CubeSpec, plan};
use crate::atomic_write;
use crate::error::{AnalysisError, Result};
use renderer::RenderError;
use renderer::geometry::analogs::{self, Analog};
use renderer::geometry::detail::apply_detail;
use renderer::geometry::measures::{measure, one_sided_hausdorff, one_sided_hausdorff_bounded};
use renderer::geometry::{ClosestPoint, MeshReport, TriMesh, refine};

/// Where the inputs come from, where the outputs go, and which models to build.
#[derive(Clone, Debug, Default)]
pub struct BuildOptions {
    /// The shapes directory; `None` uses the built-in analogs.
    pub shapes_dir: Option<PathBuf>,
    /// The output directory.
    pub out_dir: PathBuf,
    /// Rebuild every model (of the selection) even when an up-to-date one exists.
    pub force: bool,
    /// Build only the models at these coordinates (bases or morphs; a morph's parent bases
    /// are loaded but not written), and list only them in `cube.json`. `None`: the whole cube.
    /// A coordinate with no model is an error.
    pub only: Option<Vec<Coord>>,
}

/// Progress reports of [`build_cube`].
#[derive(Clone, Copy, Debug)]
pub enum Progress<'a> {
    /// A stage begins (human-readable).
    Stage(&'a str),
    /// The plan is known: `total` models, of which `to_build` must be (re)built.
    Planned {
        /// Models this run covers: the whole cube, or the [`BuildOptions::only`] selection.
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

/// Finds every base (file or analog) and fingerprints its content.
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

/// Loads (or generates) base `i`, normalises it, adds the surface detail if enabled, and
/// refines it when it serves as S1 of a morph.
fn prepare_base(
    spec: &CubeSpec,
    i: usize,
    input: &BaseInput,
    needs_refined: bool,
) -> Result<Prepared> {
    let (mesh, report, origin) = match &input.source {
        Source::File(path) => {
            let (mesh, report) = TriMesh::load(path)?;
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

/// What every model build shares.
struct BuildContext<'a> {
    spec: &'a CubeSpec,
    /// The prepared bases, `None` for those this run does not need.
    prepared: &'a [Option<Prepared>],
    inputs: &'a [BaseInput],
    analog: bool,
    out: &'a Path,
    /// Contact-sheet tile size, if a sheet is made (views are rendered while the mesh is at
    /// hand).
    tile: Option<u32>,
}

/// One model written to disk.
struct BuiltModel {
    record: ModelRecord,
    views: Option<Views>,
}

/// A model's normalised mesh and what the record says of its origin, before measuring.
struct Shape {
    mesh: TriMesh,
    name: String,
    kind: RecordKind,
    source: Option<String>,
    stand_in: Option<String>,
    parents: Option<Parents>,
    /// Bases: how the source was normalised.
    base_norm: Option<Normalisation>,
    /// Morphs: the figures of the morph.
    morph: Option<MorphFigures>,
    degenerate_faces_dropped: usize,
}

/// The quality figures only a morph has (see [`Quality`]).
struct MorphFigures {
    volume_common_frame: f64,
    volume_interpolated: f64,
    projection_volume_error: f64,
    hausdorff_s1: f64,
    hausdorff_s2: f64,
    stats: MorphStats,
}

impl BuildContext<'_> {
    fn base_shape(&self, i: usize) -> Shape {
        let p = self.prepared[i]
            .as_ref()
            .expect("bases to build are prepared");
        let source = match &self.inputs[i].source {
            Source::File(path) => path.display().to_string(),
            Source::Analog(a) => format!("analog:{} — {}", a.key, a.source),
        };
        Shape {
            mesh: p.target.mesh.clone(),
            name: base_name(self.spec, i, self.analog),
            kind: RecordKind::Base,
            source: Some(source),
            stand_in: if self.analog {
                None
            } else {
                self.spec.bases[i].stand_in.clone()
            },
            parents: None,
            base_norm: Some(p.norm),
            morph: None,
            degenerate_faces_dropped: p.report.degenerate_faces_dropped,
        }
    }

    fn morph_shape(&self, s1: usize, s2: usize, w: f64, origin: &Path) -> Result<Shape> {
        let spec = self.spec;
        let ns = &spec.normalisation;
        let p1 = self.prepared[s1].as_ref().expect("S1 prepared");
        let p2 = self.prepared[s2].as_ref().expect("S2 prepared");
        let s1_mesh = p1.refined.as_ref().unwrap_or(&p1.target.mesh);
        let (raw, stats) = morph(s1_mesh, &p2.target, w, &spec.morph.options());
        let v_raw = raw.mass_properties().volume;
        let v1 = p1.target.mesh.mass_properties().volume;
        let v2 = p2.target.mesh.mass_properties().volume;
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
        let (mesh, _) = normalise(&raw, ns.radius, ns.align_principal_axes, origin)?;
        let parents = Parents {
            s1: base_name(spec, s1, self.analog),
            s1_coords: spec.bases[s1].coords,
            s2: base_name(spec, s2, self.analog),
            s2_coords: spec.bases[s2].coords,
            w,
        };
        Ok(Shape {
            mesh,
            name: format!("{:.2}·{} ⊕ {:.2}·{}", w, parents.s1, 1.0 - w, parents.s2),
            kind: RecordKind::Morph,
            source: None,
            stand_in: None,
            parents: Some(parents),
            base_norm: None,
            morph: Some(MorphFigures {
                volume_common_frame: v_raw,
                volume_interpolated: w * v1 + (1.0 - w) * v2,
                projection_volume_error: stats.projected_volume / v2 - 1.0,
                hausdorff_s1: h1,
                hausdorff_s2: h2,
                stats,
            }),
            degenerate_faces_dropped: 0,
        })
    }

    /// Makes model `m`, measures it, and writes its OBJ and record (with recipe `hash`).
    fn build_model(&self, m: &ModelPlan, hash: String) -> Result<BuiltModel> {
        let t0 = Instant::now();
        let stem = m.stem();
        let obj = format!("{stem}.obj");
        let origin = self.out.join(&obj);
        let shape = match m.kind {
            ModelKind::Base(i) => self.base_shape(i),
            ModelKind::Morph { s1, s2, w } => self.morph_shape(s1, s2, w, &origin)?,
        };
        let mesh = &shape.mesh;
        let edges = mesh.edge_report();
        let measures = measure(mesh);
        let f = shape.morph.as_ref();
        let quality = Quality {
            closed: edges.is_closed(),
            boundary_edges: edges.boundary_edges,
            non_manifold_edges: edges.non_manifold_edges,
            volume_positive: measures.volume > 0.0,
            volume_common_frame: f.map(|f| f.volume_common_frame),
            volume_interpolated: f.map(|f| f.volume_interpolated),
            volume_change: f.map(|f| f.volume_common_frame / f.volume_interpolated - 1.0),
            projection_volume_error: f.map(|f| f.projection_volume_error),
            hausdorff_s1: f.map(|f| f.hausdorff_s1),
            hausdorff_s2: f.map(|f| f.hausdorff_s2),
            morph: f.map(|f| f.stats),
            degenerate_faces_dropped: shape.degenerate_faces_dropped,
        };
        let views = self.tile.map(|t| render_views(mesh, t));
        mesh.write_obj(&origin)?;
        let obj_bytes = std::fs::metadata(&origin)
            .map_err(|e| RenderError::io(&origin, e))?
            .len();
        let base = shape.base_norm;
        let record = ModelRecord {
            coords: m.coords,
            stem: stem.clone(),
            name: shape.name,
            analog: self.analog,
            kind: shape.kind,
            source: shape.source,
            stand_in: shape.stand_in,
            parents: shape.parents,
            vertices: mesh.vertices.len(),
            faces: mesh.faces.len(),
            volume: measures.volume,
            principal_moments: measures.principal_moments,
            measures,
            quality,
            source_volume: base.map(|n| n.input_volume),
            source_units_per_unit: base.map(|n| 1.0 / n.scale),
            source_centroid: base.map(|n| n.centroid.to_array()),
            obj,
            obj_bytes,
            recipe_hash: hash,
            seconds: t0.elapsed().as_secs_f64(),
        };
        write_json(&self.out.join(format!("{stem}.json")), &record)?;
        Ok(BuiltModel { record, views })
    }
}

/// Writes `value` as pretty JSON (no final line break) to `path` atomically.
fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<()> {
    atomic_write::bytes(path, atomic_write::pretty_json(path, value)?.as_bytes())
}

/// The models of `all` that `only` selects (all of them for `None`), in plan order.
fn select(spec: &CubeSpec, all: &[ModelPlan], only: Option<&[Coord]>) -> Result<Vec<ModelPlan>> {
    let Some(only) = only else {
        return Ok(all.to_vec());
    };
    if only.is_empty() {
        return Err(AnalysisError::Invalid(format!(
            "cube \"{}\": the selection of models to build is empty",
            spec.name
        )));
    }
    let mut unknown: Vec<String> = Vec::new();
    for &c in only {
        let s = stem(c);
        if !all.iter().any(|m| m.coords == c) && !unknown.contains(&s) {
            unknown.push(s);
        }
    }
    if !unknown.is_empty() {
        return Err(AnalysisError::Invalid(format!(
            "cube \"{}\" has no model at {}: it has {} models ({} bases and the intermediates \
             on its lines)",
            spec.name,
            unknown.join(", "),
            all.len(),
            spec.bases.len()
        )));
    }
    Ok(all
        .iter()
        .filter(|m| only.contains(&m.coords))
        .copied()
        .collect())
}

/// Builds (or resumes building) the cube described by `spec`, or the models of it that
/// [`BuildOptions::only`] selects.
pub fn build_cube(
    spec: &CubeSpec,
    opts: &BuildOptions,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<CubeReport> {
    let t0 = Instant::now();
    let out = opts.out_dir.as_path();
    let all = plan(spec).map_err(|message| AnalysisError::Spec {
        path: PathBuf::from(&spec.name),
        key: "lines".into(),
        message,
    })?;
    let models = select(spec, &all, opts.only.as_deref())?;
    std::fs::create_dir_all(out).map_err(|e| RenderError::io(out, e))?;
    let analog = opts.shapes_dir.is_none();
    progress(Progress::Stage("checking base models"));
    let inputs = base_inputs(spec, opts)?;
    let fingerprints: Vec<String> = inputs.iter().map(|b| b.fingerprint.clone()).collect();
    let hashes: Vec<String> = models
        .iter()
        .map(|m| recipe_hash(spec, &fingerprints, m))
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
    let ctx = BuildContext {
        spec,
        prepared: &prepared,
        inputs: &inputs,
        analog,
        out,
        tile,
    };
    let built: Vec<(usize, BuiltModel)> = todo
        .par_iter()
        .map(|&k| {
            let b = ctx.build_model(&models[k], hashes[k].clone())?;
            progress(Progress::Built {
                stem: &b.record.stem,
            });
            Ok((k, b))
        })
        .collect::<Result<_>>()?;
    drop(prepared);
    let mut records: Vec<Option<ModelRecord>> = existing;
    let mut views: Vec<Option<Views>> = vec![None; models.len()];
    for (k, b) in built {
        records[k] = Some(b.record);
        views[k] = b.views;
    }
    let records: Vec<ModelRecord> = records
        .into_iter()
        .map(|r| r.expect("all models"))
        .collect();
    let sheet_fingerprint = tile.map(|t| sheet_hash(&records, t, spec.contact_sheet.columns));
    let sheet_path = out.join("contact_sheet.png");
    let sheet_current = todo.is_empty()
        && sheet_path.is_file()
        && previous_sheet_hash(&out.join("cube.json")) == sheet_fingerprint;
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
        contact_sheet_hash: sheet_fingerprint,
        summary: summarise(&records, analog),
        models: records,
    };
    write_json(&out.join("cube.json"), &report)?;
    Ok(report)
}
