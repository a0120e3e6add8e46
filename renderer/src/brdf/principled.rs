//! The Disney/Burley principled BRDF (Burley 2012, "Physically-Based Shading at Disney"), in
//! the form of Blender's Principled BSDF up to 3.x and Mitsuba 3's `principled` plugin, without
//! the sheen, clearcoat and transmission lobes:
//!
//! - diffuse: `(1 − metallic)·(c/π)·(1 + (F_D90 − 1)(1 − μ0)^5)(1 + (F_D90 − 1)(1 − μ)^5)`,
//!   `F_D90 = 0.5 + 2·roughness·(ωi·h)²` (includes the retro-reflection lobe);
//! - specular: GGX `D`, separable Smith masking `G = G1(ωi)·G1(ωo)`, Schlick Fresnel with
//!   `F0 = lerp(0.08·specular, c, metallic)`: `f = D·G·F / (4 μ0 μ)`, `α = roughness²`.
//!
//! Sampling mixes cosine-weighted directions (diffuse) with GGX visible-normal sampling
//! (Heitz 2018, [`crate::sampling::ggx_visible_normal`]) for the specular lobe, choosing the
//! specular lobe with probability `P_s`:
//! `pdf(ωi) = P_s·G1(ωo)·D(h) / (4 μ) + (1 − P_s)·μ0/π`, `h = normalize(ωo + ωi)`.

use std::f32::consts::{FRAC_1_PI, PI};

use glam::{Vec2, Vec3A};

use super::{Brdf, BrdfSample};
use crate::sampling::{cosine_hemisphere, cosine_hemisphere_pdf, ggx_visible_normal};

/// Principled (Disney) BRDF, grey-level.
#[derive(Clone, Copy, Debug)]
pub struct Principled {
    base_color: f32,
    roughness: f32,
    metallic: f32,
    f0: f32,
    alpha: f32,
    specular_probability: f32,
}

/// The terms of one (ωo, ωi) pair that both the value and the density use.
struct HalfVector {
    /// `h = normalize(ωo + ωi)`.
    h: Vec3A,
    /// GGX `D(h)`.
    d: f32,
    /// Smith `G1(ωo)`.
    g1_o: f32,
}

impl Principled {
    /// A principled surface; all parameters in [0, 1].
    pub fn new(base_color: f32, roughness: f32, metallic: f32, specular: f32) -> Self {
        let f0 = (0.08 * specular) * (1.0 - metallic) + base_color * metallic;
        // Share samples between the lobes roughly by their weight, never starving either.
        let diffuse_weight = (1.0 - metallic) * base_color;
        let specular_weight = f0.max(0.02);
        let specular_probability =
            (specular_weight / (specular_weight + diffuse_weight)).clamp(0.1, 0.9);
        Principled {
            base_color,
            roughness,
            metallic,
            f0,
            alpha: (roughness * roughness).max(1e-3),
            specular_probability,
        }
    }

    #[inline]
    fn ggx_d(&self, h: Vec3A) -> f32 {
        let a2 = self.alpha * self.alpha;
        let c2 = h.z * h.z;
        let d = c2 * (a2 - 1.0) + 1.0;
        a2 / (PI * d * d)
    }

    #[inline]
    fn smith_g1(&self, w: Vec3A) -> f32 {
        let c2 = w.z * w.z;
        if c2 <= 0.0 {
            return 0.0;
        }
        let tan2 = (1.0 - c2).max(0.0) / c2;
        2.0 / (1.0 + (1.0 + self.alpha * self.alpha * tan2).sqrt())
    }

    /// The shared terms; both directions above the horizon.
    #[inline]
    fn half_vector(&self, wo: Vec3A, wi: Vec3A) -> HalfVector {
        let h = (wo + wi).normalize();
        HalfVector {
            h,
            d: self.ggx_d(h),
            g1_o: self.smith_g1(wo),
        }
    }

    /// `f_r` from the shared terms; both directions above the horizon.
    #[inline]
    fn value(&self, wo: Vec3A, wi: Vec3A, m: &HalfVector) -> f32 {
        let cos_d = wi.dot(m.h);
        let fl = schlick_weight(wi.z);
        let fv = schlick_weight(wo.z);
        let fd90 = 0.5 + 2.0 * self.roughness * cos_d * cos_d;
        let diffuse = (1.0 - self.metallic)
            * self.base_color
            * FRAC_1_PI
            * (1.0 + (fd90 - 1.0) * fl)
            * (1.0 + (fd90 - 1.0) * fv);
        let fresnel = self.f0 + (1.0 - self.f0) * schlick_weight(cos_d);
        let specular = m.d * self.smith_g1(wi) * m.g1_o * fresnel / (4.0 * wi.z * wo.z);
        diffuse + specular
    }

    /// The sampling density from the shared terms; both directions above the horizon.
    #[inline]
    fn density(&self, wo: Vec3A, wi: Vec3A, m: &HalfVector) -> f32 {
        let p = self.specular_probability;
        let specular = m.g1_o * m.d / (4.0 * wo.z);
        p * specular + (1.0 - p) * cosine_hemisphere_pdf(wi)
    }
}

#[inline]
fn schlick_weight(c: f32) -> f32 {
    let m = (1.0 - c).clamp(0.0, 1.0);
    let m2 = m * m;
    m2 * m2 * m
}

impl Brdf for Principled {
    fn eval(&self, wo: Vec3A, wi: Vec3A) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        self.value(wo, wi, &self.half_vector(wo, wi))
    }

    fn pdf(&self, wo: Vec3A, wi: Vec3A) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        self.density(wo, wi, &self.half_vector(wo, wi))
    }

    fn sample(&self, wo: Vec3A, u: Vec2) -> Option<BrdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let p = self.specular_probability;
        let wi = if u.x < p {
            let h = ggx_visible_normal(wo, self.alpha, Vec2::new(u.x / p, u.y));
            2.0 * wo.dot(h) * h - wo
        } else {
            cosine_hemisphere(Vec2::new((u.x - p) / (1.0 - p), u.y))
        };
        if wi.z <= 0.0 {
            return None;
        }
        let m = self.half_vector(wo, wi);
        BrdfSample::new(wi, self.value(wo, wi, &m), self.density(wo, wi, &m))
    }
}
