//! The ground-truth sidecar (`NAME.json` beside `NAME.png` / `NAME.exr`, CONVENTIONS §5): the
//! fields the analysis uses. Every field is optional here and unknown fields are ignored, so
//! sidecars from other tools (or later versions) still read.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{AnalysisError, Result};
use crate::lighting::Lighting;
use crate::methods::Context;

/// The Sun as recorded in a sidecar.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SidecarSun {
    pub direction: Option<[f64; 3]>,
    pub irradiance: Option<f64>,
    pub phase_deg: Option<f64>,
    pub azimuth_deg: Option<f64>,
}

/// The body model as recorded in a sidecar (only its volume is used).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SidecarModel {
    pub file: Option<String>,
    /// Enclosed volume, cubic scene units.
    pub volume: Option<f64>,
}

/// The sidecar fields the analysis reads.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Sidecar {
    pub name: Option<String>,
    pub resolution: Option<[usize; 2]>,
    pub fov_deg: Option<f64>,
    pub f_px: Option<f64>,
    pub principal_point: Option<[f64; 2]>,
    pub sun: Option<SidecarSun>,
    /// The true centre: projection of the body's centre of mass, `[u, v]`.
    pub com_px: Option<[f64; 2]>,
    /// Camera to centre of mass, in the scene's length unit.
    pub range: Option<f64>,
    /// Apparent radius of the body's bounding sphere about its centre of mass.
    pub bounding_radius_px: Option<f64>,
    /// Radius of the bounding sphere, scene units.
    pub bounding_radius: Option<f64>,
    pub model: Option<SidecarModel>,
    /// The body's radius in the scene's length unit, where a tool records it (not in §5).
    pub body_radius: Option<f64>,
}

impl Sidecar {
    /// Parses sidecar JSON; `path` is only used in the error.
    pub fn from_json(text: &str, path: &Path) -> Result<Self> {
        serde_json::from_str(text).map_err(|e| AnalysisError::Sidecar {
            path: path.to_owned(),
            message: e.to_string(),
        })
    }

    /// Reads the sidecar at `path`.
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| AnalysisError::io(path, e))?;
        Self::from_json(&text, path)
    }

    /// The sidecar of `image` (same stem, `.json`) if one exists.
    pub fn beside(image: &Path) -> Result<Option<Self>> {
        let path = sidecar_path(image);
        if path.is_file() {
            Self::read(&path).map(Some)
        } else {
            Ok(None)
        }
    }

    /// Phase angle and Sun azimuth, when both are recorded.
    pub fn lighting(&self) -> Option<Lighting> {
        let sun = self.sun.as_ref()?;
        Some(Lighting::new(sun.phase_deg?, sun.azimuth_deg?))
    }

    /// The focal length in pixels: `f_px`, else from `fov_deg` and the width.
    pub fn focal_px(&self) -> Option<f64> {
        self.f_px.or_else(|| {
            let w = self.resolution?[0] as f64;
            Some(0.5 * w / (0.5 * self.fov_deg?.to_radians()).tan())
        })
    }

    /// The body's radius for the range estimate, the first recorded of: `body_radius`; the
    /// radius of the sphere of the model's volume, `(3V / 4π)^{1/3}` (the apparent radius CLS and
    /// EF measure is close to it); the bounding radius, recorded or recovered from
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

    /// What the methods may know from this sidecar.
    pub fn context(&self) -> Context {
        Context {
            lighting: self.lighting(),
            f_px: self.focal_px(),
            body_radius: self.body_radius(),
        }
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
            "bounding_radius_px": 292.6, "brdf": {"model": "lambert"}, "spp": 64, "seed": 1,
            "sensor": {}, "model": {"file": "eros.obj"}, "render_seconds": 1.5, "future": [1, 2]
        }"#;
        let s = Sidecar::from_json(json, Path::new("x.json")).unwrap();
        assert_eq!(s.com_px, Some([512.25, 511.5]));
        assert_eq!(s.lighting(), Some(Lighting::new(30.0, 45.0)));
        let ctx = s.context();
        assert_eq!(ctx.f_px, Some(5852.0));
        let r = ctx.body_radius.unwrap();
        assert!((r - 20.0 * (292.6f64 / 5852.0).atan().sin()).abs() < 1e-12);
        let with_volume =
            r#"{"model": {"file": "x.obj", "volume": 33.510321638291124}, "bounding_radius": 3.0}"#;
        let s = Sidecar::from_json(with_volume, Path::new("x.json")).unwrap();
        assert!((s.body_radius().unwrap() - 2.0).abs() < 1e-12);
        assert!(Sidecar::from_json("{", Path::new("x.json")).is_err());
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
    }
}
