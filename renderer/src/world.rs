//! A scene made ready to render: geometry loaded, the camera pointed, the Sun resolved.

use std::path::PathBuf;
use std::sync::{Arc, OnceLock};
use std::time::Instant;

use glam::{DVec3, Vec3A};
use serde::Serialize;

use crate::brdf::{Brdf, BrdfSpec};
use crate::camera::{Camera, phase_azimuth_of, sun_from_phase_azimuth};
use crate::error::{RenderError, Result};
use crate::geometry::body::Shape;
use crate::geometry::{Body, HorizonMap, MeshReport, TriMesh};
use crate::scene::{
    BounceSampling, LookAt, OutputSpec, RenderSpec, SceneSpec, SensorSpec, ShapeSpec, SunDirection,
};

/// The Sun as the integrator sees it.
#[derive(Clone, Copy, Debug)]
pub struct Sun {
    /// Unit vector toward the Sun (world frame).
    pub direction: DVec3,
    /// Irradiance normal to the beam.
    pub irradiance: f64,
    /// Cosine of the solar disc's angular radius (1 for a delta light).
    pub cos_angular_radius: f64,
    /// Phase angle at the centre of mass, degrees.
    pub phase_deg: f64,
    /// Image azimuth of the Sun, degrees.
    pub azimuth_deg: f64,
}

/// The fewest faces a model needs for its horizon entries to be shared by cells of faces
/// ([`World::horizon_cell`]). Below it a face's entry is its own whatever the image's scale:
/// probing every face the camera sees then costs at most a few seconds (about 20 µs per face
/// on one core), and images of such models (the study's have up to 10⁵ faces) are those of a
/// full per-face map, bit for bit.
pub const GROUPED_HORIZON_MIN_FACES: usize = 1 << 20;

/// Wall-clock seconds of a world's stages before any ray is traced (`None`: not done here,
/// e.g. a mesh handed in already loaded, or an analytic body).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SetupSeconds {
    /// Reading and checking the mesh file (generating an analog).
    pub load: Option<f64>,
    /// Volume, centre of mass and bounding radius.
    pub mass_properties: Option<f64>,
    /// The BVH.
    pub bvh: Option<f64>,
}

/// Everything the integrator needs.
pub struct World {
    /// The scene as written.
    pub spec: SceneSpec,
    /// The body.
    pub body: Body,
    /// The camera.
    pub camera: Camera,
    /// The Sun.
    pub sun: Sun,
    /// The reflectance model.
    pub brdf: Box<dyn Brdf>,
    /// What loading the mesh found (None for analytic bodies).
    pub mesh_report: Option<MeshReport>,
    /// Wall-clock seconds of the stages before any ray (none for analytic bodies).
    pub setup: SetupSeconds,
    /// The faces' horizon regions, built on first use ([`World::horizon`]) or taken from
    /// another render of the same geometry ([`World::reuse_horizon`]).
    horizon: OnceLock<Option<Arc<HorizonMap>>>,
}

impl World {
    /// Loads the body and resolves the camera and the Sun.
    pub fn new(spec: SceneSpec) -> Result<World> {
        Self::with_mesh(spec, None)
    }

    /// As [`World::new`], but with an already loaded mesh for a `mesh` body (avoids reading
    /// the same model again when many views of it are rendered).
    ///
    /// The spec is validated first (a scene built in code gets the same checks as a file).
    pub fn with_mesh(spec: SceneSpec, mesh: Option<(TriMesh, MeshReport)>) -> Result<World> {
        spec.check()?;
        let mut setup = SetupSeconds::default();
        let (body, mesh_report) = match &spec.body.shape {
            ShapeSpec::Mesh(_) => {
                let path = spec.mesh_path().expect("a mesh body has a mesh path");
                let path = path.as_path();
                let (mesh, report) = match mesh {
                    Some(m) => m,
                    None => {
                        let start = Instant::now();
                        let loaded = TriMesh::load(path)?;
                        setup.load = Some(start.elapsed().as_secs_f64());
                        loaded
                    }
                };
                let (body, seconds) = Body::from_mesh_timed(mesh, spec.body.smooth_normals);
                setup.mass_properties = Some(seconds.mass_properties);
                setup.bvh = Some(seconds.bvh);
                let volume = body.volume;
                if volume.is_nan() || volume <= 0.0 {
                    return Err(RenderError::mesh(
                        path,
                        format!(
                            "enclosed volume is {volume:e}: faces must wind counter-clockwise seen from outside"
                        ),
                    ));
                }
                (body, Some(report))
            }
            ShapeSpec::Analog(key) => {
                let analog = crate::geometry::analogs::find(key)
                    .expect("analog keys are checked when the scene is parsed");
                let start = Instant::now();
                let mesh = analog.mesh(0);
                setup.load = Some(start.elapsed().as_secs_f64());
                let report = mesh.edge_report();
                let (body, seconds) = Body::from_mesh_timed(mesh, spec.body.smooth_normals);
                setup.mass_properties = Some(seconds.mass_properties);
                setup.bvh = Some(seconds.bvh);
                (body, Some(report))
            }
            ShapeSpec::Sphere { radius, center } => {
                (Body::ellipsoid(*center, DVec3::splat(*radius)), None)
            }
            ShapeSpec::Ellipsoid { radii, center } => (Body::ellipsoid(*center, *radii), None),
        };
        let com = body.center_of_mass;
        let c = &spec.camera;
        let look_at = match c.look_at {
            LookAt::Point(p) => p,
            LookAt::CenterOfMass => com,
        };
        let mut camera =
            Camera::new(c.resolution, c.fov_deg, c.position, look_at, c.up).map_err(|message| {
                RenderError::SceneValue {
                    path: spec.path.clone(),
                    key: "camera".into(),
                    message,
                }
            })?;
        if let Some(lens_spec) = &c.distortion {
            let lens = lens_spec.resolve(c.resolution, camera.f_px);
            lens.check_invertible(c.resolution[0], c.resolution[1])
                .map_err(|e| RenderError::SceneValue {
                    path: spec.path.clone(),
                    key: "camera.distortion".into(),
                    message: format!(
                        "the {} model is not invertible over the {}×{} image: at pixel ({}, {}) {}",
                        lens.distortion.name(),
                        c.resolution[0],
                        c.resolution[1],
                        e.pixel[0],
                        e.pixel[1],
                        e.problem
                    ),
                })?;
            camera = camera.with_lens(lens);
        }
        if camera.position.distance(com) <= body.bounding_radius {
            return Err(RenderError::SceneValue {
                path: spec.path.clone(),
                key: "camera.position".into(),
                message: format!(
                    "is inside the body's bounding sphere (distance {:.6} ≤ radius {:.6} {})",
                    camera.position.distance(com),
                    body.bounding_radius,
                    spec.units
                ),
            });
        }
        // Phase and azimuth are measured at the centre of mass (camera::sun_from_phase_azimuth):
        // given, they are recorded as given; from a direction, they are computed.
        let (direction, phase_deg, azimuth_deg) = match spec.sun.direction {
            SunDirection::World(d) => {
                let d = d.normalize();
                let (phase, azimuth) = phase_azimuth_of(&camera, d, com);
                (d, phase, azimuth)
            }
            SunDirection::PhaseAzimuth {
                phase_deg,
                azimuth_deg,
            } => (
                sun_from_phase_azimuth(&camera, com, phase_deg, azimuth_deg),
                phase_deg,
                azimuth_deg.rem_euclid(360.0),
            ),
        };
        let sun = Sun {
            direction,
            irradiance: spec.sun.irradiance,
            cos_angular_radius: spec.sun.angular_radius_deg.to_radians().cos(),
            phase_deg,
            azimuth_deg,
        };
        let brdf = spec.body.brdf.build();
        Ok(World {
            spec,
            body,
            camera,
            sun,
            brdf,
            mesh_report,
            setup,
            horizon: OnceLock::new(),
        })
    }

    /// The scene as it will be rendered: defaults filled in, the camera frame, the world Sun
    /// direction and its phase/azimuth, the mesh path and the centre of mass resolved. What
    /// `render-scene --resolved` prints, so that other tools need not re-read scene files.
    pub fn resolved(&self) -> ResolvedScene {
        let spec = &self.spec;
        let cam = &self.camera;
        let com = self.body.center_of_mass;
        let (kind, mesh, analog, radii, center) = match &spec.body.shape {
            ShapeSpec::Mesh(_) => {
                let p = spec.mesh_path().expect("a mesh body has a mesh path");
                let p = std::fs::canonicalize(&p)
                    .or_else(|_| std::path::absolute(&p))
                    .unwrap_or(p);
                ("mesh", Some(p), None, None, None)
            }
            ShapeSpec::Analog(key) => ("analog", None, Some(key.clone()), None, None),
            ShapeSpec::Sphere { radius, center } => (
                "sphere",
                None,
                None,
                Some(DVec3::splat(*radius)),
                Some(*center),
            ),
            ShapeSpec::Ellipsoid { radii, center } => {
                ("ellipsoid", None, None, Some(*radii), Some(*center))
            }
        };
        ResolvedScene {
            name: spec.name.clone(),
            scene_file: spec.path.clone(),
            seed: spec.seed,
            units: spec.units.clone(),
            camera: ResolvedCamera {
                resolution: [cam.width, cam.height],
                fov_deg: cam.fov_deg,
                f_px: cam.f_px,
                principal_point: cam.principal_point,
                lens: cam.lens,
                position: cam.position,
                look_at: cam.look_at,
                look_at_com: matches!(spec.camera.look_at, LookAt::CenterOfMass),
                up: cam.up,
                x: cam.x,
                y: cam.y,
                z: cam.z,
            },
            sun: ResolvedSun {
                direction: self.sun.direction,
                phase_deg: self.sun.phase_deg,
                azimuth_deg: self.sun.azimuth_deg,
                irradiance: self.sun.irradiance,
                angular_radius_deg: spec.sun.angular_radius_deg,
                given: spec.sun.direction,
            },
            body: ResolvedBody {
                kind: kind.into(),
                mesh,
                analog,
                radii,
                center,
                brdf: spec.body.brdf.clone(),
                smooth_normals: spec.body.smooth_normals,
                com_world: com,
                com_px: cam.project(com),
                bounding_radius: self.body.bounding_radius,
                volume: self.body.volume,
                triangles: self.body.triangle_count(),
            },
            render: spec.render,
            sensor: spec.sensor,
            output: spec.output,
        }
    }

    /// The horizon regions bounce directions are aimed at ([`crate::geometry::horizon`]), with
    /// the mesh they are probed in: for mesh bodies rendered with interreflection and
    /// `render.bounce_sampling = "horizon"`. The map is made on the first call with no face
    /// probed; a face is probed when a path first bounces from it
    /// ([`HorizonMap::region`]), the same entry on any number of threads.
    pub fn horizon(&self) -> Option<(&HorizonMap, &TriMesh)> {
        let map = self
            .horizon
            .get_or_init(|| self.build_horizon())
            .as_deref()?;
        Some((map, self.horizon_mesh()?))
    }

    /// [`World::horizon`], shared: to hand to [`World::reuse_horizon`] of the next render of
    /// the same body (a study renders each model from three views; a sweep, many times).
    pub fn shared_horizon(&self) -> Option<Arc<HorizonMap>> {
        self.horizon.get_or_init(|| self.build_horizon()).clone()
    }

    /// Takes `map` as this world's horizon map instead of building one, when the world uses
    /// one, has not yet got it, and `map` was built for the same geometry (the same
    /// [`HorizonMap::fingerprint_of`]) and groups faces alike ([`World::horizon_cell`]): then
    /// the image is the one a fresh build gives, bit for bit. Returns whether the map was
    /// taken.
    pub fn reuse_horizon(&self, map: Arc<HorizonMap>) -> bool {
        if self.horizon.get().is_some() {
            return false;
        }
        let Some(mesh) = self.horizon_mesh() else {
            return false;
        };
        if map.cell().to_bits() != self.horizon_cell(mesh).to_bits()
            || map.fingerprint() != HorizonMap::fingerprint_of(&self.body, mesh)
        {
            return false;
        }
        self.horizon.set(Some(map)).is_ok()
    }

    /// The mesh whose horizon map the render needs: a mesh body drawing bounces toward the
    /// faces' horizons; `None` when no map is used.
    fn horizon_mesh(&self) -> Option<&TriMesh> {
        match &self.body.shape {
            Shape::Mesh { mesh, .. }
                if self.spec.render.max_bounces > 1
                    && self.spec.render.bounce_sampling == BounceSampling::Horizon =>
            {
                Some(mesh)
            }
            _ => None,
        }
    }

    fn build_horizon(&self) -> Option<Arc<HorizonMap>> {
        self.horizon_mesh().map(|mesh| {
            Arc::new(HorizonMap::lazy_grouped(
                &self.body,
                mesh,
                self.horizon_cell(mesh),
            ))
        })
    }

    /// The side of the cells whose faces share a horizon entry
    /// ([`HorizonMap::lazy_grouped`]), 0 for an entry per face. Faces are grouped when the
    /// model has at least [`GROUPED_HORIZON_MIN_FACES`] faces and the mean face is no larger
    /// than a pixel's footprint at the body's nearest point (distance to the centre of mass
    /// less the bounding radius, over the focal length in pixels), in cells of two
    /// footprints: there, one probe per face would cost more than the image can show. A
    /// function of the geometry and the camera alone.
    pub fn horizon_cell(&self, mesh: &TriMesh) -> f64 {
        if mesh.faces.len() < GROUPED_HORIZON_MIN_FACES {
            return 0.0;
        }
        let faces = mesh.faces.len() as f64;
        let mean_face_area = mesh.area() / faces;
        let nearest = (self.camera.position.distance(self.body.center_of_mass)
            - self.body.bounding_radius)
            .max(0.0);
        let footprint = nearest / self.camera.f_px;
        if footprint * footprint >= mean_face_area {
            2.0 * footprint
        } else {
            0.0
        }
    }

    /// The radiance of a flat facet whose normal points at the Sun, seen from the camera at
    /// the scene's phase angle `α`: `f_r(ω_o, n)·cos 0·E` with `ω_o` at `α` from the normal
    /// (the reference of `exposure = "sun_facing"`).
    pub fn sun_facing_radiance(&self) -> f64 {
        let alpha = self.sun.phase_deg.to_radians();
        let wo = Vec3A::new(alpha.sin() as f32, 0.0, alpha.cos() as f32);
        self.brdf.eval(wo, Vec3A::Z) as f64 * self.sun.irradiance
    }

    /// Sun direction in the integrator's precision.
    pub fn sun_direction_f32(&self) -> Vec3A {
        crate::geometry::bvh::to_f32(self.sun.direction)
    }
}

/// A scene fully resolved (see [`World::resolved`]); vectors are `[x, y, z]` in the world frame.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ResolvedScene {
    /// Output file stem.
    pub name: String,
    /// Where the scene came from.
    pub scene_file: PathBuf,
    /// Seed.
    pub seed: u64,
    /// Length unit.
    pub units: String,
    /// Camera.
    pub camera: ResolvedCamera,
    /// Sun.
    pub sun: ResolvedSun,
    /// Body.
    pub body: ResolvedBody,
    /// Sampling.
    pub render: RenderSpec,
    /// Sensor.
    pub sensor: SensorSpec,
    /// Extra EXR layers.
    pub output: OutputSpec,
}

/// The camera with its target and frame resolved (docs/conventions.md §1).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ResolvedCamera {
    /// Width and height in pixels.
    pub resolution: [u32; 2],
    /// Full horizontal field of view, degrees.
    pub fov_deg: f64,
    /// Focal length, pixels.
    pub f_px: f64,
    /// Principal point.
    pub principal_point: [f64; 2],
    /// The lens's intrinsics and distortion; absent for a pinhole camera.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lens: Option<crate::camera::Lens>,
    /// Position.
    pub position: DVec3,
    /// The point looked at (the centre of mass when `look_at_com`).
    pub look_at: DVec3,
    /// Whether the scene asked to look at the centre of mass.
    pub look_at_com: bool,
    /// Up hint as given.
    pub up: DVec3,
    /// Camera x axis (image right).
    pub x: DVec3,
    /// Camera y axis (image down).
    pub y: DVec3,
    /// Camera z axis (boresight).
    pub z: DVec3,
}

/// The Sun in both forms of docs/conventions.md §2, and how the scene gave it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ResolvedSun {
    /// Unit vector from the centre of mass toward the Sun.
    pub direction: DVec3,
    /// Phase angle at the centre of mass, degrees.
    pub phase_deg: f64,
    /// Image azimuth at the centre of mass, degrees in [0, 360).
    pub azimuth_deg: f64,
    /// Irradiance, W/m².
    pub irradiance: f64,
    /// Angular radius of the solar disc, degrees.
    pub angular_radius_deg: f64,
    /// The direction as the scene gave it.
    pub given: SunDirection,
}

/// The body with its file and centre of mass resolved.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ResolvedBody {
    /// `"mesh"`, `"analog"`, `"sphere"` or `"ellipsoid"`.
    pub kind: String,
    /// Absolute path of the mesh file, for a mesh.
    pub mesh: Option<PathBuf>,
    /// Key of the built-in analog, for an analog.
    pub analog: Option<String>,
    /// Semi-axes (`[r, r, r]` for a sphere), for analytic bodies.
    pub radii: Option<DVec3>,
    /// Centre, for analytic bodies.
    pub center: Option<DVec3>,
    /// Reflectance model with its defaults filled in.
    pub brdf: BrdfSpec,
    /// Interpolated vertex normals.
    pub smooth_normals: bool,
    /// Centre of mass.
    pub com_world: DVec3,
    /// Image of the centre of mass (null when it is behind the camera).
    pub com_px: Option<[f64; 2]>,
    /// Bounding-sphere radius about the centre of mass.
    pub bounding_radius: f64,
    /// Enclosed volume.
    pub volume: f64,
    /// Triangle count (0 for analytic bodies).
    pub triangles: usize,
}
