//! `study scene`: the scene of a study image as a `render-scene` TOML file, with the model's
//! OBJ beside it, so that one image can be reproduced and varied outside the study.
//!
//! The scene is the one the study renders ([`StudyImage::scene`], with the run's plan, quick or
//! full), written by [`renderer::scene::SceneSpec::to_toml`]; only its mesh path changes, to
//! the copy of the model beside the file. The models are built (or reused) by the cube builder
//! in `DIR/cube/`, as `study run` builds them in its own `cube/`, so `render-scene` on a
//! written file gives the study's PNG and EXR byte for byte.

use std::path::{Path, PathBuf};

use renderer::output::write_atomically;
use renderer::scene::ShapeSpec;

use super::cube::spec::Coord;
use super::executor::{create_dirs, cube_for};
use super::images::StudyImage;
use super::options::RunProgress;
use super::spec::StudySpec;
use super::spec::plan_of;
use super::view::View;
use crate::error::{AnalysisError, Result};

/// What `study scene` writes, and where.
#[derive(Clone, Debug)]
pub struct SceneFilesOptions {
    /// The output directory: one `l-r-c_view.toml` per image, one `l-r-c.obj` per model, and
    /// the builder's `cube/`.
    pub out_dir: PathBuf,
    /// The scenes of a `--quick` run (the spec's `[render.quick]`).
    pub quick: bool,
    /// The models, by cube coordinates.
    pub cells: Vec<Coord>,
    /// The views.
    pub views: Vec<View>,
}

/// Writes the scene file of every image `cells × views` of the study `spec` (read from
/// `spec_path`) into `opts.out_dir`, with each model's OBJ beside them; returns the scene
/// files written, models in cube order, views in the order given.
pub fn write_scene_files(
    spec: &StudySpec,
    spec_path: &Path,
    opts: &SceneFilesOptions,
    progress: &(dyn Fn(RunProgress) + Sync),
) -> Result<Vec<PathBuf>> {
    if spec.sweep.is_some() {
        return Err(AnalysisError::Invalid(format!(
            "{} has a [sweep] part: its images belong to the sweep's points; write the scenes \
             of its base study (the spec without [sweep])",
            spec_path.display()
        )));
    }
    if opts.cells.is_empty() || opts.views.is_empty() {
        return Err(AnalysisError::Invalid(
            "no images: give at least one cell (--only) and one view".into(),
        ));
    }
    let out = &opts.out_dir;
    let cube_dir = out.join("cube");
    create_dirs(&[out, &cube_dir])?;
    super::stale::remove_stale_temporaries(out)?;
    let plan = plan_of(spec, opts.quick);
    let cube = cube_for(
        spec,
        spec.shapes_dir(spec_path),
        &cube_dir,
        Some(opts.cells.clone()),
        progress,
    )?;
    progress(RunProgress::Stage("scene files"));
    let radius = spec.cube.normalisation.radius;
    let mut written = Vec::new();
    for model in &cube.models {
        let built = cube_dir.join(&model.obj);
        let beside = out.join(&model.obj);
        let bytes = std::fs::read(&built).map_err(|e| AnalysisError::io(&built, e))?;
        write_atomically(&beside, |w| std::io::Write::write_all(w, &bytes))?;
        for &view in &opts.views {
            let job = StudyImage::new(model, &cube_dir, view, &plan);
            let mut scene = job.scene(&plan, radius, spec_path);
            scene.base_dir = out.clone();
            scene.body.shape = ShapeSpec::Mesh(model.obj.clone().into());
            let path = out.join(format!("{}.toml", job.name));
            let body = scene.to_toml().map_err(|(key, message)| {
                AnalysisError::Invalid(format!("{}: `{key}`: {message}", path.display()))
            })?;
            let text = format!(
                "# The study image {name} of {spec} ({which} plan), model {model}.\n\
                 # `render-scene {file}` renders the study's {name}.png and .exr byte for byte.\n\n\
                 {body}",
                name = job.name,
                spec = spec_path.display(),
                which = if opts.quick { "quick" } else { "full" },
                model = model.name,
                file = path.display(),
            );
            write_atomically(&path, |w| std::io::Write::write_all(w, text.as_bytes()))?;
            progress(RunProgress::Image { name: &job.name });
            written.push(path);
        }
    }
    Ok(written)
}
