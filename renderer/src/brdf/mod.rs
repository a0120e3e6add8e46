//! Reflectance models (CONVENTIONS §3), one file per model behind the [`Brdf`] trait.
//!
//! Every model works in a local shading frame whose `z` axis is the surface normal; directions
//! point away from the surface (`wo` toward the viewer or the previous vertex, `wi` toward the
//! light). Adding a model is one new file plus one arm in [`BrdfSpec::build`].

pub mod lambert;
pub mod lommel_seeliger;
pub mod mcewen;
pub mod principled;

use std::f32::consts::{FRAC_1_PI, PI};

use glam::{Vec2, Vec3A};
use serde::{Deserialize, Serialize};

pub use lambert::Lambert;
pub use lommel_seeliger::LommelSeeliger;
pub use mcewen::McEwen;
pub use principled::Principled;

/// A reciprocal BRDF with importance sampling.
pub trait Brdf: Send + Sync {
    /// The BRDF value `f_r(wo, wi)` (1/sr), both directions in the local frame with `z > 0`.
    fn eval(&self, wo: Vec3A, wi: Vec3A) -> f32;

    /// Density (per solid angle) with which [`Brdf::sample`] returns `wi`.
    fn pdf(&self, _wo: Vec3A, wi: Vec3A) -> f32 {
        cosine_hemisphere_pdf(wi)
    }

    /// Draws `wi` for `wo` from two uniform numbers; `None` when the draw falls below the
    /// horizon. The default is cosine-weighted sampling, a good match for diffuse models.
    fn sample(&self, _wo: Vec3A, u: Vec2) -> Option<Vec3A> {
        Some(cosine_hemisphere(u))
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
        /// Dielectric specular level in [0, 1] (`F0 = 0.08·specular`).
        #[serde(default = "half")]
        specular: f64,
    },
    /// Lunar-Lambert in GIANT's form, `β = exp(−α/60°)`.
    Mcewen {
        /// Albedo ρ in [0, 1].
        albedo: f64,
    },
}

fn half() -> f64 {
    0.5
}

impl BrdfSpec {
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
        }
    }

    /// The model's name as written in scenes and sidecars.
    pub fn model_name(&self) -> &'static str {
        match self {
            BrdfSpec::Lambert { .. } => "lambert",
            BrdfSpec::LommelSeeliger { .. } => "lommel_seeliger",
            BrdfSpec::Principled { .. } => "principled",
            BrdfSpec::Mcewen { .. } => "mcewen",
        }
    }

    /// Builds the model.
    pub fn build(&self) -> Box<dyn Brdf> {
        match *self {
            BrdfSpec::Lambert { albedo } => Box::new(Lambert::new(albedo as f32)),
            BrdfSpec::LommelSeeliger { albedo } => Box::new(LommelSeeliger::new(albedo as f32)),
            BrdfSpec::Mcewen { albedo } => Box::new(McEwen::new(albedo as f32)),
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

/// Cosine-weighted direction on the upper hemisphere (Malley's method, concentric disc map).
#[inline]
pub fn cosine_hemisphere(u: Vec2) -> Vec3A {
    let d = concentric_disc(u);
    let z = (1.0 - d.length_squared()).max(0.0).sqrt();
    Vec3A::new(d.x, d.y, z)
}

/// Density of [`cosine_hemisphere`].
#[inline]
pub fn cosine_hemisphere_pdf(wi: Vec3A) -> f32 {
    wi.z.max(0.0) * FRAC_1_PI
}

/// Shirley–Chiu concentric map of the unit square onto the unit disc.
#[inline]
pub fn concentric_disc(u: Vec2) -> Vec2 {
    let o = 2.0 * u - Vec2::ONE;
    if o.x == 0.0 && o.y == 0.0 {
        return Vec2::ZERO;
    }
    let (r, theta) = if o.x.abs() > o.y.abs() {
        (o.x, PI / 4.0 * (o.y / o.x))
    } else {
        (o.y, PI / 2.0 - PI / 4.0 * (o.x / o.y))
    };
    Vec2::new(r * theta.cos(), r * theta.sin())
}

/// An orthonormal frame around a unit normal (Duff et al. 2017, branchless).
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    /// Tangent.
    pub s: Vec3A,
    /// Bitangent.
    pub t: Vec3A,
    /// Normal.
    pub n: Vec3A,
}

impl Frame {
    /// The frame whose `z` is `n`.
    #[inline]
    pub fn new(n: Vec3A) -> Frame {
        let sign = 1.0f32.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        Frame {
            s: Vec3A::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
            t: Vec3A::new(b, sign + n.y * n.y * a, -n.y),
            n,
        }
    }

    /// World → local.
    #[inline]
    pub fn to_local(&self, v: Vec3A) -> Vec3A {
        Vec3A::new(v.dot(self.s), v.dot(self.t), v.dot(self.n))
    }

    /// Local → world.
    #[inline]
    pub fn to_world(&self, v: Vec3A) -> Vec3A {
        v.x * self.s + v.y * self.t + v.z * self.n
    }
}

#[cfg(test)]
mod tests;
