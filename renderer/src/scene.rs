//! Scene files: the TOML format of CONVENTIONS §7 (plus documented extensions), parsed with
//! serde, every key checked, every value validated, and resolved into a [`Scene`] ready to render.
//!
//! Unknown keys are errors, and every error names the file, the key and the problem.

use std::path::{Path, PathBuf};

use glam::DVec3;
use serde::Deserialize;

use crate::brdf::BrdfSpec;
use crate::error::{RenderError, Result};

/// A parsed, validated scene (geometry not yet loaded).
#[derive(Clone, Debug, PartialEq)]
pub struct SceneSpec {
    /// Where the scene came from (for messages and relative paths).
    pub path: PathBuf,
    /// Output file stem.
    pub name: String,
    /// Seed of every random decision; same seed, same image.
    pub seed: u64,
    /// Length unit of positions and the mesh (informational).
    pub units: String,
    /// Camera.
    pub camera: CameraSpec,
    /// Sun.
    pub sun: SunSpec,
    /// Body.
    pub body: BodySpec,
    /// Sampling settings.
    pub render: RenderSpec,
    /// Sensor model.
    pub sensor: SensorSpec,
    /// Extra EXR layers.
    pub output: OutputSpec,
}

/// Where the camera looks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LookAt {
    /// A fixed world point.
    Point(DVec3),
    /// The body's centre of mass (the study's "ideal pointing").
    CenterOfMass,
}

/// Pinhole camera (CONVENTIONS §1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraSpec {
    /// Width and height in pixels.
    pub resolution: [u32; 2],
    /// Full horizontal field of view, degrees.
    pub fov_deg: f64,
    /// Camera position, world frame.
    pub position: DVec3,
    /// Target.
    pub look_at: LookAt,
    /// Up hint (not parallel to the view direction).
    pub up: DVec3,
}

/// How the Sun's direction is given.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SunDirection {
    /// Unit vector from the body's centre of mass toward the Sun, world frame.
    World(DVec3),
    /// Phase angle and image azimuth (CONVENTIONS §2), degrees.
    PhaseAzimuth {
        /// Phase angle α.
        phase_deg: f64,
        /// Azimuth from image +u toward image up.
        azimuth_deg: f64,
    },
}

/// The Sun: a directional source.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SunSpec {
    /// Direction toward the Sun.
    pub direction: SunDirection,
    /// Irradiance on a surface normal to the Sun, W/m².
    pub irradiance: f64,
    /// Angular radius of the solar disc (0 = a delta light, hard shadows).
    pub angular_radius_deg: f64,
}

/// The body's geometry.
#[derive(Clone, Debug, PartialEq)]
pub enum ShapeSpec {
    /// A Wavefront OBJ, resolved against the scene file's directory.
    Mesh(PathBuf),
    /// An analytic sphere.
    Sphere {
        /// Radius.
        radius: f64,
        /// Centre.
        center: DVec3,
    },
    /// One of the built-in analog shapes (generated stand-ins for the study's bodies, in km).
    Analog(String),
    /// An analytic axis-aligned ellipsoid.
    Ellipsoid {
        /// Semi-axes along x, y, z.
        radii: DVec3,
        /// Centre.
        center: DVec3,
    },
}

/// The body: geometry and reflectance.
#[derive(Clone, Debug, PartialEq)]
pub struct BodySpec {
    /// Geometry.
    pub shape: ShapeSpec,
    /// Reflectance model.
    pub brdf: BrdfSpec,
    /// Interpolate vertex normals (meshes only; default: face normals).
    pub smooth_normals: bool,
}

/// Monte Carlo settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSpec {
    /// Samples per pixel.
    pub spp: u32,
    /// Path segments that reach the Sun: 1 = direct sunlight only.
    pub max_bounces: u32,
}

/// Exposure control.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Exposure {
    /// The brightest radiance pixel maps to `auto_level` of full scale.
    Auto,
    /// Electrons collected per unit radiance (W/(m²·sr)).
    ElectronsPerRadiance(f64),
}

/// Optical blur applied to radiance before exposure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BlurSpec {
    /// Gaussian PSF of standard deviation `sigma_px`.
    Gaussian {
        /// Standard deviation in pixels.
        sigma_px: f64,
    },
    /// Uniform disc (defocus) of radius `radius_px`.
    Defocus {
        /// Radius in pixels.
        radius_px: f64,
    },
    /// Linear motion of `length_px` at `angle_deg` (from image +u toward image up).
    Motion {
        /// Smear length in pixels.
        length_px: f64,
        /// Direction of motion.
        angle_deg: f64,
    },
}

/// Sensor noise sources (electrons).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct NoiseSpec {
    /// Poisson shot noise on the signal.
    pub shot: bool,
    /// Gaussian read noise standard deviation.
    pub read_sigma_e: f64,
    /// Mean dark-current electrons per pixel per exposure (Poisson).
    pub dark_current_e: f64,
}

/// Encoded image format of the sensor image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ImageFormat {
    /// Lossless PNG, 8 or 16 bit.
    Png,
    /// JPEG (8-bit) at the given quality (1–100), as compressing cameras deliver.
    Jpeg {
        /// Quality 1–100.
        quality: u8,
    },
}

/// The sensor model (CONVENTIONS §4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorSpec {
    /// ADC bits (1–16).
    pub bits: u32,
    /// Exposure.
    pub exposure: Exposure,
    /// Fraction of full scale the brightest pixel reaches with auto exposure.
    pub auto_level: f64,
    /// Electrons at full scale; the gain is `full_well_e / (2^bits − 1)` e⁻/DN.
    pub full_well_e: f64,
    /// Noise sources.
    pub noise: NoiseSpec,
    /// Optical blur, if any.
    pub blur: Option<BlurSpec>,
    /// Sensor image encoding.
    pub format: ImageFormat,
}

impl Default for SensorSpec {
    fn default() -> Self {
        SensorSpec {
            bits: 8,
            exposure: Exposure::Auto,
            auto_level: 0.9,
            full_well_e: 20_000.0,
            noise: NoiseSpec::default(),
            blur: None,
            format: ImageFormat::Png,
        }
    }
}

/// Optional extra layers in the EXR.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct OutputSpec {
    /// Camera-to-surface distance of the first hit (`depth`, infinite on background).
    pub depth: bool,
    /// World-space shading normal of the first hit (`N.X`, `N.Y`, `N.Z`).
    pub normals: bool,
    /// Fraction of each pixel covered by the body (`mask`).
    pub mask: bool,
}

// ---------------------------------------------------------------------------------------------
// Raw TOML shapes (serde), validated into the types above.

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScene {
    name: String,
    seed: Option<u64>,
    units: Option<String>,
    camera: RawCamera,
    sun: RawSun,
    body: RawBody,
    render: Option<RawRender>,
    sensor: Option<RawSensor>,
    output: Option<RawOutput>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCamera {
    resolution: [i64; 2],
    fov_deg: f64,
    position: [f64; 3],
    look_at: Option<[f64; 3]>,
    look_at_com: Option<bool>,
    up: [f64; 3],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSun {
    direction: Option<[f64; 3]>,
    phase_deg: Option<f64>,
    azimuth_deg: Option<f64>,
    irradiance: Option<f64>,
    angular_radius_deg: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSphere {
    radius: f64,
    center: Option<[f64; 3]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEllipsoid {
    radii: [f64; 3],
    center: Option<[f64; 3]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBody {
    mesh: Option<String>,
    analog: Option<String>,
    sphere: Option<RawSphere>,
    ellipsoid: Option<RawEllipsoid>,
    brdf: BrdfSpec,
    smooth_normals: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRender {
    spp: Option<i64>,
    max_bounces: Option<i64>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum RawExposure {
    Keyword(String),
    Value(f64),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawNoise {
    shot: Option<bool>,
    read_sigma_e: Option<f64>,
    dark_current_e: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBlur {
    gaussian_sigma_px: Option<f64>,
    defocus_radius_px: Option<f64>,
    motion_length_px: Option<f64>,
    motion_angle_deg: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSensor {
    bits: Option<i64>,
    exposure: Option<RawExposure>,
    auto_level: Option<f64>,
    full_well_e: Option<f64>,
    noise: Option<RawNoise>,
    blur: Option<RawBlur>,
    format: Option<String>,
    jpeg_quality: Option<i64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawOutput {
    depth: Option<bool>,
    normals: Option<bool>,
    mask: Option<bool>,
}

/// Collects the context every check needs: the file, to name it in errors.
struct Checker<'a> {
    path: &'a Path,
}

impl Checker<'_> {
    fn err<T>(&self, key: &str, message: impl Into<String>) -> Result<T> {
        Err(RenderError::SceneValue {
            path: self.path.to_path_buf(),
            key: key.to_string(),
            message: message.into(),
        })
    }

    fn finite(&self, key: &str, x: f64) -> Result<f64> {
        if x.is_finite() {
            Ok(x)
        } else {
            self.err(key, format!("must be a finite number, got {x}"))
        }
    }

    fn positive(&self, key: &str, x: f64) -> Result<f64> {
        let x = self.finite(key, x)?;
        if x > 0.0 {
            Ok(x)
        } else {
            self.err(key, format!("must be positive, got {x}"))
        }
    }

    fn non_negative(&self, key: &str, x: f64) -> Result<f64> {
        let x = self.finite(key, x)?;
        if x >= 0.0 {
            Ok(x)
        } else {
            self.err(key, format!("must not be negative, got {x}"))
        }
    }

    fn in_range(&self, key: &str, x: f64, lo: f64, hi: f64) -> Result<f64> {
        let x = self.finite(key, x)?;
        if (lo..=hi).contains(&x) {
            Ok(x)
        } else {
            self.err(key, format!("must be in [{lo}, {hi}], got {x}"))
        }
    }

    fn vector(&self, key: &str, v: [f64; 3]) -> Result<DVec3> {
        if v.iter().all(|c| c.is_finite()) {
            Ok(DVec3::from_array(v))
        } else {
            self.err(key, format!("must have finite components, got {v:?}"))
        }
    }

    fn unit_direction(&self, key: &str, v: [f64; 3]) -> Result<DVec3> {
        let v = self.vector(key, v)?;
        if v.length() < 1e-12 {
            return self.err(key, "must not be the zero vector");
        }
        Ok(v.normalize())
    }

    fn int_in(&self, key: &str, x: i64, lo: i64, hi: i64) -> Result<u32> {
        if (lo..=hi).contains(&x) {
            Ok(x as u32)
        } else {
            self.err(key, format!("must be an integer in [{lo}, {hi}], got {x}"))
        }
    }
}

impl SceneSpec {
    /// Reads and validates a scene file.
    pub fn load(path: &Path) -> Result<SceneSpec> {
        let text = std::fs::read_to_string(path).map_err(|e| RenderError::io(path, e))?;
        Self::parse(&text, path)
    }

    /// Parses and validates scene text; `path` names it in errors and anchors relative paths.
    pub fn parse(text: &str, path: &Path) -> Result<SceneSpec> {
        let raw: RawScene = toml::from_str(text).map_err(|e| RenderError::SceneSyntax {
            path: path.to_path_buf(),
            message: e.to_string().trim_end().to_string(),
        })?;
        let c = Checker { path };

        let name = raw.name.trim().to_string();
        if name.is_empty()
            || name.contains(['/', '\\'])
            || name.starts_with('.')
            || name.chars().any(char::is_control)
        {
            return c.err(
                "name",
                "must be a non-empty file stem (no slashes, not starting with '.')",
            );
        }

        let camera = {
            let r = raw.camera;
            let resolution = [
                c.int_in("camera.resolution", r.resolution[0], 1, 65_536)?,
                c.int_in("camera.resolution", r.resolution[1], 1, 65_536)?,
            ];
            let fov_deg = c.finite("camera.fov_deg", r.fov_deg)?;
            if !(fov_deg > 0.0 && fov_deg < 180.0) {
                return c.err(
                    "camera.fov_deg",
                    format!("must be in (0, 180) degrees, got {fov_deg}"),
                );
            }
            let position = c.vector("camera.position", r.position)?;
            let look_at = match (r.look_at, r.look_at_com) {
                (Some(_), Some(true)) => {
                    return c.err(
                        "camera.look_at",
                        "give either `look_at` or `look_at_com = true`, not both",
                    );
                }
                (Some(p), _) => LookAt::Point(c.vector("camera.look_at", p)?),
                (None, Some(true)) => LookAt::CenterOfMass,
                (None, _) => {
                    return c.err(
                        "camera.look_at",
                        "missing: give `look_at = [x, y, z]` or `look_at_com = true`",
                    );
                }
            };
            let up = c.unit_direction("camera.up", r.up)?;
            if let LookAt::Point(p) = look_at {
                let forward = p - position;
                if forward.length() < 1e-12 {
                    return c.err("camera.look_at", "coincides with `camera.position`");
                }
                if forward.normalize().cross(up).length() < 1e-6 {
                    return c.err("camera.up", "is parallel to the viewing direction");
                }
            }
            CameraSpec {
                resolution,
                fov_deg,
                position,
                look_at,
                up,
            }
        };

        let sun = {
            let s = raw.sun;
            let direction = match (s.direction, s.phase_deg) {
                (Some(_), Some(_)) => {
                    return c.err(
                        "sun.direction",
                        "give either `direction` or `phase_deg`/`azimuth_deg`, not both",
                    );
                }
                (Some(d), None) => {
                    if s.azimuth_deg.is_some() {
                        return c.err(
                            "sun.azimuth_deg",
                            "goes with `phase_deg`, not with `direction`",
                        );
                    }
                    SunDirection::World(c.unit_direction("sun.direction", d)?)
                }
                (None, Some(p)) => SunDirection::PhaseAzimuth {
                    phase_deg: c.in_range("sun.phase_deg", p, 0.0, 180.0)?,
                    azimuth_deg: c.finite("sun.azimuth_deg", s.azimuth_deg.unwrap_or(0.0))?,
                },
                (None, None) => {
                    return c.err(
                        "sun.direction",
                        "missing: give `direction = [x, y, z]` or `phase_deg`",
                    );
                }
            };
            SunSpec {
                direction,
                irradiance: c.positive("sun.irradiance", s.irradiance.unwrap_or(1.0))?,
                angular_radius_deg: c.in_range(
                    "sun.angular_radius_deg",
                    s.angular_radius_deg.unwrap_or(0.0),
                    0.0,
                    10.0,
                )?,
            }
        };

        let body = {
            let b = raw.body;
            let given = [
                b.mesh.is_some(),
                b.analog.is_some(),
                b.sphere.is_some(),
                b.ellipsoid.is_some(),
            ];
            if given.iter().filter(|&&g| g).count() != 1 {
                return c.err(
                    "body",
                    "give exactly one of `mesh`, `analog`, `sphere`, `ellipsoid`",
                );
            }
            let shape = if let Some(m) = b.mesh {
                if m.trim().is_empty() {
                    return c.err("body.mesh", "is empty");
                }
                let base = path.parent().unwrap_or(Path::new(""));
                ShapeSpec::Mesh(base.join(m))
            } else if let Some(key) = b.analog {
                if crate::geometry::analogs::find(&key).is_none() {
                    let known: Vec<&str> = crate::geometry::analogs::ANALOGS
                        .iter()
                        .map(|a| a.key)
                        .collect();
                    return c.err(
                        "body.analog",
                        format!("unknown analog \"{key}\"; known: {}", known.join(", ")),
                    );
                }
                ShapeSpec::Analog(key.to_ascii_lowercase())
            } else if let Some(s) = b.sphere {
                ShapeSpec::Sphere {
                    radius: c.positive("body.sphere.radius", s.radius)?,
                    center: c.vector("body.sphere.center", s.center.unwrap_or([0.0; 3]))?,
                }
            } else if let Some(e) = b.ellipsoid {
                let radii = c.vector("body.ellipsoid.radii", e.radii)?;
                if radii.min_element() <= 0.0 {
                    return c.err("body.ellipsoid.radii", "must all be positive");
                }
                ShapeSpec::Ellipsoid {
                    radii,
                    center: c.vector("body.ellipsoid.center", e.center.unwrap_or([0.0; 3]))?,
                }
            } else {
                unreachable!("exactly one shape was checked above")
            };
            b.brdf
                .validate()
                .map_err(|(key, message)| RenderError::SceneValue {
                    path: path.to_path_buf(),
                    key: format!("body.brdf.{key}"),
                    message,
                })?;
            BodySpec {
                shape,
                brdf: b.brdf,
                smooth_normals: b.smooth_normals.unwrap_or(false),
            }
        };

        let render = {
            let r = raw.render.unwrap_or(RawRender {
                spp: None,
                max_bounces: None,
            });
            RenderSpec {
                spp: c.int_in("render.spp", r.spp.unwrap_or(64), 1, 1 << 20)?,
                max_bounces: c.int_in("render.max_bounces", r.max_bounces.unwrap_or(3), 1, 64)?,
            }
        };

        let sensor = match raw.sensor {
            None => SensorSpec::default(),
            Some(s) => {
                let d = SensorSpec::default();
                let bits = c.int_in("sensor.bits", s.bits.unwrap_or(8), 1, 16)?;
                let exposure = match s.exposure {
                    None => Exposure::Auto,
                    Some(RawExposure::Keyword(k)) if k == "auto" => Exposure::Auto,
                    Some(RawExposure::Keyword(k)) => {
                        return c.err(
                            "sensor.exposure",
                            format!("must be \"auto\" or electrons per unit radiance, got \"{k}\""),
                        );
                    }
                    Some(RawExposure::Value(v)) => {
                        Exposure::ElectronsPerRadiance(c.positive("sensor.exposure", v)?)
                    }
                };
                let noise = match s.noise {
                    None => NoiseSpec::default(),
                    Some(n) => NoiseSpec {
                        shot: n.shot.unwrap_or(false),
                        read_sigma_e: c.non_negative(
                            "sensor.noise.read_sigma_e",
                            n.read_sigma_e.unwrap_or(0.0),
                        )?,
                        dark_current_e: c.non_negative(
                            "sensor.noise.dark_current_e",
                            n.dark_current_e.unwrap_or(0.0),
                        )?,
                    },
                };
                let blur = match s.blur {
                    None => None,
                    Some(b) => {
                        let kinds = [
                            b.gaussian_sigma_px.is_some(),
                            b.defocus_radius_px.is_some(),
                            b.motion_length_px.is_some(),
                        ];
                        if kinds.iter().filter(|&&k| k).count() != 1 {
                            return c.err(
                                "sensor.blur",
                                "give exactly one of `gaussian_sigma_px`, `defocus_radius_px`, `motion_length_px`",
                            );
                        }
                        if b.motion_angle_deg.is_some() && b.motion_length_px.is_none() {
                            return c.err(
                                "sensor.blur.motion_angle_deg",
                                "goes with `motion_length_px`",
                            );
                        }
                        Some(if let Some(s) = b.gaussian_sigma_px {
                            BlurSpec::Gaussian {
                                sigma_px: c.in_range(
                                    "sensor.blur.gaussian_sigma_px",
                                    s,
                                    1e-3,
                                    100.0,
                                )?,
                            }
                        } else if let Some(r) = b.defocus_radius_px {
                            BlurSpec::Defocus {
                                radius_px: c.in_range(
                                    "sensor.blur.defocus_radius_px",
                                    r,
                                    1e-3,
                                    100.0,
                                )?,
                            }
                        } else {
                            BlurSpec::Motion {
                                length_px: c.in_range(
                                    "sensor.blur.motion_length_px",
                                    b.motion_length_px.unwrap_or(0.0),
                                    1e-3,
                                    200.0,
                                )?,
                                angle_deg: c.finite(
                                    "sensor.blur.motion_angle_deg",
                                    b.motion_angle_deg.unwrap_or(0.0),
                                )?,
                            }
                        })
                    }
                };
                let format = match s.format.as_deref().unwrap_or("png") {
                    "png" => {
                        if s.jpeg_quality.is_some() {
                            return c.err("sensor.jpeg_quality", "goes with `format = \"jpeg\"`");
                        }
                        ImageFormat::Png
                    }
                    "jpeg" | "jpg" => {
                        if bits != 8 {
                            return c.err("sensor.format", "JPEG output needs `bits = 8`");
                        }
                        ImageFormat::Jpeg {
                            quality: c.int_in(
                                "sensor.jpeg_quality",
                                s.jpeg_quality.unwrap_or(90),
                                1,
                                100,
                            )? as u8,
                        }
                    }
                    other => {
                        return c.err(
                            "sensor.format",
                            format!("must be \"png\" or \"jpeg\", got \"{other}\""),
                        );
                    }
                };
                SensorSpec {
                    bits,
                    exposure,
                    auto_level: c.in_range(
                        "sensor.auto_level",
                        s.auto_level.unwrap_or(d.auto_level),
                        1e-6,
                        1.0,
                    )?,
                    full_well_e: c
                        .positive("sensor.full_well_e", s.full_well_e.unwrap_or(d.full_well_e))?,
                    noise,
                    blur,
                    format,
                }
            }
        };

        let output = raw
            .output
            .map(|o| OutputSpec {
                depth: o.depth.unwrap_or(false),
                normals: o.normals.unwrap_or(false),
                mask: o.mask.unwrap_or(false),
            })
            .unwrap_or_default();

        let units = raw.units.unwrap_or_else(|| "km".to_string());
        if units.trim().is_empty() {
            return c.err("units", "is empty");
        }

        Ok(SceneSpec {
            path: path.to_path_buf(),
            name,
            seed: raw.seed.unwrap_or(0),
            units,
            camera,
            sun,
            body,
            render,
            sensor,
            output,
        })
    }
}
