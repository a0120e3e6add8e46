//! Sampling settings (`[render]`) and the optional EXR layers (`[output]`).

use serde::{Deserialize, Serialize};

use super::{Invalid, bad, int_in};

/// Monte Carlo settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RenderSpec {
    /// Samples per pixel; with a `target`, the ceiling.
    pub spp: u32,
    /// Path segments that reach the Sun: 1 = direct sunlight only.
    pub max_bounces: u32,
    /// Adaptive sampling's goal: each pixel's estimated relative standard error
    /// ([`crate::adaptive`]); `None` spends `spp` samples in every pixel.
    pub target: Option<f64>,
    /// Adaptive sampling's goal for the image's centroids: the estimated standard error, in
    /// pixels, of its centre of brightness and of its intensity-weighted centroid
    /// ([`crate::adaptive`]); `None`: no such goal.
    pub centroid_target_px: Option<f64>,
    /// How the first bounce of a path picks its direction.
    pub bounce_sampling: BounceSampling,
    /// The share `q` of camera samples whose paths go on past their first vertex
    /// (`render.indirect_fraction`, in `(0, 1]`; 1: every path). Direct sunlight is estimated
    /// from all `spp` samples of a pixel, interreflection from `q·spp` of them, each weighted
    /// `1/q`: the same image in expectation, at the cost of the direct light plus `q` times
    /// that of the bounces ([`crate::integrator`] says which samples go on).
    pub indirect_fraction: f64,
    /// The radius, in pixels, of the window over which each pixel's interreflection is
    /// averaged with its neighbours' on the same surface (`render.indirect_filter_px`, 0–16;
    /// 0: not filtered). A biased estimate, consistent as the radius shrinks
    /// ([`crate::indirect_filter`]).
    pub indirect_filter_px: u32,
}

/// How bounce directions are drawn (`render.bounce_sampling`). Both give the same image in
/// expectation; they differ in noise and cost.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BounceSampling {
    /// From the BRDF alone.
    Brdf,
    /// From the BRDF mixed with the face's horizon region, where the body can be met
    /// ([`crate::geometry::horizon`]); the default.
    #[default]
    Horizon,
}

impl BounceSampling {
    /// The name written in scene files and sidecars.
    pub fn name(self) -> &'static str {
        match self {
            BounceSampling::Brdf => "brdf",
            BounceSampling::Horizon => "horizon",
        }
    }

    /// The setting called `name`, if any.
    pub fn from_name(name: &str) -> Option<BounceSampling> {
        [BounceSampling::Brdf, BounceSampling::Horizon]
            .into_iter()
            .find(|b| b.name() == name)
    }
}

impl Default for RenderSpec {
    /// 64 samples per pixel, 3 bounces.
    fn default() -> Self {
        RenderSpec {
            spp: 64,
            max_bounces: 3,
            target: None,
            centroid_target_px: None,
            bounce_sampling: BounceSampling::Horizon,
            indirect_fraction: 1.0,
            indirect_filter_px: 0,
        }
    }
}

impl RenderSpec {
    /// Whether the render samples adaptively: with either target, `spp` is a ceiling.
    pub fn is_adaptive(&self) -> bool {
        self.target.is_some() || self.centroid_target_px.is_some()
    }

    /// Checks both counts, both targets and the interreflection settings; on failure returns the offending key (relative to `[render]`) and
    /// the problem.
    pub fn validate(&self) -> Result<(), Invalid> {
        int_in("spp", self.spp, 1, 1 << 20)?;
        int_in("max_bounces", self.max_bounces, 1, 64)?;
        if let Some(t) = self.target
            && !(t.is_finite() && t > 0.0 && t < 1.0)
        {
            return bad(
                "target",
                format!("must be a relative error in (0, 1), got {t}"),
            );
        }
        if let Some(t) = self.centroid_target_px
            && !(t.is_finite() && t > 0.0)
        {
            return bad(
                "centroid_target_px",
                format!("must be a positive number of pixels, got {t}"),
            );
        }
        let q = self.indirect_fraction;
        if !(q.is_finite() && q > 0.0 && q <= 1.0) {
            return bad(
                "indirect_fraction",
                format!("must be a fraction of the samples in (0, 1], got {q}"),
            );
        }
        int_in("indirect_filter_px", self.indirect_filter_px, 0, 16)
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
