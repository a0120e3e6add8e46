//! Sampling settings (`[render]`) and the optional EXR layers (`[output]`).

use serde::Serialize;

use super::{Invalid, int_in};

/// Monte Carlo settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RenderSpec {
    /// Samples per pixel.
    pub spp: u32,
    /// Path segments that reach the Sun: 1 = direct sunlight only.
    pub max_bounces: u32,
}

impl Default for RenderSpec {
    /// 64 samples per pixel, 3 bounces.
    fn default() -> Self {
        RenderSpec {
            spp: 64,
            max_bounces: 3,
        }
    }
}

impl RenderSpec {
    /// Checks both counts; on failure returns the offending key (relative to `[render]`) and
    /// the problem.
    pub fn validate(&self) -> Result<(), Invalid> {
        int_in("spp", self.spp, 1, 1 << 20)?;
        int_in("max_bounces", self.max_bounces, 1, 64)
    }
}

/// Optional extra layers in the EXR. Every combination is valid, so there is nothing to check.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize)]
pub struct OutputSpec {
    /// Camera-to-surface distance of the first hit (`depth`, infinite on background).
    pub depth: bool,
    /// World-space shading normal of the first hit (`N.X`, `N.Y`, `N.Z`).
    pub normals: bool,
    /// Fraction of each pixel covered by the body (`mask`).
    pub mask: bool,
}
