//! The ground-truth sidecar (`NAME.json`, CONVENTIONS §5) written beside every image.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::brdf::BrdfSpec;
use crate::error::{RenderError, Result};
use crate::output::write_atomically;
use crate::scene::{BlurSpec, Exposure, ImageFormat, ShapeSpec};
use crate::sensor::SensorImage;
use crate::world::World;

/// Camera placement as given (with `look_at` resolved).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraRecord {
    /// Position, world frame.
    pub position: [f64; 3],
    /// The point looked at.
    pub look_at: [f64; 3],
    /// Up hint.
    pub up: [f64; 3],
}

/// The Sun, in both forms of CONVENTIONS §2.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SunRecord {
    /// Unit vector toward the Sun, world frame.
    pub direction: [f64; 3],
    /// Irradiance, W/m².
    pub irradiance: f64,
    /// Phase angle at the centre of mass, degrees.
    pub phase_deg: f64,
    /// Image azimuth of the Sun, degrees.
    pub azimuth_deg: f64,
    /// Angular radius of the solar disc, degrees.
    pub angular_radius_deg: f64,
}

/// The sensor settings and the calibration actually used.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SensorRecord {
    /// ADC bits.
    pub bits: u32,
    /// `"auto"` or `"fixed"`.
    pub exposure: String,
    /// Electrons per unit radiance applied.
    pub electrons_per_radiance: f64,
    /// Electrons per DN.
    pub gain_e_per_dn: f64,
    /// DN per unit radiance (before noise): `electrons_per_radiance / gain_e_per_dn`.
    pub dn_per_radiance: f64,
    /// Electrons at full scale.
    pub full_well_e: f64,
    /// Auto-exposure level.
    pub auto_level: f64,
    /// Shot noise on?
    pub shot_noise: bool,
    /// Read noise σ, electrons.
    pub read_sigma_e: f64,
    /// Dark current, electrons.
    pub dark_current_e: f64,
    /// Blur kind and parameters, or null.
    pub blur: Option<serde_json::Value>,
    /// `"png"` or `"jpeg"`.
    pub format: String,
    /// JPEG quality, if JPEG.
    pub jpeg_quality: Option<u8>,
    /// Pixels at full scale.
    pub saturated_pixels: usize,
}

/// The body: what was rendered.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelRecord {
    /// `"mesh"`, `"analog"` (a built-in generated stand-in, not a real model), `"sphere"` or
    /// `"ellipsoid"`.
    pub kind: String,
    /// The mesh file, if a mesh.
    pub file: Option<String>,
    /// Sphere radius or ellipsoid semi-axes, if analytic.
    pub radii: Option<[f64; 3]>,
    /// Triangle count (0 for analytic bodies).
    pub triangles: usize,
    /// Enclosed volume, cubic scene units.
    pub volume: f64,
    /// Whether the mesh is closed (analytic bodies are).
    pub closed: bool,
    /// Free-form metadata a harness attaches (for example a shape's coordinates in a study).
    pub metadata: Option<serde_json::Value>,
}

/// The sidecar of one rendered image.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sidecar {
    /// Image name (file stem).
    pub name: String,
    /// Width and height.
    pub resolution: [u32; 2],
    /// Horizontal field of view, degrees.
    pub fov_deg: f64,
    /// Focal length, pixels.
    pub f_px: f64,
    /// Principal point.
    pub principal_point: [f64; 2],
    /// Camera placement.
    pub camera: CameraRecord,
    /// Sun.
    pub sun: SunRecord,
    /// Centre of mass, world frame.
    pub com_world: [f64; 3],
    /// Projection of the centre of mass, `(u, v)`.
    pub com_px: [f64; 2],
    /// Camera-to-centre-of-mass distance.
    pub range: f64,
    /// Apparent radius of the bounding sphere about the centre of mass, pixels.
    pub bounding_radius_px: f64,
    /// Bounding-sphere radius, scene units.
    pub bounding_radius: f64,
    /// Length unit.
    pub units: String,
    /// Reflectance model.
    pub brdf: BrdfSpec,
    /// Samples per pixel.
    pub spp: u32,
    /// Path vertices lit by the Sun (1 = direct only).
    pub max_bounces: u32,
    /// Seed.
    pub seed: u64,
    /// Sensor.
    pub sensor: SensorRecord,
    /// Body.
    pub model: ModelRecord,
    /// The scene file rendered.
    pub scene_file: String,
    /// Image files written beside this sidecar.
    pub files: Vec<String>,
    /// Wall-clock seconds spent rendering (integrator and sensor).
    pub render_seconds: f64,
    /// Warnings raised while rendering.
    pub warnings: Vec<String>,
}

impl Sidecar {
    /// Builds the sidecar of a render of `world`.
    pub fn new(
        world: &World,
        spp: u32,
        sensor: &SensorImage,
        files: Vec<String>,
        render_seconds: f64,
        warnings: Vec<String>,
    ) -> Sidecar {
        let cam = &world.camera;
        let com = world.body.center_of_mass;
        let com_px = cam.project(com).unwrap_or([f64::NAN, f64::NAN]);
        let spec = &world.spec;
        let s = &spec.sensor;
        let blur = s.blur.map(|b| match b {
            BlurSpec::Gaussian { sigma_px } => serde_json::json!({"kind": "gaussian", "sigma_px": sigma_px}),
            BlurSpec::Defocus { radius_px } => serde_json::json!({"kind": "defocus", "radius_px": radius_px}),
            BlurSpec::Motion { length_px, angle_deg } => {
                serde_json::json!({"kind": "motion", "length_px": length_px, "angle_deg": angle_deg})
            }
        });
        let (format, jpeg_quality) = match s.format {
            ImageFormat::Png => ("png", None),
            ImageFormat::Jpeg { quality } => ("jpeg", Some(quality)),
        };
        let (kind, file, radii) = match &spec.body.shape {
            ShapeSpec::Mesh(p) => ("mesh", Some(p.display().to_string()), None),
            ShapeSpec::Analog(key) => ("analog", Some(format!("built-in analog: {key}")), None),
            ShapeSpec::Sphere { radius, .. } => ("sphere", None, Some([*radius; 3])),
            ShapeSpec::Ellipsoid { radii, .. } => ("ellipsoid", None, Some(radii.to_array())),
        };
        Sidecar {
            name: spec.name.clone(),
            resolution: [cam.width, cam.height],
            fov_deg: cam.fov_deg,
            f_px: cam.f_px,
            principal_point: cam.principal_point,
            camera: CameraRecord {
                position: cam.position.to_array(),
                look_at: cam.look_at.to_array(),
                up: cam.up.to_array(),
            },
            sun: SunRecord {
                direction: world.sun.direction.to_array(),
                irradiance: world.sun.irradiance,
                phase_deg: world.sun.phase_deg,
                azimuth_deg: world.sun.azimuth_deg,
                angular_radius_deg: spec.sun.angular_radius_deg,
            },
            com_world: com.to_array(),
            com_px,
            range: cam.position.distance(com),
            bounding_radius_px: cam.apparent_radius_px(com, world.body.bounding_radius),
            bounding_radius: world.body.bounding_radius,
            units: spec.units.clone(),
            brdf: spec.body.brdf.clone(),
            spp,
            max_bounces: spec.render.max_bounces,
            seed: spec.seed,
            sensor: SensorRecord {
                bits: s.bits,
                exposure: match s.exposure {
                    Exposure::Auto => "auto".into(),
                    Exposure::ElectronsPerRadiance(_) => "fixed".into(),
                },
                electrons_per_radiance: sensor.electrons_per_radiance,
                gain_e_per_dn: sensor.gain_e_per_dn,
                dn_per_radiance: sensor.electrons_per_radiance / sensor.gain_e_per_dn,
                full_well_e: s.full_well_e,
                auto_level: s.auto_level,
                shot_noise: s.noise.shot,
                read_sigma_e: s.noise.read_sigma_e,
                dark_current_e: s.noise.dark_current_e,
                blur,
                format: format.into(),
                jpeg_quality,
                saturated_pixels: sensor.saturated_pixels,
            },
            model: ModelRecord {
                kind: kind.into(),
                file,
                radii,
                triangles: world.body.triangle_count(),
                volume: world.body.volume,
                closed: world.mesh_report.as_ref().is_none_or(|r| r.is_closed()),
                metadata: None,
            },
            scene_file: spec.path.display().to_string(),
            files,
            render_seconds,
            warnings,
        }
    }

    /// Writes the sidecar as pretty JSON, atomically.
    pub fn write(&self, path: &Path) -> Result<()> {
        let text = serde_json::to_string_pretty(self).map_err(|e| RenderError::Output {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        write_atomically(path, |w| {
            use std::io::Write;
            w.write_all(text.as_bytes())?;
            w.write_all(b"\n")
        })
    }

    /// Reads a sidecar back.
    pub fn read(path: &Path) -> Result<Sidecar> {
        let text = std::fs::read_to_string(path).map_err(|e| RenderError::io(path, e))?;
        serde_json::from_str(&text).map_err(|e| RenderError::Output {
            path: path.to_path_buf(),
            message: format!("not a valid sidecar: {e}"),
        })
    }
}
