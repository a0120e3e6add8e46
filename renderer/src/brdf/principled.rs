//! The Disney/Burley principled BRDF (Burley 2012, "Physically-Based Shading at Disney"), in
//! the form of Blender's Principled BSDF up to 3.x and Mitsuba 3's `principled` plugin, without
//! the sheen, clearcoat and transmission lobes:
//!
//! - diffuse: `(1 − metallic)·(c/π)·(1 + (F_D90 − 1)(1 − μ0)^5)(1 + (F_D90 − 1)(1 − μ)^5)`,
//!   `F_D90 = 0.5 + 2·roughness·(ωi·h)²` (includes the retro-reflection lobe);
//! - specular: GGX `D`, separable Smith masking `G = G1(ωi)·G1(ωo)`:
//!   `f = D·G·F / (4 μ0 μ)`, `α = max(roughness², 10⁻³)`, with the Fresnel term of both
//!   references (docs/conventions.md §3; Mitsuba's `principled_fresnel` with no specular tint, Cycles'
//!   Principled v1 up to the metallic blend):
//!   `F = (1 − metallic)·F_d(ωi·h, η) + metallic·(c + (1 − c)(1 − ωi·h)^5)`,
//!   the exact unpolarised dielectric term `F_d` for the dielectric part and Schlick's
//!   approximation toward the base colour for the metallic part. With `F0 = 0.08·specular`,
//!   `η = (1 + √F0)/(1 − √F0)` (1.5 at the default 0.5), so `F_d(1, η) = F0`; and with
//!   `cos θt = √(1 − (1 − cos² θ)/η²)`,
//!   `F_d = ½[((cos θ − η cos θt)/(cos θ + η cos θt))² + ((cos θt − η cos θ)/(cos θt + η cos θ))²]`
//!   (0 for η = 1, i.e. `specular = 0`).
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
    /// Relative index of refraction of the dielectric part, from `specular`.
    eta: f32,
    /// `1/η²`, for the refracted cosine of [`fresnel_dielectric`].
    inv_eta2: f32,
    alpha: f32,
    /// `α²`.
    alpha2: f32,
    /// The diffuse lobe's `(1 − metallic)·c/π`.
    diffuse_scale: f32,
    specular_probability: f32,
}

/// The terms of one (ωo, ωi) pair that both the value and the density use.
struct HalfVector {
    /// `h = normalize(ωo + ωi)`.
    h: Vec3A,
    /// GGX `D(h)`.
    d: f32,
    /// Smith's `Λ` denominator of `ωo`, `μo + √(μo² + α²(1 − μo²))` ([`Principled::smith_denominator`]).
    smith_o: f32,
}

impl Principled {
    /// A principled surface; all parameters in [0, 1].
    pub fn new(base_color: f32, roughness: f32, metallic: f32, specular: f32) -> Self {
        let f0_dielectric = 0.08 * specular;
        let eta = (1.0 + f0_dielectric.sqrt()) / (1.0 - f0_dielectric.sqrt());
        // Share samples between the lobes roughly by their weight (the normal-incidence
        // reflectance of the specular lobe against the diffuse albedo), never starving either.
        let f0 = f0_dielectric * (1.0 - metallic) + base_color * metallic;
        let diffuse_weight = (1.0 - metallic) * base_color;
        let specular_weight = f0.max(0.02);
        let specular_probability =
            (specular_weight / (specular_weight + diffuse_weight)).clamp(0.1, 0.9);
        let alpha = (roughness * roughness).max(1e-3);
        Principled {
            base_color,
            roughness,
            metallic,
            eta,
            inv_eta2: 1.0 / (eta * eta),
            alpha,
            alpha2: alpha * alpha,
            diffuse_scale: (1.0 - metallic) * base_color * FRAC_1_PI,
            specular_probability,
        }
    }

    #[inline]
    fn ggx_d(&self, h: Vec3A) -> f32 {
        let a2 = self.alpha2;
        let c2 = h.z * h.z;
        let d = c2 * (a2 - 1.0) + 1.0;
        a2 / (PI * d * d)
    }

    /// `μ + √(μ² + α²(1 − μ²))` for `μ = cos θ > 0`: Smith's `G1 = 2μ / (that)`, the form
    /// `2 / (1 + √(1 + α² tan² θ))` multiplied through by `μ`, so that the `4 μ0 μ` of the
    /// specular lobe cancels: `G1(ωi) G1(ωo) / (4 μ0 μ) = 1 / (den(ωi) den(ωo))`.
    #[inline]
    fn smith_denominator(&self, mu: f32) -> f32 {
        let c2 = mu * mu;
        mu + (c2 + self.alpha2 * (1.0 - c2)).max(0.0).sqrt()
    }

    /// The shared terms; both directions above the horizon.
    #[inline]
    fn half_vector(&self, wo: Vec3A, wi: Vec3A) -> HalfVector {
        let h = (wo + wi).normalize();
        HalfVector {
            h,
            d: self.ggx_d(h),
            smith_o: self.smith_denominator(wo.z),
        }
    }

    /// `f_r` from the shared terms; both directions above the horizon.
    #[inline]
    fn value(&self, wo: Vec3A, wi: Vec3A, m: &HalfVector) -> f32 {
        let cos_d = wi.dot(m.h);
        let fl = schlick_weight(wi.z);
        let fv = schlick_weight(wo.z);
        let fd90 = 0.5 + 2.0 * self.roughness * cos_d * cos_d;
        let diffuse = self.diffuse_scale * (1.0 + (fd90 - 1.0) * fl) * (1.0 + (fd90 - 1.0) * fv);
        let c = self.base_color;
        let fresnel = (1.0 - self.metallic) * fresnel_dielectric(cos_d, self.eta, self.inv_eta2)
            + self.metallic * (c + (1.0 - c) * schlick_weight(cos_d));
        // D·G1(ωi)·G1(ωo)·F / (4 μ0 μ), the cosines cancelled (`smith_denominator`).
        let specular = m.d * fresnel / (self.smith_denominator(wi.z) * m.smith_o);
        diffuse + specular
    }

    /// The sampling density from the shared terms; both directions above the horizon.
    #[inline]
    fn density(&self, wi: Vec3A, m: &HalfVector) -> f32 {
        let p = self.specular_probability;
        // G1(ωo)·D / (4 μ) with G1(ωo) = 2μ / den(ωo).
        let specular = m.d / (2.0 * m.smith_o);
        p * specular + (1.0 - p) * cosine_hemisphere_pdf(wi)
    }
}

#[inline]
fn schlick_weight(c: f32) -> f32 {
    let m = (1.0 - c).clamp(0.0, 1.0);
    let m2 = m * m;
    m2 * m2 * m
}

/// The unpolarised Fresnel reflectance of a dielectric of relative index `eta ≥ 1`
/// (`inv_eta2 = 1/η²`) for light arriving from outside at `cos θ = cos_i ∈ [0, 1]` (formula in
/// the module doc; the two ratios over one division).
#[inline]
fn fresnel_dielectric(cos_i: f32, eta: f32, inv_eta2: f32) -> f32 {
    if eta == 1.0 {
        return 0.0;
    }
    let cos_i = cos_i.clamp(0.0, 1.0);
    let cos_t = (1.0 - (1.0 - cos_i * cos_i) * inv_eta2).max(0.0).sqrt();
    let (n_s, d_s) = (cos_i - eta * cos_t, cos_i + eta * cos_t);
    let (n_p, d_p) = (cos_t - eta * cos_i, cos_t + eta * cos_i);
    let (ds2, dp2) = (d_s * d_s, d_p * d_p);
    0.5 * (n_s * n_s * dp2 + n_p * n_p * ds2) / (ds2 * dp2)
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
        self.density(wi, &self.half_vector(wo, wi))
    }

    fn eval_pdf(&self, wo: Vec3A, wi: Vec3A) -> (f32, f32) {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return (0.0, 0.0);
        }
        let m = self.half_vector(wo, wi);
        (self.value(wo, wi, &m), self.density(wi, &m))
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
        BrdfSample::new(wi, self.value(wo, wi, &m), self.density(wi, &m))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specular_lobe_is_the_textbook_smith_ggx_form() {
        // D·G1(ωi)·G1(ωo)·F/(4 μ0 μ) with G1 = 2/(1 + √(1 + α² tan² θ)), against the value with
        // the cosines cancelled; and the density's G1(ωo)·D/(4 μ).
        for &(roughness, metallic) in &[(0.5f32, 0.0f32), (0.1, 0.0), (0.9, 0.3), (0.3, 1.0)] {
            let p = Principled::new(0.8, roughness, metallic, 0.5);
            let g1 = |w: Vec3A| {
                let tan2 = (1.0 - w.z * w.z) / (w.z * w.z);
                2.0 / (1.0 + (1.0 + p.alpha2 * tan2).sqrt())
            };
            let dir = |theta: f32, phi: f32| {
                Vec3A::new(
                    theta.sin() * phi.cos(),
                    theta.sin() * phi.sin(),
                    theta.cos(),
                )
            };
            for (wo, wi) in [
                (dir(0.2, 0.0), dir(0.4, 2.0)),
                (dir(1.2, 1.0), dir(1.3, 4.0)),
                (dir(0.7, 0.5), dir(0.7, 0.5 + PI)),
                (dir(1.5, 0.0), dir(0.05, 3.0)),
            ] {
                let m = p.half_vector(wo, wi);
                let cos_d = wi.dot(m.h);
                let c = p.base_color;
                let fresnel = (1.0 - metallic) * fresnel_dielectric(cos_d, p.eta, p.inv_eta2)
                    + metallic * (c + (1.0 - c) * schlick_weight(cos_d));
                let textbook = m.d * g1(wi) * g1(wo) * fresnel / (4.0 * wi.z * wo.z);
                let fd90 = 0.5 + 2.0 * roughness * cos_d * cos_d;
                let diffuse = (1.0 - metallic)
                    * c
                    * FRAC_1_PI
                    * (1.0 + (fd90 - 1.0) * schlick_weight(wi.z))
                    * (1.0 + (fd90 - 1.0) * schlick_weight(wo.z));
                let value = p.value(wo, wi, &m);
                assert!(
                    (value - diffuse - textbook).abs() <= 1e-5 * value.max(1.0),
                    "{roughness} {metallic}: {value} vs {}",
                    diffuse + textbook
                );
                let ps = p.specular_probability;
                let density = ps * g1(wo) * m.d / (4.0 * wo.z) + (1.0 - ps) * wi.z * FRAC_1_PI;
                let ours = p.density(wi, &m);
                assert!(
                    (ours - density).abs() <= 1e-5 * density.max(1.0),
                    "{ours} vs {density}"
                );
                assert_eq!(p.eval_pdf(wo, wi), (p.eval(wo, wi), p.pdf(wo, wi)));
            }
        }
    }

    #[test]
    fn dielectric_fresnel_has_its_known_values() {
        // η = 1.5 at the default specular 0.5: F(1) = 0.04, F(0) = 1, and at 60° incidence
        // F = 0.0892 (s: 0.1766, p: 0.0018, from Snell and Fresnel's equations).
        let p = Principled::new(0.5, 0.5, 0.0, 0.5);
        assert!((p.eta - 1.5).abs() < 1e-5, "{}", p.eta);
        assert!((fresnel_dielectric(1.0, 1.5, 1.0 / 2.25) - 0.04).abs() < 1e-6);
        assert!((fresnel_dielectric(0.0, 1.5, 1.0 / 2.25) - 1.0).abs() < 1e-6);
        let cos_t = (1.0f32 - 0.75 / 2.25).sqrt();
        let rs = ((0.5 - 1.5 * cos_t) / (0.5 + 1.5 * cos_t)).powi(2);
        let rp = ((cos_t - 0.75) / (cos_t + 0.75)).powi(2);
        assert!((rs - 0.1766).abs() < 1e-4 && (rp - 0.0018).abs() < 1e-4);
        assert!((fresnel_dielectric(0.5, 1.5, 1.0 / 2.25) - 0.0892).abs() < 1e-4);
        assert!((fresnel_dielectric(0.5, 1.5, 1.0 / 2.25) - 0.5 * (rs + rp)).abs() < 1e-6);
        // F0 = 0.08·specular at normal incidence for every specular level; 0 when index matched.
        for &spec in &[0.1f32, 0.5, 1.0] {
            let p = Principled::new(0.5, 0.5, 0.0, spec);
            assert!((fresnel_dielectric(1.0, p.eta, p.inv_eta2) - 0.08 * spec).abs() < 1e-6);
        }
        assert_eq!(Principled::new(0.5, 0.5, 0.0, 0.0).eta, 1.0);
        assert_eq!(fresnel_dielectric(0.3, 1.0, 1.0), 0.0);
        // Monotone from F0 to 1 toward grazing.
        let mut last = 0.0;
        for k in 0..=100 {
            let f = fresnel_dielectric(1.0 - k as f32 / 100.0, 1.5, 1.0 / 2.25);
            assert!(f >= last - 1e-7, "not monotone at {k}");
            last = f;
        }
    }
}
