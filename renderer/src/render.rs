//! Rendering a scene end to end: integrator, sensor, and the three output files.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use crate::error::{RenderError, Result};
use crate::format::image::{write_exr, write_jpeg, write_png};
use crate::integrator::{Layers, RadianceImage, RayStats, render_cancellable};
use crate::scene::{ImageFormat, SceneSpec};
use crate::sensor::{SensorImage, expose};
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

/// A finished render held in memory: what [`render_world`] writes, before it is written.
#[derive(Clone, Debug)]
pub struct Rendered {
    /// Image name (the scene's `name`, the stem of every output file).
    pub name: String,
    /// The sensor image's file format.
    pub format: ImageFormat,
    /// The radiance image and its auxiliary layers.
    pub radiance: RadianceImage,
    /// The sensor's digital numbers.
    pub sensor: SensorImage,
    /// The ground truth, as [`Rendered::write`] writes it beside the image.
    pub sidecar: Sidecar,
    /// Wall-clock seconds, integrator and sensor.
    pub seconds: f64,
    /// Samples per pixel used.
    pub spp: u32,
    /// Warnings (open mesh, dropped faces, blank image, saturation).
    pub warnings: Vec<String>,
}

impl Rendered {
    /// The three output files in `dir`: `NAME.exr`, `NAME.png` (or `.jpg`), `NAME.json`.
    pub fn file_paths(&self, dir: &Path) -> [PathBuf; 3] {
        let extension = match self.format {
            ImageFormat::Png => "png",
            ImageFormat::Jpeg { .. } => "jpg",
        };
        [
            dir.join(format!("{}.exr", self.name)),
            dir.join(format!("{}.{extension}", self.name)),
            dir.join(format!("{}.json", self.name)),
        ]
    }

    /// Writes the EXR, the sensor image and the sidecar (last: its presence marks a complete
    /// set of outputs) into `dir`, each atomically, and returns their paths.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>> {
        let [exr_path, image_path, json_path] = self.file_paths(dir);
        write_radiance_exr(&exr_path, &self.radiance)?;
        match self.format {
            ImageFormat::Png => write_sensor_png(&image_path, &self.sensor)?,
            ImageFormat::Jpeg { quality } => write_sensor_jpeg(&image_path, &self.sensor, quality)?,
        }
        self.sidecar.write(&json_path)?;
        Ok(vec![exr_path, image_path, json_path])
    }
}

/// Renders a prepared world into memory (integrator, sensor, sidecar), writing nothing; stops
/// with [`RenderError::Cancelled`] when `cancel` becomes true. `options.out_dir` is not used.
pub fn render_in_memory(
    world: &World,
    options: &RenderOptions,
    progress: &(dyn Fn(u64) + Sync),
    cancel: &AtomicBool,
) -> Result<Rendered> {
    let spec = &world.spec;
    let spp = options.spp.unwrap_or(spec.render.spp);
    let mut warnings: Vec<String> = world
        .mesh_report
        .as_ref()
        .map(|r| r.warnings())
        .unwrap_or_default();
    let start = Instant::now();
    let made = world
        .horizon()
        .map(|(map, _)| (map.probe_seconds(), map.probed()));
    let horizon_setup_s = start.elapsed().as_secs_f64();
    let layers = Layers {
        depth: spec.output.depth,
        normals: spec.output.normals,
        mask: spec.output.mask,
    };
    let radiance =
        render_cancellable(world, spp, layers, progress, cancel).ok_or(RenderError::Cancelled)?;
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
    let image_name = match spec.sensor.format {
        ImageFormat::Png => format!("{}.png", spec.name),
        ImageFormat::Jpeg { .. } => format!("{}.jpg", spec.name),
    };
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
    if let (Some(t), Some((map, _)), Some((probe_s, probed))) =
        (&mut sidecar.timings, world.horizon(), made)
    {
        t.horizon_setup_s = Some(horizon_setup_s);
        t.horizon_probe_cpu_s = Some(map.probe_seconds() - probe_s);
        t.horizon_entries_probed = Some(map.probed() - probed);
        t.horizon_faces = Some(map.len());
    }
    Ok(Rendered {
        name: spec.name.clone(),
        format: spec.sensor.format,
        radiance,
        sensor,
        sidecar,
        seconds,
        spp,
        warnings,
    })
}

/// Writes the radiance image (channel `Y`) and the layers it carries (`depth`, `N.X`, `N.Y`,
/// `N.Z`, `mask`) with [`write_exr`].
pub fn write_radiance_exr(path: &Path, img: &RadianceImage) -> Result<()> {
    let mut channels = vec![("Y", img.radiance.clone())];
    if let Some(d) = &img.depth {
        channels.push(("depth", d.clone()));
    }
    if let Some(n) = &img.normals {
        for (k, name) in ["N.X", "N.Y", "N.Z"].into_iter().enumerate() {
            channels.push((name, n.iter().map(|v| v[k]).collect()));
        }
    }
    if let Some(m) = &img.mask {
        channels.push(("mask", m.clone()));
    }
    write_exr(path, img.width as usize, img.height as usize, channels)
}

/// Writes the sensor image as a grey PNG ([`write_png`]): 8-bit for up to 8 ADC bits, 16-bit
/// above.
pub fn write_sensor_png(path: &Path, img: &SensorImage) -> Result<()> {
    write_png(path, img.width, img.height, &img.dn, img.bits > 8)
}

/// Writes the (8-bit) sensor image as a grey JPEG at `quality` (1–100) ([`write_jpeg`]).
pub fn write_sensor_jpeg(path: &Path, img: &SensorImage, quality: u8) -> Result<()> {
    write_jpeg(path, img.width, img.height, &img.dn, quality)
}

/// Renders a prepared world and writes `NAME.exr`, `NAME.png` (or `.jpg`) and `NAME.json`.
pub fn render_world(
    world: &World,
    options: &RenderOptions,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<RenderSummary> {
    let rendered = render_in_memory(world, options, progress, &AtomicBool::new(false))?;
    let files = rendered.write(&options.out_dir)?;
    Ok(RenderSummary {
        name: rendered.name,
        seconds: rendered.seconds,
        spp: rendered.spp,
        rays: rendered.radiance.stats,
        files,
        warnings: rendered.warnings,
        sidecar: rendered.sidecar,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::CameraSpec;

    fn small_world() -> World {
        let mut camera = CameraSpec::at(glam::DVec3::new(0.0, -20.0, 0.0));
        camera.resolution = [96, 64];
        World::new(
            SceneSpec::sphere(1.0)
                .with_camera(camera)
                .with_sampling(4, 1),
        )
        .unwrap()
    }

    #[test]
    fn in_memory_render_is_what_render_world_writes() {
        let world = small_world();
        let dir = tempfile::tempdir().unwrap();
        let options = RenderOptions {
            out_dir: dir.path().to_owned(),
            ..RenderOptions::default()
        };
        let summary = render_world(&world, &options, &|_| {}).unwrap();
        let rendered =
            render_in_memory(&world, &options, &|_| {}, &AtomicBool::new(false)).unwrap();
        let written = crate::format::image::read_exr(&summary.files[0]).unwrap();
        assert_eq!(written.data, rendered.radiance.radiance);
        assert_eq!(rendered.file_paths(dir.path()).to_vec(), summary.files);
        assert!(rendered.radiance.radiance.iter().any(|&x| x > 0.0));
    }

    #[test]
    fn a_cancelled_render_stops_and_writes_nothing() {
        let world = small_world();
        let tiles = std::sync::atomic::AtomicU64::new(0);
        let cancel = AtomicBool::new(true);
        let result = render_in_memory(
            &world,
            &RenderOptions::default(),
            &|_| {
                tiles.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            },
            &cancel,
        );
        assert!(matches!(result, Err(RenderError::Cancelled)));
        assert_eq!(tiles.into_inner(), 0, "no tile ran after the flag was set");
    }
}
