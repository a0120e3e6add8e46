//! A scene made ready to render: geometry loaded, the camera pointed, the Sun resolved.

use glam::{DVec3, Vec3A};

use crate::brdf::Brdf;
use crate::camera::{Camera, phase_azimuth_of, sun_from_phase_azimuth};
use crate::error::{RenderError, Result};
use crate::geometry::{Body, MeshReport, TriMesh};
use crate::scene::{LookAt, SceneSpec, ShapeSpec, SunDirection};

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
        let (body, mesh_report) = match &spec.body.shape {
            ShapeSpec::Mesh(_) => {
                let path = spec.mesh_path().expect("a mesh body has a mesh path");
                let path = path.as_path();
                let (mesh, report) = match mesh {
                    Some(m) => m,
                    None => TriMesh::load_obj(path)?,
                };
                let body = Body::from_mesh(mesh, spec.body.smooth_normals);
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
                let analog = crate::cube::analogs::find(key)
                    .expect("analog keys are checked when the scene is parsed");
                let mesh = analog.mesh(0);
                let report = mesh.edge_report();
                (
                    Body::from_mesh(mesh, spec.body.smooth_normals),
                    Some(report),
                )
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
        let camera =
            Camera::new(c.resolution, c.fov_deg, c.position, look_at, c.up).map_err(|message| {
                RenderError::SceneValue {
                    path: spec.path.clone(),
                    key: "camera".into(),
                    message,
                }
            })?;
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
        })
    }

    /// Sun direction in the integrator's precision.
    pub fn sun_direction_f32(&self) -> Vec3A {
        crate::geometry::bvh::to_f32(self.sun.direction)
    }
}
