//! The camera of a scene (`[camera]`, docs/conventions.md §1): where it is, where it looks, its image.

use glam::DVec3;
use serde::Serialize;

use super::{Invalid, bad, finite, finite_vector, int_in};

/// Where the camera looks.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LookAt {
    /// A fixed world point.
    Point(DVec3),
    /// The body's centre of mass (the study's "ideal pointing").
    CenterOfMass,
}

/// Pinhole camera (docs/conventions.md §1).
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
