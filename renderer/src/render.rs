//! Rendering a scene end to end: integrator, sensor, and the three output files.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::error::Result;
use crate::format::image::{write_radiance_exr, write_sensor_jpeg, write_sensor_png};
use crate::integrator::{Layers, RayStats, render};
use crate::scene::{ImageFormat, SceneSpec};
use crate::sensor::expose;
use crate::sidecar::Sidecar;
use crate::world::World;

/// Options that override or extend a scene when rendering.
#[derive(Clone, Debug, Default)]
pub struct RenderOptions {
    /// Directory the outputs go to.
    pub out_dir: PathBuf,
    /// Samples per pixel instead of the scene's.
    pub spp: Option<u32>,
    /// Metadata recorded as the sidecar's `model.metadata` (a harness's own labels, e.g. shape coordinates).
    pub model_metadata: Option<serde_json::Value>,
}

/// What one render did.
#[derive(Clone, Debug)]
pub struct RenderSummary {
    /// Image name.
    pub name: String,
    /// Wall-clock seconds, integrator and sensor.
    pub seconds: f64,
    /// Samples per pixel used.
    pub spp: u32,
    /// Rays traced.
    pub rays: RayStats,
    /// Files written (EXR, sensor image, sidecar).
    pub files: Vec<PathBuf>,
    /// Warnings (open mesh, dropped faces, blank image, saturation).
    pub warnings: Vec<String>,
    /// The ground truth written beside the image, as written.
    pub sidecar: Sidecar,
}

impl RenderSummary {
    /// Millions of rays per second.
    pub fn mrays_per_second(&self) -> f64 {
        self.rays.total() as f64 / self.seconds.max(1e-9) / 1e6
    }
}

/// Reads a scene file and renders it.
pub fn render_scene_file(
    path: &Path,
    options: &RenderOptions,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<RenderSummary> {
    let spec = SceneSpec::load(path)?;
    let world = World::new(spec)?;
    render_world(&world, options, progress)
}

/// Renders a prepared world and writes `NAME.exr`, `NAME.png` (or `.jpg`) and `NAME.json`.
pub fn render_world(
    world: &World,
    options: &RenderOptions,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<RenderSummary> {
    let spec = &world.spec;
    let spp = options.spp.unwrap_or(spec.render.spp);
    let mut warnings: Vec<String> = world
        .mesh_report
        .as_ref()
        .map(|r| r.warnings())
        .unwrap_or_default();
    let start = Instant::now();
    let layers = Layers {
        depth: spec.output.depth,
        normals: spec.output.normals,
        mask: spec.output.mask,
    };
    let radiance = render(world, spp, layers, progress);
    let (w, h) = (radiance.width as usize, radiance.height as usize);
    let sensor = expose(
        &radiance.radiance,
        w,
        h,
        &spec.sensor,
        world.sun_facing_radiance(),
        spec.seed,
    );
    let seconds = start.elapsed().as_secs_f64();
    if sensor.blank {
        warnings.push("the body is not visible: the image is blank".into());
    }
    if sensor.saturated_pixels > 0 {
        warnings.push(format!("{} pixel(s) saturated", sensor.saturated_pixels));
    }
    let dir = &options.out_dir;
    let exr_path = dir.join(format!("{}.exr", spec.name));
    let (image_path, image_name) = match spec.sensor.format {
        ImageFormat::Png => (
            dir.join(format!("{}.png", spec.name)),
            format!("{}.png", spec.name),
        ),
        ImageFormat::Jpeg { .. } => (
            dir.join(format!("{}.jpg", spec.name)),
            format!("{}.jpg", spec.name),
        ),
    };
    let json_path = dir.join(format!("{}.json", spec.name));
    write_radiance_exr(&exr_path, &radiance)?;
    match spec.sensor.format {
        ImageFormat::Png => write_sensor_png(&image_path, &sensor)?,
        ImageFormat::Jpeg { quality } => write_sensor_jpeg(&image_path, &sensor, quality)?,
    }
    let mut sidecar = Sidecar::new(
        world,
        spp,
        &radiance.sampling,
        &sensor,
        vec![format!("{}.exr", spec.name), image_name],
        seconds,
        warnings.clone(),
    );
    if let Some(model) = &mut sidecar.model {
        model.metadata = options.model_metadata.clone();
    }
    // The sidecar goes last: its presence marks a complete set of outputs.
    sidecar.write(&json_path)?;
    Ok(RenderSummary {
        name: spec.name.clone(),
        seconds,
        spp,
        rays: radiance.stats,
        files: vec![exr_path, image_path, json_path],
        warnings,
        sidecar,
    })
}
