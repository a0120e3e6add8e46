//! `shapecube._native`: the Rust side of the `shapecube` Python package.
//!
//! Thin bindings over the public APIs of `renderer` and `analysis`, doing what `render-scene`,
//! `analyze` and `study` do: scenes are read and validated by [`SceneSpec`], rendered by
//! [`render_in_memory`] (the code `render-scene` writes its files with), estimated through the
//! method registry and recorded as [`MethodResult`]s, studies run by [`run_study`] and merged by
//! [`merge()`]. The pure-Python part (`python/shapecube/`) chooses the input form, checks dtypes
//! and raises the package's exception classes, which this module looks up by name.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use analysis::methods::{Context, Options, REGISTRY, by_name};
use analysis::result::MethodResult;
use analysis::sidecar::Sidecar;
use analysis::study::cube::parse_coords;
use analysis::study::{RunOptions, RunProgress, Shard, StudySpec, View, merge, run_study};
use analysis::{Image, Lighting};
use numpy::ndarray::{ArrayView2, ArrayView3};
use numpy::{PyArray2, PyArray3, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyKeyboardInterrupt, PyOSError, PyValueError};
use pyo3::prelude::*;
use renderer::RenderError;
use renderer::error::about_file;
use renderer::render::{RenderOptions, Rendered, render_in_memory};
use renderer::scene::SceneSpec;
use renderer::world::World;

/// How often a waiting call looks for Ctrl-C and reports progress.
const POLL: Duration = Duration::from_millis(50);

/// An instance of the package's exception class `name` (in `shapecube._errors`) built from `args`.
fn package_error<'py, A: pyo3::call::PyCallArgs<'py>>(
    py: Python<'py>,
    name: &str,
    args: A,
) -> PyErr {
    let made = py
        .import("shapecube._errors")
        .and_then(|m| m.getattr(name))
        .and_then(|class| class.call1(args));
    match made {
        Ok(instance) => PyErr::from_value(instance),
        Err(e) => e,
    }
}

/// The message `render-scene` prints for an error about `path` (without its `error: `).
fn cli_message(path: &Path, doing: &str, e: impl Into<anyhow::Error>) -> String {
    format!("{:#}", about_file(path, doing, e))
        .trim_end()
        .to_string()
}

/// A worker pool of `threads` threads, or `None` for rayon's global pool (one per core).
fn pool(threads: Option<usize>) -> PyResult<Option<rayon::ThreadPool>> {
    threads
        .map(|n| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(n.max(1))
                .build()
                .map_err(|e| PyOSError::new_err(format!("cannot start {n} worker threads: {e}")))
        })
        .transpose()
}

/// Runs `work` on a worker thread (in `pool`, if any) without the GIL, while this thread
/// reports `done` through `progress(done, total)` and watches for signals every [`POLL`]. A
/// signal (Ctrl-C) or an exception from `progress` sets `cancel` and is returned once `work`
/// has stopped.
fn run_detached<T: Send>(
    py: Python<'_>,
    pool: Option<&rayon::ThreadPool>,
    work: impl FnOnce() -> T + Send,
    done: &AtomicU64,
    total: u64,
    progress: Option<&Bound<'_, PyAny>>,
    cancel: &AtomicBool,
) -> PyResult<T> {
    let progress = progress.map(|p| p.clone().unbind());
    let mut interrupted: Option<PyErr> = None;
    let result = py.detach(|| {
        std::thread::scope(|scope| {
            let (tx, rx) = mpsc::channel();
            scope.spawn(move || {
                let result = match pool {
                    Some(p) => p.install(work),
                    None => work(),
                };
                let _ = tx.send(result);
            });
            let mut reported = u64::MAX;
            loop {
                let finished = rx.recv_timeout(POLL);
                if interrupted.is_none() {
                    let now = done.load(Ordering::Relaxed);
                    let check = Python::attach(|py| -> PyResult<()> {
                        py.check_signals()?;
                        if let Some(cb) = &progress
                            && now != reported
                        {
                            cb.call1(py, (now, total))?;
                        }
                        Ok(())
                    });
                    reported = now;
                    if let Err(e) = check {
                        cancel.store(true, Ordering::Relaxed);
                        interrupted = Some(e);
                    }
                }
                match finished {
                    Ok(result) => return Ok(result),
                    Err(mpsc::RecvTimeoutError::Timeout) => continue,
                    Err(mpsc::RecvTimeoutError::Disconnected) => {
                        return Err(PyOSError::new_err("the worker thread stopped unexpectedly"));
                    }
                }
            }
        })
    })?;
    match interrupted {
        Some(e) => Err(e),
        None => Ok(result),
    }
}

/// Reads the scene `source` of kind `path`, `toml` (scene text) or `json` (the keys of a scene
/// as JSON, from a dict), named `label` in errors.
fn load_scene(kind: &str, source: &str, label: &str) -> Result<(SceneSpec, PathBuf), String> {
    let path = PathBuf::from(if kind == "path" { source } else { label });
    let spec = match kind {
        "path" => SceneSpec::load(&path),
        "toml" => SceneSpec::parse(source, &path),
        "json" => {
            let value: toml::Value = serde_json::from_str(source)
                .map_err(|e| format!("{label}: not a table of scene keys: {e}"))?;
            let text = toml::to_string(&value)
                .map_err(|e| format!("{label}: not a table of scene keys: {e}"))?;
            SceneSpec::parse(&text, &path)
        }
        other => return Err(format!("unknown scene kind {other:?}")),
    };
    // `render-scene` prints a scene's own errors as they are: each names the file.
    spec.map(|s| (s, path.clone())).map_err(|e| e.to_string())
}

/// Where a render's pixels came from: rendered now, or read from a render's files.
enum Source {
    Rendered(Box<Rendered>),
    Files([PathBuf; 3]),
}

/// A rendered image: radiance, digital numbers, optional layers and the sidecar (the
/// `shapecube.Render` of the Python side wraps it). Immutable, so that the numpy arrays it
/// hands out (views of its buffers) stay valid and never change.
#[pyclass(frozen, module = "shapecube._native")]
struct NativeRender {
    name: String,
    width: usize,
    height: usize,
    radiance: Vec<f32>,
    dn8: Option<Vec<u8>>,
    dn16: Option<Vec<u16>>,
    depth: Option<Vec<f32>>,
    normals: Option<Vec<[f32; 3]>>,
    mask: Option<Vec<f32>>,
    sidecar_json: String,
    warnings: Vec<String>,
    source: Source,
}

/// A numpy view of `data`, one of `owner`'s row-major (height, width) layers, kept alive by
/// `owner`, read-only.
fn view2<'py, T: numpy::Element>(
    owner: &Bound<'py, NativeRender>,
    data: &[T],
) -> PyResult<Bound<'py, PyArray2<T>>> {
    let this = owner.get();
    let view = ArrayView2::from_shape((this.height, this.width), data)
        .map_err(|e| PyValueError::new_err(format!("image buffer: {e}")))?;
    // SAFETY: `data` is a buffer of the frozen `owner`, which is never mutated or moved out
    // of while the array holds a reference to `owner`.
    let array = unsafe { PyArray2::borrow_from_array(&view, owner.clone().into_any()) };
    array.getattr("flags")?.setattr("writeable", false)?;
    Ok(array)
}

#[pymethods]
impl NativeRender {
    /// The image name (the stem of its files).
    #[getter]
    fn name(&self) -> &str {
        &self.name
    }

    /// Radiance, W/(m²·sr), `float32`, shape (height, width): a view of the render's buffer.
    #[getter]
    fn radiance<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        view2(slf, &slf.get().radiance)
    }

    /// Digital numbers: `uint8` for sensors of up to 8 bits, else `uint16`.
    #[getter]
    fn dn<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let this = slf.get();
        match (&this.dn8, &this.dn16) {
            (Some(d), _) => Ok(view2(slf, d)?.into_any()),
            (None, Some(d)) => Ok(view2(slf, d)?.into_any()),
            (None, None) => Err(PyValueError::new_err("the render has no sensor image")),
        }
    }

    /// Distance to the first hit through each pixel centre (inf on background), if asked for.
    #[getter]
    fn depth<'py>(slf: &Bound<'py, Self>) -> PyResult<Option<Bound<'py, PyArray2<f32>>>> {
        slf.get().depth.as_ref().map(|d| view2(slf, d)).transpose()
    }

    /// Fraction of each pixel's samples that hit the body, if asked for.
    #[getter]
    fn mask<'py>(slf: &Bound<'py, Self>) -> PyResult<Option<Bound<'py, PyArray2<f32>>>> {
        slf.get().mask.as_ref().map(|d| view2(slf, d)).transpose()
    }

    /// World shading normal at each pixel centre's hit, shape (height, width, 3), if asked for.
    #[getter]
    fn normals<'py>(slf: &Bound<'py, Self>) -> PyResult<Option<Bound<'py, PyArray3<f32>>>> {
        let this = slf.get();
        let Some(normals) = &this.normals else {
            return Ok(None);
        };
        let view = ArrayView3::from_shape((this.height, this.width, 3), normals.as_flattened())
            .map_err(|e| PyValueError::new_err(format!("normal buffer: {e}")))?;
        // SAFETY: as in `view2`: the buffer belongs to the frozen render.
        let array = unsafe { PyArray3::borrow_from_array(&view, slf.clone().into_any()) };
        array.getattr("flags")?.setattr("writeable", false)?;
        Ok(Some(array))
    }

    /// The sidecar, as the JSON text of `NAME.json`.
    #[getter]
    fn sidecar_json(&self) -> &str {
        &self.sidecar_json
    }

    /// The render's warnings (open mesh, blank image, saturation).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.warnings.clone()
    }

    /// Writes `NAME.exr`, the sensor image and `NAME.json` into `dir` (created if missing),
    /// each atomically, as `render-scene --out dir` does; returns their paths.
    fn save(&self, dir: PathBuf) -> PyResult<Vec<PathBuf>> {
        match &self.source {
            Source::Rendered(r) => r
                .write(&dir)
                .map_err(|e| PyOSError::new_err(cli_message(&dir, "writing to", e))),
            Source::Files(files) => files
                .iter()
                .map(|from| {
                    let to = dir.join(from.file_name().unwrap_or_default());
                    let bytes = std::fs::read(from)
                        .map_err(|e| PyOSError::new_err(format!("{}: {e}", from.display())))?;
                    renderer::output::write_atomically(&to, |w| {
                        std::io::Write::write_all(w, &bytes)
                    })
                    .map_err(|e| PyOSError::new_err(e.to_string()))?;
                    Ok(to)
                })
                .collect(),
        }
    }
}

impl NativeRender {
    fn from_rendered(r: Rendered) -> PyResult<Self> {
        let sidecar_json = serde_json::to_string(&r.sidecar)
            .map_err(|e| PyValueError::new_err(format!("sidecar: {e}")))?;
        let (dn8, dn16) = split_dn(&r.sensor.dn, r.sensor.bits);
        Ok(Self {
            name: r.name.clone(),
            width: r.radiance.width as usize,
            height: r.radiance.height as usize,
            radiance: r.radiance.radiance.clone(),
            dn8,
            dn16,
            depth: r.radiance.depth.clone(),
            normals: r.radiance.normals.clone(),
            mask: r.radiance.mask.clone(),
            sidecar_json,
            warnings: r.warnings.clone(),
            source: Source::Rendered(Box::new(r)),
        })
    }
}

/// Digital numbers as `u8` for sensors of up to 8 bits, else as `u16`.
fn split_dn(dn: &[u16], bits: u32) -> (Option<Vec<u8>>, Option<Vec<u16>>) {
    if bits <= 8 {
        (Some(dn.iter().map(|&d| d as u8).collect()), None)
    } else {
        (None, Some(dn.to_vec()))
    }
}

/// Renders a scene (see [`load_scene`] for `kind`) in memory, without the GIL; Ctrl-C stops it.
#[pyfunction]
#[pyo3(signature = (kind, source, label, threads=None, spp=None, progress=None))]
fn render(
    py: Python<'_>,
    kind: &str,
    source: &str,
    label: &str,
    threads: Option<usize>,
    spp: Option<u32>,
    progress: Option<Bound<'_, PyAny>>,
) -> PyResult<NativeRender> {
    let (spec, path) =
        load_scene(kind, source, label).map_err(|m| package_error(py, "SceneError", (m,)))?;
    if let Some(n) = spp
        && !(1..=1_048_576).contains(&n)
    {
        return Err(package_error(
            py,
            "SceneError",
            (format!("spp must be in 1..=1048576, got {n}"),),
        ));
    }
    let world = py
        .detach(|| World::new(spec))
        .map_err(|e| package_error(py, "SceneError", (cli_message(&path, "preparing", e),)))?;
    let pool = pool(threads)?;
    let options = RenderOptions {
        out_dir: PathBuf::new(),
        spp,
        model_metadata: None,
    };
    let passes = renderer::integrator::pass_count(&world, spp.unwrap_or(world.spec.render.spp));
    let total = world.camera.width as u64 * world.camera.height as u64 * passes;
    let done = AtomicU64::new(0);
    let cancel = AtomicBool::new(false);
    let rendered = run_detached(
        py,
        pool.as_ref(),
        || {
            render_in_memory(
                &world,
                &options,
                &|n| {
                    done.fetch_add(n, Ordering::Relaxed);
                },
                &cancel,
            )
        },
        &done,
        total,
        progress.as_ref(),
        &cancel,
    )?;
    match rendered {
        Ok(r) => NativeRender::from_rendered(r),
        Err(RenderError::Cancelled) => Err(PyKeyboardInterrupt::new_err("render cancelled")),
        Err(e) => Err(PyOSError::new_err(cli_message(&path, "rendering", e))),
    }
}

/// Reads the render `dir/NAME.{exr,png|jpg,json}` (a study's `renders/` image).
#[pyfunction]
fn load_render(dir: PathBuf, name: &str) -> PyResult<NativeRender> {
    let exr = dir.join(format!("{name}.exr"));
    let json = dir.join(format!("{name}.json"));
    let raster = ["png", "jpg"]
        .iter()
        .map(|e| dir.join(format!("{name}.{e}")))
        .find(|p| p.is_file())
        .ok_or_else(|| PyOSError::new_err(format!("{}: no {name}.png or .jpg", dir.display())))?;
    let radiance =
        renderer::format::image::read_exr(&exr).map_err(|e| PyOSError::new_err(e.to_string()))?;
    let sidecar_json = std::fs::read_to_string(&json)
        .map_err(|e| PyOSError::new_err(format!("{}: {e}", json.display())))?;
    Sidecar::from_json(&sidecar_json, &json).map_err(|e| PyOSError::new_err(e.to_string()))?;
    let decoded = image::ImageReader::open(&raster)
        .map_err(|e| PyOSError::new_err(format!("{}: {e}", raster.display())))?
        .decode()
        .map_err(|e| {
            PyOSError::new_err(format!("{}: cannot decode image: {e}", raster.display()))
        })?;
    let (dn8, dn16) = match decoded {
        image::DynamicImage::ImageLuma8(b) => (Some(b.into_raw()), None),
        image::DynamicImage::ImageLuma16(b) => (None, Some(b.into_raw())),
        other => {
            return Err(PyOSError::new_err(format!(
                "{}: unsupported image: colour type {:?}",
                raster.display(),
                other.color()
            )));
        }
    };
    let dn_len = dn8
        .as_ref()
        .map_or_else(|| dn16.as_ref().map_or(0, Vec::len), Vec::len);
    if dn_len != radiance.data.len() {
        return Err(PyOSError::new_err(format!(
            "{}: {dn_len} pixels, but {} has {}",
            raster.display(),
            exr.display(),
            radiance.data.len()
        )));
    }
    Ok(NativeRender {
        name: name.to_string(),
        width: radiance.width,
        height: radiance.height,
        radiance: radiance.data,
        dn8,
        dn16,
        depth: None,
        normals: None,
        mask: None,
        sidecar_json,
        warnings: Vec::new(),
        source: Source::Files([exr, raster, json]),
    })
}

/// The methods: (name, "paper" or "variant", description), in the registry's order.
#[pyfunction(name = "methods")]
fn method_list() -> Vec<(&'static str, &'static str, &'static str)> {
    REGISTRY
        .iter()
        .map(|e| (e.name, e.form(), e.description))
        .collect()
}

/// Runs method `method` on a float32 image, with the sidecar's context (JSON text, named
/// `sidecar_label` in errors) and `analyze`'s overrides; `shape_model` is the mesh file CbC
/// correlates with (at the sidecar's geometry, which it then needs). Returns `analyze --json`'s
/// record as JSON text; a refusal raises `shapecube.Refusal`.
#[pyfunction]
#[pyo3(signature = (image, method, sidecar_json=None, sidecar_label="<sidecar>", background=None, phase_deg=None, azimuth_deg=None, f_px=None, body_radius=None, name="<array>", shape_model=None))]
#[allow(clippy::too_many_arguments)]
fn estimate(
    py: Python<'_>,
    image: PyReadonlyArray2<'_, f32>,
    method: &str,
    sidecar_json: Option<&str>,
    sidecar_label: &str,
    background: Option<f32>,
    phase_deg: Option<f64>,
    azimuth_deg: Option<f64>,
    f_px: Option<f64>,
    body_radius: Option<f64>,
    name: &str,
    shape_model: Option<std::path::PathBuf>,
) -> PyResult<String> {
    let options = Options { background };
    let method = by_name(method, &options).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let sidecar = match sidecar_json {
        Some(text) => Sidecar::from_json(text, Path::new(sidecar_label))
            .map_err(|e| PyValueError::new_err(e.to_string()))?,
        None => Sidecar::default(),
    };
    let mut ctx = Context::from_sidecar(&sidecar);
    match (phase_deg, azimuth_deg) {
        (Some(phase), Some(azimuth)) => ctx.lighting = Some(Lighting::new(phase, azimuth)),
        (None, None) => {}
        _ => {
            return Err(PyValueError::new_err(
                "phase_deg and azimuth_deg go together: give both or neither",
            ));
        }
    }
    ctx.f_px = f_px.or(ctx.f_px);
    ctx.body_radius = body_radius.or(ctx.body_radius);
    if analysis::methods::uses_shape_model(method.name()) {
        if sidecar_json.is_some() {
            ctx.scene = Context::with_geometry_from_sidecar(&sidecar, Path::new(sidecar_label))
                .map_err(|e| PyValueError::new_err(e.to_string()))?
                .scene;
        }
        if let Some(path) = &shape_model {
            let model = analysis::methods::cbc::ShapeModel::load(path)
                .map_err(|e| PyValueError::new_err(e.to_string()))?;
            ctx.shape = Some(std::sync::Arc::new(
                analysis::methods::cbc::ShapePrior::new(std::sync::Arc::new(model)),
            ));
        }
    }
    let shape = image.shape();
    let (height, width) = (shape[0], shape[1]);
    let data: Vec<f32> = image.as_array().iter().copied().collect();
    let image =
        Image::new(width, height, data).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let (outcome, seconds) = py.detach(|| {
        let start = std::time::Instant::now();
        let outcome = method.estimate(&image, &ctx);
        (outcome, start.elapsed().as_secs_f64())
    });
    let record = MethodResult::new(name, method.name(), &outcome, &ctx, sidecar.com_px, seconds);
    if let Err(refusal) = outcome {
        return Err(package_error(
            py,
            "Refusal",
            (refusal.code(), refusal.to_string(), method.name()),
        ));
    }
    serde_json::to_string(&record).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// A study's progress as the Python side sees it: `(stage, images_done, images_total)`.
struct StudyProgress {
    stage: std::sync::Mutex<String>,
    done: AtomicU64,
    total: AtomicU64,
}

impl StudyProgress {
    fn new() -> Self {
        Self {
            stage: std::sync::Mutex::new(String::new()),
            done: AtomicU64::new(0),
            total: AtomicU64::new(0),
        }
    }

    fn report(&self, p: RunProgress) {
        match p {
            RunProgress::Stage(s) => {
                *self.stage.lock().expect("not poisoned") = s.to_string();
                self.done.store(0, Ordering::Relaxed);
            }
            RunProgress::Images { total, .. } => {
                self.total.store(total as u64, Ordering::Relaxed);
            }
            RunProgress::Image { .. } => {
                self.done.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
}

/// Runs `work` (a study run or merge) without the GIL, calling `progress(stage, done, total)`
/// as it goes. Studies keep every finished image, so a run stopped by Ctrl-C (raised once the
/// run returns) resumes where it stopped.
fn run_study_detached(
    py: Python<'_>,
    pool: Option<&rayon::ThreadPool>,
    progress: Option<Bound<'_, PyAny>>,
    work: impl FnOnce(&(dyn Fn(RunProgress) + Sync)) -> analysis::Result<analysis::study::StudyOutcome>
    + Send,
    about: &Path,
    doing: &str,
) -> PyResult<String> {
    let state = StudyProgress::new();
    let progress = progress.map(Bound::unbind);
    let mut reported = (String::new(), u64::MAX, u64::MAX);
    let outcome = py.detach(|| {
        std::thread::scope(|scope| {
            let (tx, rx) = mpsc::channel();
            let state = &state;
            scope.spawn(move || {
                let run = || work(&|p| state.report(p));
                let result = match pool {
                    Some(p) => p.install(run),
                    None => run(),
                };
                let _ = tx.send(result);
            });
            loop {
                let finished = rx.recv_timeout(POLL);
                if let Some(cb) = &progress {
                    let now = (
                        state.stage.lock().expect("not poisoned").clone(),
                        state.done.load(Ordering::Relaxed),
                        state.total.load(Ordering::Relaxed),
                    );
                    if now != reported {
                        // A failing progress callable must not abandon a run that cannot be
                        // stopped: its error is printed by Python and the run goes on.
                        Python::attach(|py| {
                            if let Err(e) = cb.call1(py, now.clone()) {
                                e.print(py);
                            }
                        });
                        reported = now;
                    }
                }
                match finished {
                    Ok(result) => return Some(result),
                    Err(mpsc::RecvTimeoutError::Timeout) => continue,
                    Err(mpsc::RecvTimeoutError::Disconnected) => return None,
                }
            }
        })
    });
    py.check_signals()?;
    let outcome =
        outcome.ok_or_else(|| PyOSError::new_err("the study thread stopped unexpectedly"))?;
    let outcome =
        outcome.map_err(|e| package_error(py, "StudyError", (cli_message(about, doing, e),)))?;
    if !outcome.failures.is_empty() {
        let lines: Vec<String> = outcome
            .failures
            .iter()
            .map(|(name, e)| format!("failed: {name}: {e}"))
            .collect();
        return Err(package_error(
            py,
            "StudyError",
            (format!(
                "{} image(s) failed:\n{}",
                outcome.failures.len(),
                lines.join("\n")
            ),),
        ));
    }
    serde_json::to_string(&outcome).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// `study run SPEC --out OUT [--quick] [--only …] [--views …] [--shard K/N] [--threads N]`;
/// returns the run's outcome as JSON text.
#[pyfunction]
#[pyo3(signature = (spec, out, quick=false, only=None, views=None, shard=None, threads=None, progress=None))]
#[allow(clippy::too_many_arguments)]
fn study_run(
    py: Python<'_>,
    spec: PathBuf,
    out: PathBuf,
    quick: bool,
    only: Option<&str>,
    views: Option<&str>,
    shard: Option<&str>,
    threads: Option<usize>,
    progress: Option<Bound<'_, PyAny>>,
) -> PyResult<String> {
    let bad = |m: String| package_error(py, "StudyError", (m,));
    let study = StudySpec::load(&spec).map_err(|e| bad(cli_message(&spec, "reading", e)))?;
    if study.sweep.is_some() {
        return Err(bad(format!(
            "{} has a [sweep] part: run it with `study sweep` (or remove [sweep] to run its base study)",
            spec.display()
        )));
    }
    let shard = shard
        .map(Shard::parse)
        .transpose()
        .map_err(|e| bad(format!("shard: {e}")))?;
    let only = only
        .map(parse_coords)
        .transpose()
        .map_err(|e| bad(format!("only: {e}")))?;
    let views = views
        .map(|t| {
            t.split(',')
                .map(|v| View::parse(v).ok_or_else(|| format!("views: {v:?} is not x, y or z")))
                .collect::<Result<Vec<View>, String>>()
        })
        .transpose()
        .map_err(bad)?;
    let options = RunOptions {
        out_dir: out,
        quick,
        only,
        views,
        shard,
    };
    let pool = pool(threads)?;
    run_study_detached(
        py,
        pool.as_ref(),
        progress,
        |p| run_study(&study, &spec, &options, p),
        &spec,
        "running the study",
    )
}

/// `study report DIR… --out OUT`: merges the shards of a run; returns its outcome as JSON text.
#[pyfunction]
#[pyo3(signature = (dirs, out, threads=None, progress=None))]
fn study_report(
    py: Python<'_>,
    dirs: Vec<PathBuf>,
    out: PathBuf,
    threads: Option<usize>,
    progress: Option<Bound<'_, PyAny>>,
) -> PyResult<String> {
    if dirs.is_empty() {
        return Err(package_error(
            py,
            "StudyError",
            ("no shard directories given".to_string(),),
        ));
    }
    let pool = pool(threads)?;
    let about = dirs[0].clone();
    run_study_detached(
        py,
        pool.as_ref(),
        progress,
        |p| merge(&dirs, &out, p),
        &about,
        "merging the shards of",
    )
}

/// The study spec at `path` as `study` reads it (defaults filled in), as JSON text.
#[pyfunction]
fn study_spec(py: Python<'_>, path: PathBuf) -> PyResult<String> {
    let spec = StudySpec::load(&path)
        .map_err(|e| package_error(py, "StudyError", (cli_message(&path, "reading", e),)))?;
    serde_json::to_string(&spec).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// The compiled part of the `shapecube` package.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<NativeRender>()?;
    m.add_function(wrap_pyfunction!(render, m)?)?;
    m.add_function(wrap_pyfunction!(load_render, m)?)?;
    m.add_function(wrap_pyfunction!(method_list, m)?)?;
    m.add_function(wrap_pyfunction!(estimate, m)?)?;
    m.add_function(wrap_pyfunction!(study_run, m)?)?;
    m.add_function(wrap_pyfunction!(study_report, m)?)?;
    m.add_function(wrap_pyfunction!(study_spec, m)?)?;
    Ok(())
}
