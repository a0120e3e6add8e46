//! The camera of a scene (`[camera]`, docs/conventions.md §1): where it is, where it looks, its image.

use glam::DVec3;
use serde::Serialize;

use super::{Invalid, bad, finite, finite_vector, int_in, positive};
use crate::camera::{Distortion, Lens};

/// Where the camera looks.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LookAt {
    /// A fixed world point.
    Point(DVec3),
    /// The body's centre of mass (the study's "ideal pointing").
    CenterOfMass,
}

/// The camera's lens when it is not a pinhole (`camera.distortion`): a distortion model and
/// the intrinsics it is stated with, each defaulting to the pinhole's.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LensSpec {
    /// The distortion model and its coefficients.
    pub model: Distortion,
    /// Focal length along `u`, pixels; default the pinhole's `(W/2) / tan(fov/2)`.
    pub fx: Option<f64>,
    /// Focal length along `v`, pixels; default `fx`.
    pub fy: Option<f64>,
    /// Skew of the intrinsic matrix, pixels; default 0.
    pub skew: f64,
    /// Principal point `(c_x, c_y)`, pixels; default the image centre `(W/2, H/2)`.
    pub principal_point: Option<[f64; 2]>,
}

impl LensSpec {
    /// A lens of `model` with the pinhole's intrinsics.
    pub fn new(model: Distortion) -> Self {
        LensSpec {
            model,
            fx: None,
            fy: None,
            skew: 0.0,
            principal_point: None,
        }
    }

    /// The lens of a `resolution` image whose pinhole focal length is `f_px`.
    pub fn resolve(&self, resolution: [u32; 2], f_px: f64) -> Lens {
        let fx = self.fx.unwrap_or(f_px);
        Lens {
            fx,
            fy: self.fy.unwrap_or(fx),
            skew: self.skew,
            principal_point: self.principal_point.unwrap_or([
                f64::from(resolution[0]) / 2.0,
                f64::from(resolution[1]) / 2.0,
            ]),
            distortion: self.model,
        }
    }

    /// Checks every value; keys are relative to `camera.distortion`.
    pub fn validate(&self) -> Result<(), Invalid> {
        for (name, value) in self.model.coefficients() {
            finite(name, value)?;
        }
        if let Some(fx) = self.fx {
            positive("fx", fx)?;
        }
        if let Some(fy) = self.fy {
            positive("fy", fy)?;
        }
        finite("skew", self.skew)?;
        if let Some([u, v]) = self.principal_point {
            finite("principal_point", u)?;
            finite("principal_point", v)?;
        }
        Ok(())
    }
}

/// The camera (docs/conventions.md §1): a pinhole, or a pinhole with lens distortion.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CameraSpec {
    /// Width and height in pixels.
    pub resolution: [u32; 2],
    /// Full horizontal field of view, degrees.
    pub fov_deg: f64,
    /// Camera position, world frame.
    pub position: DVec3,
    /// Target.
    pub look_at: LookAt,
    /// Up hint (not parallel to the view direction; need not be unit).
    pub up: DVec3,
    /// Lens distortion and intrinsics; `None` for the ideal pinhole.
    pub distortion: Option<LensSpec>,
}

impl Default for CameraSpec {
    /// 512×512 px, 10° field, 20 units down −y looking at the centre of mass, world +z up:
    /// a unit sphere at the origin fills a little over half the image width.
    fn default() -> Self {
        CameraSpec {
            resolution: [512, 512],
            fov_deg: 10.0,
            position: DVec3::new(0.0, -20.0, 0.0),
            look_at: LookAt::CenterOfMass,
            up: DVec3::Z,
            distortion: None,
        }
    }
}

impl CameraSpec {
    /// The default camera moved to `position`, still looking at the centre of mass.
    pub fn at(position: DVec3) -> Self {
        CameraSpec {
            position,
            ..CameraSpec::default()
        }
    }

    /// Checks every value; on failure returns the offending key (relative to `[camera]`) and
    /// the problem. Whether the camera is outside the body is checked once the body is loaded.
    pub fn validate(&self) -> Result<(), Invalid> {
        for &n in &self.resolution {
            int_in("resolution", n, 1, 65_536)?;
        }
        finite("fov_deg", self.fov_deg)?;
        if !(self.fov_deg > 0.0 && self.fov_deg < 180.0) {
            return bad(
                "fov_deg",
                format!("must be in (0, 180) degrees, got {}", self.fov_deg),
            );
        }
        if let Some(lens) = &self.distortion {
            lens.validate()
                .map_err(|(key, message)| (format!("distortion.{key}"), message))?;
        }
        finite_vector("position", self.position)?;
        finite_vector("up", self.up)?;
        if self.up.length() < 1e-12 {
            return bad("up", "must not be the zero vector");
        }
        if let LookAt::Point(p) = self.look_at {
            finite_vector("look_at", p)?;
            let forward = p - self.position;
            if forward.length() < 1e-12 {
                return bad("look_at", "coincides with `camera.position`");
            }
            if forward.normalize().cross(self.up.normalize()).length() < 1e-6 {
                return bad("up", "is parallel to the viewing direction");
            }
        }
        Ok(())
    }
}
