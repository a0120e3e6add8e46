//! The study spec: one TOML file that describes a whole study: what is studied (`[study]`:
//! name, shapes, views), how every image is rendered (`[render]`), which methods run on it
//! (`[methods]`), and the shape cube (`[cube]`, see [`CubeSpec`]). Unknown keys are errors.
//!
//! ```toml
//! [study]
//! name = "paper"
//! shapes = "../shapes"          # relative to this file; omit for the built-in analog shapes
//! views = ["x", "y", "z"]
//!
//! [render]
//! resolution = 1024
//! fov_deg = 10.0
//! frame_fraction = 0.8          # the unit bounding sphere spans this fraction of the width
//! phase_deg = 0.0
//! brdf = { model = "principled", base_color = 0.8, roughness = 0.5, specular = 0.5 }
//! spp = 16
//! max_bounces = 1
//! # The sensor (default: noiseless and sharp): shot_noise = true, read_noise_e, dark_current_e
//! # (e⁻), and at most one of gaussian_sigma_px, defocus_radius_px, motion_length_px (px).
//!
//! [methods]
//! run = ["cob", "iwc", "cls-bin", "cls", "ef"]
//!
//! [cube]
//! name = "shapecube"
//! ...                           # as documented in `cube::spec`
//!
//! [sweep]                       # optional: a sensitivity sweep, see `super::sweep`
//! parameter = "phase_deg"
//! values = [0, 30, 60]
//! ```

use std::path::{Path, PathBuf};

use renderer::brdf::BrdfSpec;
use renderer::scene::BounceSampling;
use serde::{Deserialize, Serialize};

use super::cube::CubeSpec;
use super::sweep::SweepSpec;
use super::view::View;
use crate::error::{AnalysisError, Result};
use crate::methods;

/// A whole study.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudySpec {
    /// What is studied.
    pub study: StudyMeta,
    /// How every image is rendered.
    pub render: RenderPlan,
    /// Which methods run on every image.
    pub methods: MethodPlan,
    /// The shape cube.
    pub cube: CubeSpec,
    /// A sensitivity sweep (`study sweep`): the parameter changed and its values.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sweep: Option<SweepSpec>,
}

/// The study's name, shapes and views.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyMeta {
    /// Name, used in the report's title.
    pub name: String,
    /// One line on what the study is (shown in the report).
    #[serde(default)]
    pub description: String,
    /// Directory of the base models, relative to the spec file; `None`: built-in analogs.
    #[serde(default)]
    pub shapes: Option<PathBuf>,
    /// The views rendered of every model.
    #[serde(default = "all_views")]
    pub views: Vec<View>,
}

fn all_views() -> Vec<View> {
    View::ALL.to_vec()
}

/// The rendering of every image: camera, framing, Sun, reflectance, sampling, sensor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RenderPlan {
    /// Width and height in pixels (square images).
    #[serde(default = "default_resolution")]
    pub resolution: u32,
    /// Full field of view, degrees.
    #[serde(default = "default_fov")]
    pub fov_deg: f64,
    /// Fraction of the image width spanned by the bounding sphere of the normalised model (its
    /// largest vertex distance from the centre of mass); sets the camera distance.
    #[serde(default = "default_fraction")]
    pub frame_fraction: f64,
    /// Phase angle, degrees.
    #[serde(default)]
    pub phase_deg: f64,
    /// Sun azimuth in the image, degrees (CONVENTIONS §2).
    #[serde(default)]
    pub azimuth_deg: f64,
    /// Reflectance model of every body.
    pub brdf: BrdfSpec,
    /// Samples per pixel.
    pub spp: u32,
    /// Path vertices lit by the Sun (1 = direct sunlight only).
    pub max_bounces: u32,
    /// Adaptive sampling's target relative error per pixel (`render.target` of a scene;
    /// `spp` is then the ceiling). Absent: `spp` samples in every pixel.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target: Option<f64>,
    /// Adaptive sampling's target standard error of each image's centre of brightness and
    /// intensity-weighted centroid, pixels (`render.centroid_target_px` of a scene; `spp` is
    /// then the ceiling). Absent: no such goal.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub centroid_target_px: Option<f64>,
    /// How first bounces are drawn (`render.bounce_sampling` of a scene): `"horizon"` (the
    /// default) or `"brdf"`. The same images in expectation, with different noise.
    #[serde(default, skip_serializing_if = "is_horizon")]
    pub bounce_sampling: BounceSampling,
    /// The share of camera samples whose paths go on past their first vertex
    /// (`render.indirect_fraction` of a scene, in `(0, 1]`): direct sunlight from every
    /// sample, interreflection from this share of them. Absent: 1, every path.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub indirect_fraction: f64,
    /// The radius, pixels, over which each pixel's interreflection is averaged with its
    /// neighbours' on the same surface (`render.indirect_filter_px` of a scene; a biased
    /// estimate). Absent: 0, not filtered.
    #[serde(default, skip_serializing_if = "is_zero_u32")]
    pub indirect_filter_px: u32,
    /// How every image is exposed: `"auto"` (the default: the brightest pixel of each image at
    /// 0.9 of full scale) or `"sun_facing"` (a fixed exposure that puts a flat facet facing the
    /// Sun at 0.9 of full scale, so that every image has the same DN per unit radiance, as the
    /// paper's renderer gives with its Sun of fixed strength). Left out of the render key at
    /// its default, so stores made before it existed stay current.
    #[serde(default, skip_serializing_if = "is_auto")]
    pub exposure: ExposurePlan,
    /// ADC bits of the sensor image (PNG).
    #[serde(default = "default_bits")]
    pub bits: u32,
    /// Seed of every image (each image's own seed is derived from it and the image's name).
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Poisson shot noise on the signal (the sensor's full well is 20,000 e⁻, 0.9 of it at
    /// the brightest pixel). The sensor keys below are left out of the render key while they
    /// keep their default (noiseless, no blur), so stores made before they existed stay current.
    #[serde(default, skip_serializing_if = "is_false")]
    pub shot_noise: bool,
    /// Gaussian read noise, e⁻ (78 e⁻ is one DN of an 8-bit image).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub read_noise_e: f64,
    /// Mean dark current per pixel and exposure, e⁻ (Poisson).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub dark_current_e: f64,
    /// Gaussian PSF standard deviation, px (0: none). At most one blur is set.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub gaussian_sigma_px: f64,
    /// Defocus: uniform disc PSF radius, px (0: none).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub defocus_radius_px: f64,
    /// Linear motion smear length, px (0: none).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub motion_length_px: f64,
    /// Direction of the motion smear, degrees from image `+u` toward image up.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub motion_angle_deg: f64,
    /// The smoke-test settings `--quick` uses.
    #[serde(default)]
    pub quick: QuickPlan,
}

/// How a study exposes its images (see [`RenderPlan::exposure`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ExposurePlan {
    /// Each image's brightest pixel at 0.9 of full scale.
    #[default]
    Auto,
    /// A Sun-facing facet at 0.9 of full scale: the same gain for every image.
    SunFacing,
}

/// What `--quick` changes: a small image and few samples.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuickPlan {
    /// Width and height in pixels.
    #[serde(default = "quick_resolution")]
    pub resolution: u32,
    /// Samples per pixel.
    #[serde(default = "quick_spp")]
    pub spp: u32,
}

impl Default for QuickPlan {
    fn default() -> Self {
        QuickPlan {
            resolution: quick_resolution(),
            spp: quick_spp(),
        }
    }
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

fn is_auto(e: &ExposurePlan) -> bool {
    *e == ExposurePlan::Auto
}

fn is_zero_u32(x: &u32) -> bool {
    *x == 0
}

fn one() -> f64 {
    1.0
}

fn is_one(x: &f64) -> bool {
    *x == 1.0
}

fn is_horizon(b: &BounceSampling) -> bool {
    *b == BounceSampling::Horizon
}

fn is_false(b: &bool) -> bool {
    !*b
}
fn default_resolution() -> u32 {
    1024
}
fn default_fov() -> f64 {
    10.0
}
fn default_fraction() -> f64 {
    0.8
}
fn default_bits() -> u32 {
    8
}
fn default_seed() -> u64 {
    1
}
fn quick_resolution() -> u32 {
    256
}
fn quick_spp() -> u32 {
    4
}

/// The methods run on every image.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MethodPlan {
    /// Method names, as in `analyze --methods` (see `analysis::methods::REGISTRY`).
    pub run: Vec<String>,
}

impl RenderPlan {
    /// The plan `--quick` renders: the quick resolution, and at most the quick samples.
    pub fn quick(&self) -> RenderPlan {
        RenderPlan {
            resolution: self.quick.resolution,
            spp: self.spp.min(self.quick.spp),
            ..self.clone()
        }
    }

    /// The sampling of every image: the plan's samples, bounces, targets and bounce sampling,
    /// as a scene's `[render]`.
    pub fn sampling(&self) -> renderer::scene::RenderSpec {
        renderer::scene::RenderSpec {
            spp: self.spp,
            max_bounces: self.max_bounces,
            target: self.target,
            centroid_target_px: self.centroid_target_px,
            bounce_sampling: self.bounce_sampling,
            indirect_fraction: self.indirect_fraction,
            indirect_filter_px: self.indirect_filter_px,
        }
    }

    /// The sensor of every image: the plan's bits, exposure, noise and blur, PNG.
    pub fn sensor(&self) -> renderer::scene::SensorSpec {
        use renderer::scene::{BlurSpec, ImageFormat, NoiseSpec, SensorSpec};
        let blur = if self.gaussian_sigma_px > 0.0 {
            Some(BlurSpec::Gaussian {
                sigma_px: self.gaussian_sigma_px,
            })
        } else if self.defocus_radius_px > 0.0 {
            Some(BlurSpec::Defocus {
                radius_px: self.defocus_radius_px,
            })
        } else if self.motion_length_px > 0.0 {
            Some(BlurSpec::Motion {
                length_px: self.motion_length_px,
                angle_deg: self.motion_angle_deg,
            })
        } else {
            None
        };
        SensorSpec {
            bits: self.bits,
            exposure: match self.exposure {
                ExposurePlan::SunFacing => renderer::scene::Exposure::SunFacing,
                ExposurePlan::Auto => renderer::scene::Exposure::Auto,
            },
            format: ImageFormat::Png,
            noise: NoiseSpec {
                shot: self.shot_noise,
                read_sigma_e: self.read_noise_e,
                dark_current_e: self.dark_current_e,
            },
            blur,
            ..SensorSpec::default()
        }
    }

    /// Checks the sensor keys; on failure the dotted key and the problem.
    fn validate_sensor(&self) -> std::result::Result<(), (String, String)> {
        let blurs = [
            ("gaussian_sigma_px", self.gaussian_sigma_px),
            ("defocus_radius_px", self.defocus_radius_px),
            ("motion_length_px", self.motion_length_px),
        ];
        for (key, x) in blurs.iter().copied().chain([
            ("read_noise_e", self.read_noise_e),
            ("dark_current_e", self.dark_current_e),
        ]) {
            if !(x.is_finite() && x >= 0.0) {
                return Err((format!("render.{key}"), format!("must be ≥ 0, got {x}")));
            }
        }
        if blurs.iter().filter(|(_, x)| *x > 0.0).count() > 1 {
            return Err((
                "render.gaussian_sigma_px".into(),
                "at most one of gaussian_sigma_px, defocus_radius_px and motion_length_px may be set"
                    .into(),
            ));
        }
        self.sensor()
            .validate()
            .map_err(|(key, message)| (format!("render.{key}"), message))
    }

    /// Camera distance from the centre of mass, in units of the bounding radius, that puts the
    /// bounding sphere at `frame_fraction` of the width: the sphere's limb projects to
    /// `f / √(d² − 1)` pixels from the centre, so `d = √(1 + 1/(F·tan(fov/2))²)`.
    pub fn distance_in_radii(&self) -> f64 {
        let t = (0.5 * self.fov_deg).to_radians().tan();
        (1.0 + 1.0 / (self.frame_fraction * t).powi(2)).sqrt()
    }
}

impl StudySpec {
    /// Reads and checks the spec at `path`.
    pub fn load(path: &Path) -> Result<StudySpec> {
        let text = std::fs::read_to_string(path).map_err(|e| AnalysisError::io(path, e))?;
        StudySpec::parse(&text, path)
    }

    /// Parses and checks spec text; `path` names the file in errors.
    pub fn parse(text: &str, path: &Path) -> Result<StudySpec> {
        let spec: StudySpec = toml::from_str(text).map_err(|e| AnalysisError::SpecSyntax {
            path: path.to_owned(),
            message: e.to_string(),
        })?;
        spec.validate()
            .map_err(|(key, message)| AnalysisError::Spec {
                path: path.to_owned(),
                key,
                message,
            })?;
        spec.cube.check(path)?;
        Ok(spec)
    }

    /// The shapes directory, resolved against the spec file's directory.
    pub fn shapes_dir(&self, spec_path: &Path) -> Option<PathBuf> {
        let dir = self.study.shapes.as_ref()?;
        Some(if dir.is_absolute() {
            dir.clone()
        } else {
            spec_path.parent().unwrap_or(Path::new(".")).join(dir)
        })
    }

    /// Checks every value; on failure the dotted key and the problem.
    pub fn validate(&self) -> std::result::Result<(), (String, String)> {
        let bad = |key: &str, message: String| Err((key.to_string(), message));
        if self.study.views.is_empty() {
            return bad("study.views", "needs at least one of x, y, z".into());
        }
        let mut seen = Vec::new();
        for v in &self.study.views {
            if seen.contains(v) {
                return bad("study.views", format!("{v} is listed twice"));
            }
            seen.push(*v);
        }
        let r = &self.render;
        for (key, px) in [
            ("render.resolution", r.resolution),
            ("render.quick.resolution", r.quick.resolution),
        ] {
            if !(16..=16384).contains(&px) {
                return bad(key, format!("must be in 16..=16384 pixels, got {px}"));
            }
        }
        if !(r.fov_deg.is_finite() && r.fov_deg > 0.0 && r.fov_deg < 170.0) {
            return bad(
                "render.fov_deg",
                format!("must be in (0, 170), got {}", r.fov_deg),
            );
        }
        if !(r.frame_fraction.is_finite() && r.frame_fraction > 0.0 && r.frame_fraction <= 1.0) {
            return bad(
                "render.frame_fraction",
                format!(
                    "must be in (0, 1] (1: the bounding sphere touches the frame), got {}",
                    r.frame_fraction
                ),
            );
        }
        if !(r.phase_deg.is_finite() && (0.0..180.0).contains(&r.phase_deg)) {
            return bad(
                "render.phase_deg",
                format!("must be in [0, 180), got {}", r.phase_deg),
            );
        }
        if !r.azimuth_deg.is_finite() {
            return bad("render.azimuth_deg", "must be finite".into());
        }
        r.brdf
            .validate()
            .map_err(|(k, m)| (format!("render.brdf.{k}"), m))?;
        // The scene's own rules for samples, bounces and targets; the quick samples by the same.
        for (sampling, prefix) in [
            (r.sampling(), "render"),
            (
                renderer::scene::RenderSpec {
                    spp: r.quick.spp,
                    ..r.sampling()
                },
                "render.quick",
            ),
        ] {
            sampling
                .validate()
                .map_err(|(key, message)| (format!("{prefix}.{key}"), message))?;
        }
        if !(1..=16).contains(&r.bits) {
            return bad("render.bits", format!("must be in 1..=16, got {}", r.bits));
        }
        r.validate_sensor()?;
        if self.methods.run.is_empty() {
            return bad("methods.run", "needs at least one method".into());
        }
        for (k, name) in self.methods.run.iter().enumerate() {
            if let Err(e) = methods::by_name(name, &methods::Options::default()) {
                return bad(&format!("methods.run[{k}]"), e.to_string());
            }
            if self.methods.run[..k].contains(name) {
                return bad(
                    &format!("methods.run[{k}]"),
                    format!("{name} is listed twice"),
                );
            }
        }
        if let Some(sweep) = &self.sweep {
            sweep.validate(self)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> (PathBuf, StudySpec) {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/studies/paper.toml");
        let spec = StudySpec::load(&path).expect("the shipped paper study parses");
        (path, spec)
    }

    #[test]
    fn the_paper_study_is_as_published() {
        let (path, s) = paper();
        assert_eq!(s.render.resolution, 1024);
        assert_eq!(s.render.fov_deg, 10.0);
        assert_eq!(s.render.bits, 8);
        assert_eq!(s.render.phase_deg, 0.0);
        assert_eq!(
            s.render.brdf,
            BrdfSpec::Principled {
                base_color: 0.8,
                roughness: 0.5,
                metallic: 0.0,
                specular: 0.5
            }
        );
        assert_eq!(s.study.views, View::ALL.to_vec());
        for m in ["cob", "iwc", "cls-bin", "cls", "ef"] {
            assert!(s.methods.run.iter().any(|r| r == m), "{m} runs");
        }
        let shapes = s.shapes_dir(&path).unwrap();
        assert!(shapes.join("eros.obj").is_file(), "{}", shapes.display());
    }

    #[test]
    fn camera_distance_frames_the_bounding_sphere() {
        let (_, s) = paper();
        let d = s.render.distance_in_radii();
        // A unit sphere at distance d: limb at f·tan(asin(1/d)) pixels from the centre.
        let f = 512.0 / 5f64.to_radians().tan();
        let limb = f * (1.0 / d).asin().tan();
        assert!((limb - 0.8 * 512.0).abs() < 1e-9, "{limb}");
        assert!((d - 14.32).abs() < 0.01, "{d}");
    }

    #[test]
    fn bad_values_name_their_key() {
        let (path, s) = paper();
        let text = std::fs::read_to_string(&path).unwrap();
        let cases = [
            (
                "frame_fraction = 0.8",
                "frame_fraction = 1.5",
                "render.frame_fraction",
            ),
            ("spp = ", "spp = 0 #", "render.spp"),
            (
                "spp = ",
                "centroid_target_px = 0\nspp = ",
                "render.centroid_target_px",
            ),
            ("spp = ", "target = 1.5\nspp = ", "render.target"),
            ("max_bounces = 3", "max_bounces = 65", "render.max_bounces"),
            (
                "quick = { resolution = 256, spp = 4 }",
                "quick = { resolution = 256, spp = 0 }",
                "render.quick.spp",
            ),
            ("\"cob\",", "\"nope\",", "methods.run[0]"),
            (
                "views = [\"x\", \"y\", \"z\"]",
                "views = [\"x\", \"x\"]",
                "study.views",
            ),
        ];
        for (from, to, key) in cases {
            assert!(text.contains(from), "{from}");
            let bad = text.replacen(from, to, 1);
            let e = StudySpec::parse(&bad, &path).unwrap_err().to_string();
            assert!(e.contains(key) && e.contains("paper.toml"), "{e}");
        }
        let e = StudySpec::parse(&text.replacen("[render]", "[render]\ncolour = 1", 1), &path)
            .unwrap_err()
            .to_string();
        assert!(e.contains("unknown field") && e.contains("colour"), "{e}");
        assert_eq!(s.validate(), Ok(()));
    }
}
