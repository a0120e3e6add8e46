//! Reflectance models (docs/conventions.md §3), one file per model behind the [`Brdf`] trait.
//!
//! Every model works in a local shading frame whose `z` axis is the surface normal; directions
//! point away from the surface (`wo` toward the viewer or the previous vertex, `wi` toward the
//! light). Adding a model is one new file plus one arm in [`BrdfSpec::build`].
//!
//! Each model owns its hemisphere test: `f_r = 0` unless `wo.z > 0` and `wi.z > 0`, and
//! [`Brdf::sample`] returns `None` below the horizon. A sample carries everything the path
//! tracer needs ([`BrdfSample`], as pbrt-v4's `BSDFSample`), so a bounce costs one evaluation
//! of the model; [`Brdf::eval`] and [`Brdf::pdf`] remain for next-event estimation and tests.
//! The warps the models sample with are in [`crate::sampling`].
//!
//! Hapke's model ([`hapke`]) extends docs/conventions.md §3: planetary photometry gives it as the
//! bidirectional reflectance `r` (radiance per unit irradiance normal to the beam), which is
//! `f_r·μ0` in the convention's terms, so the model implements `f_r = r/μ0`; its `w` is the
//! single-scattering albedo `ϖ` of Lommel–Seeliger, to which it reduces (times `H(μ0) H(μ)`)
//! without opposition surges, roughness or anisotropy.

pub mod hapke;
pub mod lambert;
pub mod lommel_seeliger;
pub mod mcewen;
pub mod principled;

use glam::{Vec2, Vec3A};
use serde::{Deserialize, Serialize};

pub use hapke::{Hapke, HapkePreset, HapkeSpec};
pub use lambert::Lambert;
pub use lommel_seeliger::LommelSeeliger;
pub use mcewen::McEwen;
pub use principled::Principled;

use crate::sampling::{cosine_hemisphere, cosine_hemisphere_pdf};

/// A direction drawn by [`Brdf::sample`], with the model's value and density there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BrdfSample {
    /// The sampled direction toward the light, local frame, `wi.z > 0`.
    pub wi: Vec3A,
    /// `f_r(wo, wi)` (1/sr), the same number [`Brdf::eval`] returns.
    pub value: f32,
    /// Density per solid angle of `wi`, the same number [`Brdf::pdf`] returns; `> 0`.
    pub pdf: f32,
    /// The Monte Carlo weight `f_r · cos θi / pdf` a path's throughput is multiplied by.
    pub weight: f32,
}

impl BrdfSample {
    /// A sample of `wi` with value `value` and density `pdf`; `None` when `wi` is at or below
    /// the horizon or the density is not positive (a direction that cannot be weighted).
    #[inline]
    pub fn new(wi: Vec3A, value: f32, pdf: f32) -> Option<BrdfSample> {
        (wi.z > 0.0 && pdf > 0.0).then(|| BrdfSample {
            wi,
            value,
            pdf,
            weight: value * wi.z / pdf,
        })
    }
}

/// A reciprocal BRDF with importance sampling.
pub trait Brdf: Send + Sync {
    /// The BRDF value `f_r(wo, wi)` (1/sr), directions in the local frame; 0 unless both
    /// `wo.z > 0` and `wi.z > 0`.
    fn eval(&self, wo: Vec3A, wi: Vec3A) -> f32;

    /// Density (per solid angle) with which [`Brdf::sample`] returns `wi`; 0 when `wo` is below
    /// the horizon (nothing is sampled there). The default is that of cosine sampling.
    fn pdf(&self, wo: Vec3A, wi: Vec3A) -> f32 {
        if wo.z <= 0.0 {
            return 0.0;
        }
        cosine_hemisphere_pdf(wi)
    }

    /// `(f_r(wo, wi), pdf(wo, wi))` together: what weighting a direction drawn by another
    /// strategy needs (the integrator's horizon mixture). Models whose value and
    /// density share terms compute them once.
    fn eval_pdf(&self, wo: Vec3A, wi: Vec3A) -> (f32, f32) {
        (self.eval(wo, wi), self.pdf(wo, wi))
    }

    /// Draws `wi` for `wo` from two uniform numbers, with `f_r` and the density there; `None`
    /// when `wo` is below the horizon or the draw falls below it. The default is cosine-weighted
    /// sampling, a good match for diffuse models.
    fn sample(&self, wo: Vec3A, u: Vec2) -> Option<BrdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let wi = cosine_hemisphere(u);
        BrdfSample::new(wi, self.eval(wo, wi), cosine_hemisphere_pdf(wi))
    }
}

/// The reflectance model of a scene (`body.brdf`), as written in TOML.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
pub enum BrdfSpec {
    /// `f_r = ρ/π`.
    Lambert {
        /// Albedo ρ in [0, 1].
        albedo: f64,
    },
    /// `f_r = ϖ / (4π (μ0 + μ))`.
    LommelSeeliger {
        /// Single-scattering albedo ϖ in [0, 1].
        albedo: f64,
    },
    /// The Disney/Burley principled BRDF (diffuse with retro-reflection, GGX specular).
    Principled {
        /// Base colour (grey level) in [0, 1].
        base_color: f64,
        /// Perceptual roughness in [0, 1] (GGX α = roughness²).
        #[serde(default = "half")]
        roughness: f64,
        /// Metallic blend in [0, 1].
        #[serde(default)]
        metallic: f64,
        /// Dielectric specular level in [0, 1]: `F0 = 0.08·specular`, `η = (1 + √F0)/(1 − √F0)`.
        #[serde(default = "half")]
        specular: f64,
    },
    /// Lunar-Lambert in GIANT's form, `β = exp(−α/60°)`.
    Mcewen {
        /// Albedo ρ in [0, 1].
        albedo: f64,
    },
    /// Hapke (2012): IMSA with H-functions, two-term Henyey–Greenstein, shadow-hiding and
    /// coherent-backscatter opposition effects, macroscopic roughness, porosity factor; a
    /// named `preset` or explicit keys (`w`, `b`, `c`, `B0`, `h`, `Bc0`, `hc`,
    /// `theta_bar_deg`, `K`). See [`hapke`].
    Hapke(HapkeSpec),
}

fn half() -> f64 {
    0.5
}

impl BrdfSpec {
    /// The principled BRDF of a dielectric (`metallic = 0`) at the scene file's default
    /// specular level (0.5): what a rocky surface is given when only its colour and roughness
    /// are chosen.
    pub fn principled_dielectric(base_color: f64, roughness: f64) -> BrdfSpec {
        BrdfSpec::Principled {
            base_color,
            roughness,
            metallic: 0.0,
            specular: half(),
        }
    }

    /// Checks every parameter; on failure returns the offending key and the problem.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let unit = |key: &str, x: f64| -> Result<(), (String, String)> {
            if x.is_finite() && (0.0..=1.0).contains(&x) {
                Ok(())
            } else {
                Err((key.to_string(), format!("must be in [0, 1], got {x}")))
            }
        };
        match *self {
            BrdfSpec::Lambert { albedo }
            | BrdfSpec::LommelSeeliger { albedo }
            | BrdfSpec::Mcewen { albedo } => unit("albedo", albedo),
            BrdfSpec::Principled {
                base_color,
                roughness,
                metallic,
                specular,
            } => {
                unit("base_color", base_color)?;
                unit("roughness", roughness)?;
                unit("metallic", metallic)?;
                unit("specular", specular)
            }
            BrdfSpec::Hapke(ref h) => h.validate(),
        }
    }

    /// The model's name as written in scenes and sidecars.
    pub fn model_name(&self) -> &'static str {
        match self {
            BrdfSpec::Lambert { .. } => "lambert",
            BrdfSpec::LommelSeeliger { .. } => "lommel_seeliger",
            BrdfSpec::Principled { .. } => "principled",
            BrdfSpec::Mcewen { .. } => "mcewen",
            BrdfSpec::Hapke(_) => "hapke",
        }
    }

    /// Builds the model.
    pub fn build(&self) -> Box<dyn Brdf> {
        match *self {
            BrdfSpec::Lambert { albedo } => Box::new(Lambert::new(albedo as f32)),
            BrdfSpec::LommelSeeliger { albedo } => Box::new(LommelSeeliger::new(albedo as f32)),
            BrdfSpec::Mcewen { albedo } => Box::new(McEwen::new(albedo as f32)),
            BrdfSpec::Hapke(ref h) => Box::new(Hapke::new(h)),
            BrdfSpec::Principled {
                base_color,
                roughness,
                metallic,
                specular,
            } => Box::new(Principled::new(
                base_color as f32,
                roughness as f32,
                metallic as f32,
                specular as f32,
            )),
        }
    }
}

#[cfg(test)]
mod tests;
