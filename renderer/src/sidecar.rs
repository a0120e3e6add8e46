//! The ground-truth sidecar (`NAME.json`, docs/conventions.md §5) written beside every image: the one
//! schema the renderer writes and every reader (the analysis, the study) reads.
//!
//! Reading is lenient, so sidecars from other tools or older versions still read: unknown
//! fields are ignored, every field may be missing (measurements and records are `Option`s,
//! names and lists default to empty), a record that does not match its schema (`camera`,
//! `brdf`, `sensor`) reads as absent, and a `com_px` of `null`s (the centre of mass off the
//! image) reads as absent. Writing gives the same keys as ever; `body_radius` (a radius some
//! tools record, not in §5) is written only when set.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::adaptive::SamplingReport;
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

/// The Sun, in both forms of docs/conventions.md §2.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SunRecord {
    /// Unit vector toward the Sun, world frame.
    pub direction: Option<[f64; 3]>,
    /// Irradiance, W/m².
    pub irradiance: Option<f64>,
    /// Phase angle at the centre of mass, degrees.
    pub phase_deg: Option<f64>,
    /// Image azimuth of the Sun, degrees.
    pub azimuth_deg: Option<f64>,
    /// Angular radius of the solar disc, degrees.
    pub angular_radius_deg: Option<f64>,
}

/// The sensor settings and the calibration actually used.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SensorRecord {
    /// ADC bits.
    pub bits: u32,
    /// `"auto"`, `"fixed"` or `"sun_facing"`.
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
    /// The response applied before quantisation: `"linear"`, `"srgb"` or `{"gamma": g}`
    /// (absent in sidecars written before it was recorded: linear).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub response: Option<crate::scene::Response>,
}

/// The body: what was rendered.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ModelRecord {
    /// `"mesh"`, `"analog"` (a built-in generated stand-in, not a real model), `"sphere"` or
    /// `"ellipsoid"`.
    pub kind: String,
    /// The mesh file, if a mesh.
    pub file: Option<String>,
    /// Sphere radius or ellipsoid semi-axes, if analytic.
    pub radii: Option<[f64; 3]>,
    /// Triangle count (0 for analytic bodies).
    pub triangles: Option<usize>,
    /// Enclosed volume, cubic scene units.
    pub volume: Option<f64>,
    /// Whether the mesh is closed (analytic bodies are).
    pub closed: Option<bool>,
    /// The body's attitude: the rotation taking the model's own frame (its mesh coordinates) to
    /// the world frame, rows of a 3×3 matrix (`world = attitude · model`; the model's origin
    /// sits at the world origin). The renderer does not rotate bodies, so it writes the
    /// identity; recorded so that a reader rendering the model again (CbC's template) need not
    /// assume it. Absent in sidecars written before it was recorded.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub attitude: Option<[[f64; 3]; 3]>,
    /// Free-form metadata a harness attaches (for example a shape's coordinates in a study).
    pub metadata: Option<serde_json::Value>,
}

/// The attitude every render records: the renderer places the model's frame on the world frame.
pub const IDENTITY_ATTITUDE: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// The sidecar of one rendered image.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Sidecar {
    /// Image name (file stem).
    pub name: String,
    /// Width and height.
    pub resolution: Option<[u32; 2]>,
    /// Horizontal field of view, degrees.
    pub fov_deg: Option<f64>,
    /// Focal length, pixels.
    pub f_px: Option<f64>,
    /// Principal point.
    pub principal_point: Option<[f64; 2]>,
    /// Camera placement.
    #[serde(deserialize_with = "lenient")]
    pub camera: Option<CameraRecord>,
    /// Sun.
    pub sun: Option<SunRecord>,
    /// Centre of mass, world frame.
    pub com_world: Option<[f64; 3]>,
    /// The true centre: projection of the centre of mass, `(u, v)` (written as `null`s when it
    /// is behind the camera; read as absent then).
    #[serde(deserialize_with = "finite_pair")]
    pub com_px: Option<[f64; 2]>,
    /// Through a lens with distortion, the centre of mass's projection by the pinhole with the
    /// same intrinsics (`com_px` is then the distorted projection); absent for a pinhole camera.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "finite_pair"
    )]
    pub com_px_pinhole: Option<[f64; 2]>,
    /// The camera's intrinsics and distortion model with its coefficients (docs/conventions.md
    /// §1); absent for a pinhole camera.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "lenient"
    )]
    pub lens: Option<crate::camera::Lens>,
    /// Camera-to-centre-of-mass distance, scene units.
    pub range: Option<f64>,
    /// Apparent radius of the bounding sphere about the centre of mass, pixels.
    pub bounding_radius_px: Option<f64>,
    /// Bounding-sphere radius, scene units.
    pub bounding_radius: Option<f64>,
    /// Length unit.
    pub units: String,
    /// Reflectance model.
    #[serde(deserialize_with = "lenient")]
    pub brdf: Option<BrdfSpec>,
    /// Samples per pixel.
    pub spp: Option<u32>,
    /// Path vertices lit by the Sun (1 = direct only).
    pub max_bounces: Option<u32>,
    /// How bounce directions were drawn (`render.bounce_sampling`: "horizon" or "brdf").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bounce_sampling: Option<String>,
    /// The share of samples whose paths went on past the first vertex
    /// (`render.indirect_fraction`), when below 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub indirect_fraction: Option<f64>,
    /// The radius of the interreflection filter, pixels (`render.indirect_filter_px`), when on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub indirect_filter_px: Option<u32>,
    /// Samples spent (adaptive sampling's passes, mean and ceiling) and the image's estimated
    /// error (per pixel, flux, centre of brightness).
    #[serde(deserialize_with = "lenient")]
    pub sampling: Option<SamplingReport>,
    /// Seed.
    pub seed: Option<u64>,
    /// Sensor.
    #[serde(deserialize_with = "lenient")]
    pub sensor: Option<SensorRecord>,
    /// Body.
    pub model: Option<ModelRecord>,
    /// The scene file rendered.
    pub scene_file: String,
    /// Image files written beside this sidecar.
    pub files: Vec<String>,
    /// Wall-clock seconds spent rendering (integrator and sensor).
    pub render_seconds: Option<f64>,
    /// Warnings raised while rendering.
    pub warnings: Vec<String>,
    /// The body's radius in the scene's length unit, where a tool records it (not in §5; the
    /// renderer does not write it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub body_radius: Option<f64>,
    /// Seconds of the render's stages (absent from older sidecars).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "lenient"
    )]
    pub timings: Option<TimingsRecord>,
}

/// Seconds of a render's stages: what a large model costs before and while rays are traced.
/// Stages a render did not run (a mesh loaded once for many views, an analytic body, no
/// horizon map) are absent.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TimingsRecord {
    /// Reading and checking the mesh file, wall clock.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub load_s: Option<f64>,
    /// Building the BVH, wall clock.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bvh_s: Option<f64>,
    /// Volume, centre of mass and bounding radius, wall clock.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mass_properties_s: Option<f64>,
    /// Making the horizon map before the first ray (its fingerprint and face groups), wall
    /// clock; 0 when the map came from an earlier render.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub horizon_setup_s: Option<f64>,
    /// Probing horizon entries on first use during this render, CPU seconds summed over
    /// threads (part of `render_s`' wall clock).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub horizon_probe_cpu_s: Option<f64>,
    /// Horizon entries probed during this render.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub horizon_entries_probed: Option<usize>,
    /// Faces the horizon map covers.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub horizon_faces: Option<usize>,
    /// Integrator and sensor, wall clock (as `render_seconds`).
    pub render_s: f64,
}

/// A field that reads as `None` when it does not match its schema (another tool's record).
fn lenient<'de, D, T>(d: D) -> std::result::Result<Option<T>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: serde::de::DeserializeOwned,
{
    let value = Option::<serde_json::Value>::deserialize(d)?;
    Ok(value.and_then(|v| serde_json::from_value(v).ok()))
}

/// `[u, v]`, or `None` when either is `null` (JSON has no NaN: serde writes it as `null`).
fn finite_pair<'de, D>(d: D) -> std::result::Result<Option<[f64; 2]>, D::Error>
where
    D: serde::Deserializer<'de>,
{
    let pair = Option::<[Option<f64>; 2]>::deserialize(d)?;
    Ok(pair.and_then(|[u, v]| Some([u?, v?])))
}

impl Sidecar {
    /// Builds the sidecar of a render of `world`.
    pub fn new(
        world: &World,
        spp: u32,
        sampling: &SamplingReport,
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
            resolution: Some([cam.width, cam.height]),
            fov_deg: Some(cam.fov_deg),
            f_px: Some(cam.f_px),
            principal_point: Some(cam.principal_point),
            camera: Some(CameraRecord {
                position: cam.position.to_array(),
                look_at: cam.look_at.to_array(),
                up: cam.up.to_array(),
            }),
            sun: Some(SunRecord {
                direction: Some(world.sun.direction.to_array()),
                irradiance: Some(world.sun.irradiance),
                phase_deg: Some(world.sun.phase_deg),
                azimuth_deg: Some(world.sun.azimuth_deg),
                angular_radius_deg: Some(spec.sun.angular_radius_deg),
            }),
            com_world: Some(com.to_array()),
            com_px: Some(com_px),
            com_px_pinhole: cam
                .lens
                .map(|_| cam.project_pinhole(com).unwrap_or([f64::NAN, f64::NAN])),
            lens: cam.lens,
            range: Some(cam.position.distance(com)),
            bounding_radius_px: Some(cam.apparent_radius_px(com, world.body.bounding_radius)),
            bounding_radius: Some(world.body.bounding_radius),
            units: spec.units.clone(),
            brdf: Some(spec.body.brdf.clone()),
            spp: Some(spp),
            max_bounces: Some(spec.render.max_bounces),
            bounce_sampling: Some(spec.render.bounce_sampling.name().to_string()),
            indirect_fraction: (spec.render.indirect_fraction < 1.0)
                .then_some(spec.render.indirect_fraction),
            indirect_filter_px: (spec.render.indirect_filter_px > 0)
                .then_some(spec.render.indirect_filter_px),
            sampling: Some(sampling.clone()),
            seed: Some(spec.seed),
            sensor: Some(SensorRecord {
                bits: s.bits,
                exposure: match s.exposure {
                    Exposure::Auto => "auto".into(),
                    Exposure::ElectronsPerRadiance(_) => "fixed".into(),
                    Exposure::SunFacing => "sun_facing".into(),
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
                response: Some(s.response),
            }),
            model: Some(ModelRecord {
                kind: kind.into(),
                file,
                radii,
                triangles: Some(world.body.triangle_count()),
                volume: Some(world.body.volume),
                closed: Some(world.mesh_report.as_ref().is_none_or(|r| r.is_closed())),
                attitude: Some(IDENTITY_ATTITUDE),
                metadata: None,
            }),
            scene_file: spec.path.display().to_string(),
            files,
            render_seconds: Some(render_seconds),
            warnings,
            body_radius: None,
            timings: Some(TimingsRecord {
                load_s: world.setup.load,
                bvh_s: world.setup.bvh,
                mass_properties_s: world.setup.mass_properties,
                render_s: render_seconds,
                ..TimingsRecord::default()
            }),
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

    /// Parses sidecar JSON leniently (module doc); `path` only names the file in the error.
    pub fn from_json(text: &str, path: &Path) -> Result<Sidecar> {
        serde_json::from_str(text).map_err(|e| RenderError::Sidecar {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
    }

    /// Reads the sidecar at `path`.
    pub fn read(path: &Path) -> Result<Sidecar> {
        let text = std::fs::read_to_string(path).map_err(|e| RenderError::io(path, e))?;
        Self::from_json(&text, path)
    }

    /// The sidecar of `image` (same stem, `.json`, [`sidecar_path`]) if one exists.
    pub fn beside(image: &Path) -> Result<Option<Sidecar>> {
        let path = sidecar_path(image);
        if path.is_file() {
            Self::read(&path).map(Some)
        } else {
            Ok(None)
        }
    }

    /// Phase angle and Sun azimuth in degrees, when both are recorded.
    pub fn phase_azimuth_deg(&self) -> Option<(f64, f64)> {
        let sun = self.sun.as_ref()?;
        Some((sun.phase_deg?, sun.azimuth_deg?))
    }

    /// The focal length in pixels: `f_px`, else `(w / 2) / tan(fov / 2)` from `fov_deg` and the
    /// width.
    pub fn focal_px(&self) -> Option<f64> {
        self.f_px.or_else(|| {
            let w = self.resolution?[0] as f64;
            Some(0.5 * w / (0.5 * self.fov_deg?.to_radians()).tan())
        })
    }

    /// The body's radius for a range estimate, the first recorded of: `body_radius`; the radius
    /// of the sphere of the model's volume, `(3V / 4π)^{1/3}` (the apparent radius CLS and EF
    /// measure is close to it); the bounding radius, recorded or recovered from
    /// `bounding_radius_px`, `range` and the focal length (`range · sin(atan(R_px / f))`).
    pub fn body_radius(&self) -> Option<f64> {
        let from_volume = || {
            let v = self.model.as_ref()?.volume?;
            (v > 0.0).then(|| (3.0 * v / (4.0 * std::f64::consts::PI)).cbrt())
        };
        let from_bounds = || {
            let (r_px, d, f) = (self.bounding_radius_px?, self.range?, self.focal_px()?);
            Some(d * (r_px / f).atan().sin())
        };
        self.body_radius
            .or_else(from_volume)
            .or(self.bounding_radius)
            .or_else(from_bounds)
    }
}

/// `NAME.json` beside `NAME.png` / `NAME.exr`.
pub fn sidecar_path(image: &Path) -> PathBuf {
    image.with_extension("json")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_fields_and_ignores_the_rest() {
        let json = r#"{
            "name": "x", "resolution": [1024, 1024], "fov_deg": 10.0, "f_px": 5852.0,
            "principal_point": [512.0, 512.0],
            "camera": {"position": [0, -20, 0], "look_at": [0, 0, 0], "up": [0, 0, 1]},
            "sun": {"direction": [1, 0, 0], "irradiance": 1.0, "phase_deg": 30.0, "azimuth_deg": 45.0},
            "com_world": [0, 0, 0], "com_px": [512.25, 511.5], "range": 20.0,
            "bounding_radius_px": 292.6, "brdf": {"model": "no-such-model"}, "spp": 64, "seed": 1,
            "sensor": {}, "model": {"file": "eros.obj"}, "render_seconds": 1.5, "future": [1, 2]
        }"#;
        let s = Sidecar::from_json(json, Path::new("x.json")).unwrap();
        assert_eq!(s.com_px, Some([512.25, 511.5]));
        assert_eq!(s.phase_azimuth_deg(), Some((30.0, 45.0)));
        assert_eq!(s.focal_px(), Some(5852.0));
        assert_eq!(s.camera.as_ref().unwrap().up, [0.0, 0.0, 1.0]);
        // Another tool's records that do not match the schema read as absent.
        assert_eq!((&s.brdf, &s.sensor), (&None, &None));
        assert_eq!(s.spp, Some(64));
        // Written before the attitude was recorded: absent, not an identity assumed.
        assert_eq!(s.model.as_ref().unwrap().attitude, None);
        let r = s.body_radius().unwrap();
        assert!((r - 20.0 * (292.6f64 / 5852.0).atan().sin()).abs() < 1e-12);
        let with_volume =
            r#"{"model": {"file": "x.obj", "volume": 33.510321638291124}, "bounding_radius": 3.0}"#;
        let s = Sidecar::from_json(with_volume, Path::new("x.json")).unwrap();
        assert!((s.body_radius().unwrap() - 2.0).abs() < 1e-12);
        let off_image = Sidecar::from_json(r#"{"com_px": [null, null]}"#, Path::new("x.json"));
        assert_eq!(off_image.unwrap().com_px, None);
        let e = Sidecar::from_json("{", Path::new("x.json")).unwrap_err();
        assert!(matches!(e, RenderError::Sidecar { .. }) && e.to_string().contains("x.json"));
        assert_eq!(
            sidecar_path(Path::new("a/b.png")),
            PathBuf::from("a/b.json")
        );
    }

    #[test]
    fn focal_length_from_fov() {
        let s = Sidecar {
            resolution: Some([1024, 1024]),
            fov_deg: Some(10.0),
            ..Default::default()
        };
        assert!((s.focal_px().unwrap() - 512.0 / 5f64.to_radians().tan()).abs() < 1e-9);
        // Written without the optional body radius, read back equal.
        let text = serde_json::to_string(&s).unwrap();
        assert!(!text.contains("body_radius"), "{text}");
        assert_eq!(Sidecar::from_json(&text, Path::new("x.json")).unwrap(), s);
    }
}
