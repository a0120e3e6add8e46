//! CbC, centre-finding by correlation with the shape model: the body's 3-D model is rendered as
//! a template at the a-priori geometry, the template is correlated with the image, and the
//! centre of mass is the template's projected centre of mass moved by the correlation offset
//! (the cross-correlation estimator flown once a shape model exists). Unlike the shape-blind
//! methods it needs more than the image: the geometry it was taken at ([`SceneGeometry`], from
//! its sidecar: camera, Sun, the body's attitude, the a-priori position) and an *assumed* shape
//! model ([`ShapePrior`]), which may differ from the body imaged.
//!
//! **Template.** The assumed model, its centre of mass `c` (volume centroid) placed at the
//! a-priori position `p₀ = C + s·(X − C)` (`C` the camera, `X` the recorded centre of mass, `s`
//! the a-priori range error [`ShapePrior::range_scale`]), turned by the recorded attitude `A`
//! and the attitude error `E` (a rotation by [`ShapePrior::attitude_error_deg`] about an axis
//! drawn from [`ShapePrior::attitude_seed`]): vertex `x` goes to `p₀ + E·A·(x − c)`. It is
//! rendered with the image's camera and Sun and the scene's BRDF (or the prior's), by the
//! renderer, **direct sunlight only** (one vertex per path, shadows traced) at
//! [`TEMPLATE_SPP`] samples per pixel, the radiance image used as it is: no sensor, no noise,
//! no exposure. NCC (below) is invariant to gain and offset, so the exposure of the image
//! does not matter; interreflection, sensor noise, blur and clipping are what the template
//! leaves out. The template is cropped to the box of its lit pixels grown by [`MARGIN_PX`] and
//! its centre of mass projected, `(c_u, c_v)` in crop coordinates; a template whose body
//! touches its frame, or that shows nothing, is refused ([`Refusal::TemplateOffImage`]).
//! Templates are cached per (model, geometry, prior, range) in the method, so that many
//! estimates with the same geometry render once.
//!
//! **Correlation.** Zero-mean normalised cross-correlation ([`crate::ncc`], by FFT over every
//! placement of the template inside the image): `NCC(p) = Σ (I − Ī_p)(T − T̄) /
//! sqrt(Σ (I − Ī_p)² · Σ (T − T̄)²)`. The best placement `(x, y)` (top-left pixel of the
//! template on the image) is refined to sub-pixel by a least-squares quadric over its 3×3
//! neighbourhood ([`crate::ncc::refine_peak`]). No positive peak refuses
//! ([`Refusal::NoCorrelation`]).
//!
//! **Range search.** The template magnified by `k` (bilinear resampling about the crop's
//! origin, so its centre of mass goes to `k·c`) is scored by its refined NCC peak near the
//! first placement (integer placements climbed to a local maximum, then the quadric). `ln k`
//! runs over a grid of step 0.04 with `|ln k| ≤ ln 1.35` (ranges from 0.74 to 1.35 times the
//! a-priori one) on the image and template binned 2×2, and the best is refined at full
//! resolution by a golden-section search over the grid step either side of it.
//! A best scale on the grid's end is kept as it is. Where `k` differs from 1 by more than
//! [`RERENDER_ABOVE`], the template is rendered again at the range `d = d / k` and correlated
//! again, and the scale checked by a golden-section search over `|ln k| ≤ 0.02`, up to [`MAX_RENDERS`]
//! renders in all. The position always comes from a rendered template, never a resampled one
//! (resampling blurs it): a scale error matters, since a template magnified about the centre
//! of mass moves its light, which is off the centre of mass at non-zero phase (0.3 % of scale
//! cost 0.4 px, 0.15 % cost 0.2 px, on a 260 px Itokawa at 40° phase).
//!
//! **Answer.** `u = x + c_u`, `v = y + c_v` for the last template's placement `(x, y)`; the
//! range `d / k` of the last render and scale, and the radius the apparent radius of the
//! sphere of the assumed model's volume at that range, `f·R/sqrt(d² − R²)`,
//! `R = (3V/4π)^{1/3}`.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use glam::{DMat3, DVec3};
use renderer::brdf::BrdfSpec;
use renderer::camera::Lens;
use renderer::geometry::{MeshReport, TriMesh};
use renderer::integrator::{Layers, render};
use renderer::scene::{
    BodySpec, CameraSpec, LensSpec, LookAt, RenderSpec, SceneSpec, ShapeSpec, SunDirection, SunSpec,
};
use renderer::world::World;
use serde::Serialize;

use super::{Context, Estimate, Method};
use crate::error::{AnalysisError, Refusal, Result};
use crate::image_io::Image;
use crate::ncc::{DirectImage, PreparedImage, PreparedTemplate, ZeroMean, ncc_maps, refine_peak};
use crate::sidecar::Sidecar;

/// Samples per pixel of a template: direct sunlight needs samples only for the coverage of the
/// limb's and shadows' pixels.
pub const TEMPLATE_SPP: u32 = 16;

/// Background pixels kept around the template's lit pixels, so that the correlation sees the
/// limb's edge against the sky.
pub const MARGIN_PX: usize = 4;

/// The range search's coarse grid step in `ln k`.
const SCALE_STEP: f64 = 0.04;

/// Golden-section steps refining a scale at full resolution.
const GOLDEN_STEPS: usize = 12;

/// The half-width, in `ln k`, of the search that checks the scale of a template rendered at
/// the range found.
const RECHECK_HALF_WIDTH: f64 = 0.02;

/// At most this many renders of the template per estimate (the a-priori one and the ones at
/// the ranges found).
pub const MAX_RENDERS: usize = 4;

/// The largest magnification (and smallest, its inverse) the range search tries.
const SCALE_LIMIT: f64 = 1.35;

/// The magnification error `|k − 1|` above which the template is rendered again at the range
/// found, rather than kept.
pub const RERENDER_ABOVE: f64 = 0.0005;

/// At most this many templates are kept per method; the cache is emptied when it is full.
const CACHE_CAPACITY: usize = 64;

/// A shape model read from a file and checked: closed, with a positive volume.
#[derive(Debug, Clone, PartialEq)]
pub struct ShapeModel {
    /// The file it was read from (named in errors and reports).
    pub path: PathBuf,
    /// The mesh in the model's own frame.
    pub mesh: TriMesh,
    /// What loading it found.
    pub report: MeshReport,
    /// Enclosed volume.
    pub volume: f64,
    /// Volume centroid: the centre of mass for uniform density.
    pub centroid: DVec3,
}

impl ShapeModel {
    /// Reads a model in any mesh format the renderer reads (OBJ, PLY, ICQ, plate tables) and
    /// checks it ([`ShapeModel::from_mesh`]).
    pub fn load(path: &Path) -> Result<ShapeModel> {
        let (mesh, report) = TriMesh::load(path)?;
        Self::from_mesh(mesh, report, path)
    }

    /// Checks a loaded mesh: it must be closed and enclose a positive volume (a template of an
    /// open surface has no centre of mass). `path` names it in errors.
    pub fn from_mesh(mesh: TriMesh, report: MeshReport, path: &Path) -> Result<ShapeModel> {
        let invalid = |message: String| {
            AnalysisError::Invalid(format!("shape model {}: {message}", path.display()))
        };
        if !report.is_closed() {
            return Err(invalid(format!(
                "the mesh is not closed ({} boundary edge(s), {} non-manifold edge(s)): it \
                 encloses no volume, so it has no centre of mass",
                report.boundary_edges, report.non_manifold_edges
            )));
        }
        let mass = mesh.mass_properties();
        if !(mass.volume.is_finite() && mass.volume > 0.0) {
            return Err(invalid(format!(
                "the enclosed volume is {:e}: faces must wind counter-clockwise seen from outside",
                mass.volume
            )));
        }
        Ok(ShapeModel {
            path: path.to_owned(),
            mesh,
            report,
            volume: mass.volume,
            centroid: mass.centroid,
        })
    }

    /// Radius of the sphere of the model's volume, `(3V / 4π)^{1/3}`.
    pub fn volume_radius(&self) -> f64 {
        (3.0 * self.volume / (4.0 * std::f64::consts::PI)).cbrt()
    }

    /// A stand-in that keeps only part of what the model knows, centred on its centre of mass
    /// (what a navigator has before a shape model):
    ///
    /// * [`Substitute::Sphere`]: the sphere of the model's volume, radius `(3V/4π)^{1/3}`;
    /// * [`Substitute::Ellipsoid`]: the uniform ellipsoid of the model's mass (volume, unit
    ///   density) and principal moments of inertia `I₁, I₂, I₃`, its axes along the principal
    ///   axes: since `I₁ = M (b² + c²) / 5` and so on, the semi-axis along axis `k` is
    ///   `sqrt(5 (I_i + I_j − I_k) / (2M))`.
    ///
    /// Both are icospheres of 20 480 faces mapped onto the surface and scaled so that the
    /// polyhedron's volume is the solid's.
    pub fn substitute(&self, kind: Substitute) -> Result<ShapeModel> {
        let (radii, axes) = match kind {
            Substitute::Sphere => (DVec3::splat(self.volume_radius()), DMat3::IDENTITY),
            Substitute::Ellipsoid => {
                let inertia = self.mesh.mass_properties().inertia;
                let (moments, axes) = renderer::geometry::symmetric_eigen(inertia);
                let m = moments.to_array();
                let total = m.iter().sum::<f64>();
                let r = m.map(|i| {
                    (5.0 * (total - 2.0 * i) / (2.0 * self.volume))
                        .max(0.0)
                        .sqrt()
                });
                (DVec3::from_array(r), axes)
            }
        };
        let mut mesh = TriMesh::icosphere(1.0, DVec3::ZERO, 5);
        let unit = mesh.mass_properties().volume;
        let fix = (4.0 / 3.0 * std::f64::consts::PI / unit).cbrt();
        let c = self.centroid;
        mesh.map_vertices(|x| c + axes * (x * fix * radii));
        let report = mesh.edge_report();
        let label = match kind {
            Substitute::Sphere => "the sphere of the volume of",
            Substitute::Ellipsoid => "the ellipsoid of the inertia of",
        };
        let path = PathBuf::from(format!("{label} {}", self.path.display()));
        Self::from_mesh(mesh, report, &path)
    }
}

/// What [`ShapeModel::substitute`] keeps of a model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Substitute {
    /// The sphere of its volume.
    Sphere,
    /// The ellipsoid of its mass and principal moments of inertia.
    Ellipsoid,
}

/// What CbC assumes about the body: its shape model and the a-priori errors of the geometry.
#[derive(Debug, Clone, PartialEq)]
pub struct ShapePrior {
    /// The assumed shape model.
    pub model: Arc<ShapeModel>,
    /// The template's reflectance model; `None`: the scene's, from the sidecar.
    pub brdf: Option<BrdfSpec>,
    /// The a-priori range over the recorded one (1: exact).
    pub range_scale: f64,
    /// The a-priori attitude's error, degrees (0: exact).
    pub attitude_error_deg: f64,
    /// Seed of the attitude error's axis.
    pub attitude_seed: u64,
}

impl ShapePrior {
    /// The model with the exact geometry and the scene's reflectance.
    pub fn new(model: Arc<ShapeModel>) -> Self {
        Self {
            model,
            brdf: None,
            range_scale: 1.0,
            attitude_error_deg: 0.0,
            attitude_seed: 0,
        }
    }

    /// Checks the options: a positive finite range scale, a finite attitude error, a valid
    /// BRDF.
    pub fn check(&self) -> Result<()> {
        if !(self.range_scale.is_finite() && self.range_scale > 0.0) {
            return Err(AnalysisError::Invalid(format!(
                "the a-priori range scale must be positive and finite, not {}",
                self.range_scale
            )));
        }
        if !self.attitude_error_deg.is_finite() {
            return Err(AnalysisError::Invalid(format!(
                "the attitude error must be finite, not {}",
                self.attitude_error_deg
            )));
        }
        if let Some(brdf) = &self.brdf {
            brdf.validate().map_err(|(key, message)| {
                AnalysisError::Invalid(format!("the template's BRDF: `{key}` {message}"))
            })?;
        }
        Ok(())
    }

    /// The attitude error `E`: a rotation by `attitude_error_deg` about a unit axis drawn
    /// uniformly on the sphere from `attitude_seed`.
    pub fn attitude_error(&self) -> DMat3 {
        if self.attitude_error_deg == 0.0 {
            return DMat3::IDENTITY;
        }
        let unit = |k: u64| {
            (renderer::sampling::hash(self.attitude_seed, &[k]) >> 11) as f64 / (1u64 << 53) as f64
        };
        let z = 1.0 - 2.0 * unit(1);
        let phi = 2.0 * std::f64::consts::PI * unit(2);
        let s = (1.0 - z * z).max(0.0).sqrt();
        let axis = DVec3::new(s * phi.cos(), s * phi.sin(), z);
        DMat3::from_axis_angle(axis, self.attitude_error_deg.to_radians())
    }
}

/// The geometry an image was rendered at, as its sidecar records it: what CbC's template is
/// rendered with.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneGeometry {
    /// Width and height, pixels.
    pub resolution: [u32; 2],
    /// Horizontal field of view, degrees.
    pub fov_deg: f64,
    /// Camera position, world frame.
    pub camera_position: [f64; 3],
    /// The point the camera looks at.
    pub look_at: [f64; 3],
    /// The camera's up hint.
    pub up: [f64; 3],
    /// Unit vector toward the Sun, world frame.
    pub sun_direction: [f64; 3],
    /// The Sun's irradiance.
    pub sun_irradiance: f64,
    /// Angular radius of the solar disc, degrees.
    pub sun_angular_radius_deg: f64,
    /// The scene's reflectance model, when recorded.
    pub brdf: Option<BrdfSpec>,
    /// The body's attitude, rows (`world = attitude · model`).
    pub attitude: [[f64; 3]; 3],
    /// The a-priori centre of mass, world frame.
    pub com_world: [f64; 3],
    /// The camera's lens (intrinsics and distortion) when it has one: the template is imaged
    /// through the same lens, so that it has the image's distortion. Left out of the template's
    /// key for a pinhole camera.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lens: Option<Lens>,
}

impl SceneGeometry {
    /// The geometry recorded in `sidecar` (read from `path`, named in errors): every field
    /// CbC needs must be there, the body's attitude included (an old sidecar without it is an
    /// error, not an identity assumed).
    pub fn from_sidecar(sidecar: &Sidecar, path: &Path) -> Result<SceneGeometry> {
        let missing = |what: &str| AnalysisError::Sidecar {
            path: path.to_owned(),
            message: format!("no {what}: CbC renders its template at the recorded geometry"),
        };
        let camera = sidecar.camera.as_ref().ok_or_else(|| missing("camera"))?;
        let sun = sidecar.sun.as_ref().ok_or_else(|| missing("sun"))?;
        let model = sidecar.model.as_ref().ok_or_else(|| missing("model"))?;
        Ok(SceneGeometry {
            resolution: sidecar.resolution.ok_or_else(|| missing("resolution"))?,
            fov_deg: sidecar.fov_deg.ok_or_else(|| missing("fov_deg"))?,
            camera_position: camera.position,
            look_at: camera.look_at,
            up: camera.up,
            sun_direction: sun.direction.ok_or_else(|| missing("sun.direction"))?,
            sun_irradiance: sun.irradiance.unwrap_or(1.0),
            sun_angular_radius_deg: sun.angular_radius_deg.unwrap_or(0.0),
            brdf: sidecar.brdf.clone(),
            attitude: model
                .attitude
                .ok_or_else(|| missing("model.attitude (the body's attitude)"))?,
            com_world: sidecar.com_world.ok_or_else(|| missing("com_world"))?,
            lens: sidecar.lens,
        })
    }

    fn camera(&self) -> DVec3 {
        DVec3::from_array(self.camera_position)
    }

    /// The recorded camera-to-centre-of-mass distance.
    pub fn range(&self) -> f64 {
        self.camera().distance(DVec3::from_array(self.com_world))
    }
}

/// A rendered template, cropped.
#[derive(Debug)]
struct Template {
    image: Image,
    /// The projected centre of mass, crop coordinates.
    com: [f64; 2],
    /// The camera-to-centre-of-mass distance it was rendered at.
    range: f64,
}

/// Centre-finding by correlation with the shape model.
#[derive(Debug, Default)]
pub struct Cbc {
    templates: Mutex<HashMap<String, Arc<Template>>>,
}

impl Cbc {
    /// A CbC with an empty template cache.
    pub fn new() -> Self {
        Self::default()
    }

    /// The template of `prior` at `geometry` and `range`, from the cache or rendered.
    fn template(
        &self,
        prior: &ShapePrior,
        geometry: &SceneGeometry,
        range: f64,
    ) -> Result<Arc<Template>, Refusal> {
        let key = template_key(prior, geometry, range);
        if let Some(t) = self.templates.lock().expect("cache lock").get(&key) {
            return Ok(t.clone());
        }
        let template = Arc::new(render_template(prior, geometry, range)?);
        let mut cache = self.templates.lock().expect("cache lock");
        if cache.len() >= CACHE_CAPACITY {
            cache.clear();
        }
        cache.insert(key, template.clone());
        Ok(template)
    }
}

impl Method for Cbc {
    fn name(&self) -> &'static str {
        "cbc"
    }

    fn estimate(&self, image: &Image, ctx: &Context) -> Result<Estimate, Refusal> {
        // The image's own checks first, as for every method (blank, saturated, border).
        super::shared::facts(image).detection()?;
        let prior = ctx.shape.as_deref().ok_or(Refusal::NoShapeModel)?;
        let geometry = ctx.scene.as_deref().ok_or(Refusal::NoGeometry)?;
        if [image.width, image.height] != geometry.resolution.map(|n| n as usize) {
            return Err(Refusal::NoGeometry);
        }
        let a_priori = geometry.range() * prior.range_scale;
        let first = self.template(prior, geometry, a_priori)?;
        let prepared = PreparedImage::new(image);
        if first.image.width > image.width || first.image.height > image.height {
            return Err(Refusal::TemplateOffImage);
        }
        let direct = DirectImage::new(image.clone());
        let coarse = DirectImage::new(binned(image));
        let (x, y, _) = fft_peak(&prepared, &first.image)?;
        let k = best_scale(&direct, &coarse, &first, [x, y]);
        let (mut template, mut x, mut y, mut k) = (first, x, y, k);
        for _ in 1..MAX_RENDERS {
            if (k - 1.0).abs() <= RERENDER_ABOVE {
                break;
            }
            template = self.template(prior, geometry, template.range / k)?;
            if template.image.width > image.width || template.image.height > image.height {
                return Err(Refusal::TemplateOffImage);
            }
            (x, y, _) = fft_peak(&prepared, &template.image)?;
            let centre = [x + template.com[0], y + template.com[1]];
            let ln_k = refine_scale(&direct, &template, centre, 0.0, RECHECK_HALF_WIDTH);
            k = ln_k.exp();
        }
        let range = template.range / k;
        let u = x + template.com[0];
        let v = y + template.com[1];
        if !(u.is_finite() && v.is_finite() && range.is_finite()) {
            return Err(Refusal::FitFailed);
        }
        let r = prior.model.volume_radius();
        let f_px = focal_px(geometry);
        let radius_px = (range > r).then(|| f_px * r / (range * range - r * r).sqrt());
        Ok(Estimate {
            u,
            v,
            radius_px,
            background: None,
            range: Some(range),
        })
    }
}

/// `(w / 2) / tan(fov / 2)`, as the renderer's camera.
fn focal_px(g: &SceneGeometry) -> f64 {
    0.5 * g.resolution[0] as f64 / (0.5 * g.fov_deg.to_radians()).tan()
}

/// The cache key of a template: everything its pixels depend on.
fn template_key(prior: &ShapePrior, geometry: &SceneGeometry, range: f64) -> String {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    for v in &prior.model.mesh.vertices {
        v.to_array().map(f64::to_bits).hash(&mut h);
    }
    prior.model.mesh.faces.hash(&mut h);
    format!(
        "{}|{:x}|{}|{}|{}|{}|{}",
        prior.model.path.display(),
        h.finish(),
        serde_json::to_string(&prior.brdf).unwrap_or_default(),
        prior.attitude_error_deg.to_bits(),
        prior.attitude_seed,
        serde_json::to_string(geometry).unwrap_or_default(),
        range.to_bits()
    )
}

/// Renders the template of `prior` at `geometry`, its centre of mass `range` from the camera
/// along the line of sight to the recorded one (module doc), and crops it.
fn render_template(
    prior: &ShapePrior,
    geometry: &SceneGeometry,
    range: f64,
) -> Result<Template, Refusal> {
    let model = &prior.model;
    let camera = geometry.camera();
    let toward = (DVec3::from_array(geometry.com_world) - camera).normalize();
    let centre = camera + toward * range;
    let attitude = DMat3::from_cols_array_2d(&geometry.attitude).transpose();
    let turn = prior.attitude_error() * attitude;
    let mut mesh = model.mesh.clone();
    let c = model.centroid;
    mesh.map_vertices(|x| centre + turn * (x - c));
    if mesh.max_distance_from(centre) >= range {
        // The camera is inside the model at this range.
        return Err(Refusal::TemplateOffImage);
    }
    let spec = SceneSpec {
        name: "cbc-template".into(),
        seed: 0,
        camera: CameraSpec {
            resolution: geometry.resolution,
            fov_deg: geometry.fov_deg,
            position: camera,
            look_at: LookAt::Point(DVec3::from_array(geometry.look_at)),
            up: DVec3::from_array(geometry.up),
            distortion: geometry.lens.map(|lens| LensSpec {
                model: lens.distortion,
                fx: Some(lens.fx),
                fy: Some(lens.fy),
                skew: lens.skew,
                principal_point: Some(lens.principal_point),
            }),
        },
        sun: SunSpec {
            direction: SunDirection::World(DVec3::from_array(geometry.sun_direction)),
            irradiance: geometry.sun_irradiance,
            angular_radius_deg: geometry.sun_angular_radius_deg,
        },
        body: BodySpec {
            shape: ShapeSpec::Mesh(model.path.clone()),
            brdf: prior
                .brdf
                .clone()
                .or_else(|| geometry.brdf.clone())
                .ok_or(Refusal::NoGeometry)?,
            smooth_normals: false,
        },
        render: RenderSpec {
            spp: TEMPLATE_SPP,
            max_bounces: 1,
            ..RenderSpec::default()
        },
        ..SceneSpec::default()
    };
    // The scene is built from checked parts (a recorded geometry, a checked prior); one the
    // renderer still rejects is one it cannot render a template of.
    let world = World::with_mesh(spec, Some((mesh, model.report.clone())))
        .map_err(|_| Refusal::TemplateOffImage)?;
    let com_px = world
        .camera
        .project(world.body.center_of_mass)
        .ok_or(Refusal::TemplateOffImage)?;
    let radiance = render(&world, TEMPLATE_SPP, Layers::default(), &|_| {});
    let (w, h) = (radiance.width as usize, radiance.height as usize);
    let frame = Image {
        width: w,
        height: h,
        data: radiance.radiance,
    };
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    for j in 0..h {
        for (i, &p) in frame.row(j).iter().enumerate() {
            if p > 0.0 {
                (x0, y0, x1, y1) = (x0.min(i), y0.min(j), x1.max(i), y1.max(j));
            }
        }
    }
    if x0 == usize::MAX || x0 == 0 || y0 == 0 || x1 + 1 == w || y1 + 1 == h {
        return Err(Refusal::TemplateOffImage);
    }
    let (x0, y0) = (x0.saturating_sub(MARGIN_PX), y0.saturating_sub(MARGIN_PX));
    let (x1, y1) = ((x1 + MARGIN_PX).min(w - 1), (y1 + MARGIN_PX).min(h - 1));
    let image = Image::from_fn(x1 - x0 + 1, y1 - y0 + 1, |i, j| frame.get(x0 + i, y0 + j));
    Ok(Template {
        image,
        com: [com_px[0] - x0 as f64, com_px[1] - y0 as f64],
        range,
    })
}

/// The sub-pixel peak `(x, y, NCC)` of the template over every placement inside the image.
fn fft_peak(image: &PreparedImage, template: &Image) -> Result<(f64, f64, f64), Refusal> {
    let prepared = PreparedTemplate::new(template, image.fft_size());
    let map = ncc_maps(image, &[&prepared]).swap_remove(0);
    let (x, y, best) = map.argmax();
    if best.is_nan() || best <= 0.0 {
        return Err(Refusal::NoCorrelation);
    }
    let (dx, dy, value) = refine_peak(&map.neighbourhood(x, y));
    Ok((x as f64 + dx, y as f64 + dy, value))
}

/// The template magnified by `k` about its crop's origin (bilinear).
fn magnified(t: &Image, k: f64) -> Image {
    let w = ((t.width as f64 * k).round() as usize).max(1);
    let h = ((t.height as f64 * k).round() as usize).max(1);
    Image::from_fn(w, h, |i, j| {
        let (x, y) = ((i as f64 + 0.5) / k - 0.5, (j as f64 + 0.5) / k - 0.5);
        let (xf, yf) = (x.floor(), y.floor());
        let (fx, fy) = (x - xf, y - yf);
        let at = |a: f64, b: f64| {
            if a < 0.0 || b < 0.0 || a >= t.width as f64 || b >= t.height as f64 {
                0.0
            } else {
                t.get(a as usize, b as usize) as f64
            }
        };
        let top = at(xf, yf) * (1.0 - fx) + at(xf + 1.0, yf) * fx;
        let bottom = at(xf, yf + 1.0) * (1.0 - fx) + at(xf + 1.0, yf + 1.0) * fx;
        (top * (1.0 - fy) + bottom * fy) as f32
    })
}

/// The refined NCC peak of `template` near the placement `guess`: integer placements climbed
/// to a local maximum, then the quadric of its 3×3 neighbourhood.
fn local_peak(image: &DirectImage, template: &ZeroMean, guess: [isize; 2]) -> f64 {
    let score = |x: isize, y: isize| image.ncc(template, x, y);
    let [mut x, mut y] = guess;
    let mut best = score(x, y);
    for _ in 0..32 {
        let mut moved = false;
        for (dx, dy) in [
            (-1, 0),
            (1, 0),
            (0, -1),
            (0, 1),
            (-1, -1),
            (1, 1),
            (-1, 1),
            (1, -1),
        ] {
            let s = score(x + dx, y + dy);
            if s > best {
                (best, x, y, moved) = (s, x + dx, y + dy, true);
            }
        }
        if !moved {
            break;
        }
    }
    let mut around = [[0.0; 3]; 3];
    for (j, row) in around.iter_mut().enumerate() {
        for (i, v) in row.iter_mut().enumerate() {
            *v = score(x + i as isize - 1, y + j as isize - 1);
        }
    }
    refine_peak(&around).2
}

/// The image `t` binned 2×2 (means; an odd last row or column dropped).
fn binned(t: &Image) -> Image {
    Image::from_fn((t.width / 2).max(1), (t.height / 2).max(1), |i, j| {
        let at = |a: usize, b: usize| t.get(a.min(t.width - 1), b.min(t.height - 1));
        0.25 * (at(2 * i, 2 * j)
            + at(2 * i + 1, 2 * j)
            + at(2 * i, 2 * j + 1)
            + at(2 * i + 1, 2 * j + 1))
    })
}

/// The refined NCC peak of the template magnified by `e^{ln_k}`, placed with its centre of mass
/// (`com`, crop coordinates) near `centre` of the image.
fn scale_score(
    image: &DirectImage,
    template: &Image,
    com: [f64; 2],
    centre: [f64; 2],
    ln_k: f64,
) -> f64 {
    let k = ln_k.exp();
    let t = ZeroMean::new(&magnified(template, k));
    let guess = [
        (centre[0] - k * com[0]).round() as isize,
        (centre[1] - k * com[1]).round() as isize,
    ];
    local_peak(image, &t, guess)
}

/// The scale search (module doc) about the template's first placement `at`: a coarse grid on
/// the 2×2-binned image and template, then a golden-section search at full resolution; returns `k`.
fn best_scale(
    image: &DirectImage,
    coarse_image: &DirectImage,
    template: &Template,
    at: [f64; 2],
) -> f64 {
    let centre = [at[0] + template.com[0], at[1] + template.com[1]];
    let coarse_template = binned(&template.image);
    let half = |p: [f64; 2]| [p[0] / 2.0, p[1] / 2.0];
    let steps = (SCALE_LIMIT.ln() / SCALE_STEP).round() as i32;
    let grid: Vec<(f64, f64)> = (-steps..=steps)
        .map(|n| {
            let ln_k = n as f64 * SCALE_STEP;
            let score = scale_score(
                coarse_image,
                &coarse_template,
                half(template.com),
                half(centre),
                ln_k,
            );
            (ln_k, score)
        })
        .collect();
    let best = (0..grid.len())
        .max_by(|&a, &b| grid[a].1.total_cmp(&grid[b].1))
        .expect("the grid is not empty");
    if best == 0 || best + 1 == grid.len() {
        return grid[best].0.exp();
    }
    refine_scale(image, template, centre, grid[best].0, SCALE_STEP).exp()
}

/// The `ln k` of the best full-resolution score within `ln_k ± h`, by golden-section search
/// ([`GOLDEN_STEPS`] steps: the bracket shrinks to `2h · 0.618^steps`).
fn refine_scale(
    image: &DirectImage,
    template: &Template,
    centre: [f64; 2],
    ln_k: f64,
    h: f64,
) -> f64 {
    let score = |x: f64| scale_score(image, &template.image, template.com, centre, x);
    let ratio = (5f64.sqrt() - 1.0) / 2.0;
    let (mut lo, mut hi) = (ln_k - h, ln_k + h);
    let (mut a, mut b) = (hi - ratio * (hi - lo), lo + ratio * (hi - lo));
    let (mut fa, mut fb) = (score(a), score(b));
    for _ in 0..GOLDEN_STEPS {
        if fa >= fb {
            (hi, b, fb) = (b, a, fa);
            a = hi - ratio * (hi - lo);
            fa = score(a);
        } else {
            (lo, a, fa) = (a, b, fb);
            b = lo + ratio * (hi - lo);
            fb = score(b);
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ellipsoid(radii: DVec3, turn: DMat3) -> ShapeModel {
        let mut mesh = TriMesh::icosphere(1.0, DVec3::ZERO, 5);
        let centre = DVec3::new(0.3, -0.2, 0.1);
        mesh.map_vertices(|x| centre + turn * (x * radii));
        let report = mesh.edge_report();
        ShapeModel::from_mesh(mesh, report, Path::new("e.obj")).unwrap()
    }

    #[test]
    fn substitutes_keep_the_volume_and_the_inertia() {
        let turn = DMat3::from_axis_angle(DVec3::new(1.0, 2.0, 3.0).normalize(), 0.7);
        let model = ellipsoid(DVec3::new(3.0, 2.0, 1.0), turn);
        let sphere = model.substitute(Substitute::Sphere).unwrap();
        assert!(
            (sphere.volume / model.volume - 1.0).abs() < 1e-9,
            "{}",
            sphere.volume
        );
        assert!(sphere.centroid.distance(model.centroid) < 1e-9);
        // The ellipsoid of an ellipsoid's inertia is that ellipsoid (to its facets).
        let same = model.substitute(Substitute::Ellipsoid).unwrap();
        let (a, b) = (
            model.mesh.mass_properties().inertia,
            same.mesh.mass_properties().inertia,
        );
        for (x, y) in a.to_cols_array().iter().zip(b.to_cols_array()) {
            assert!((x - y).abs() < 2e-3 * a.x_axis.x.abs(), "{a} vs {b}");
        }
        assert!((same.volume / model.volume - 1.0).abs() < 1e-3);
        assert!(same.path.display().to_string().contains("e.obj"));
    }

    #[test]
    fn the_attitude_error_is_a_rotation_of_the_given_angle() {
        let model = ellipsoid(DVec3::ONE, DMat3::IDENTITY);
        let prior = ShapePrior {
            attitude_error_deg: 15.0,
            attitude_seed: 3,
            ..ShapePrior::new(Arc::new(model))
        };
        let e = prior.attitude_error();
        let angle = ((e.x_axis.x + e.y_axis.y + e.z_axis.z - 1.0) / 2.0).acos();
        assert!((angle.to_degrees() - 15.0).abs() < 1e-9);
        assert!((e.determinant() - 1.0).abs() < 1e-12);
        let other = ShapePrior {
            attitude_seed: 4,
            ..prior.clone()
        };
        assert_ne!(other.attitude_error(), e);
        assert_eq!(
            ShapePrior {
                attitude_error_deg: 0.0,
                ..prior
            }
            .attitude_error(),
            DMat3::IDENTITY
        );
    }

    #[test]
    fn magnifying_by_one_is_the_identity() {
        let t = Image::from_fn(7, 5, |i, j| (i * 3 + j * 11) as f32);
        assert_eq!(magnified(&t, 1.0).data, t.data);
        let twice = magnified(&t, 2.0);
        assert_eq!((twice.width, twice.height), (14, 10));
        assert_eq!(binned(&twice).width, 7);
    }
}
