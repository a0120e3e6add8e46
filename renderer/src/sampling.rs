//! Sample generation and the warps that turn uniform numbers into directions (pbrt-v4's
//! `util/sampling.h`).
//!
//! Every number is a pure function of (scene seed, pixel, sample index, dimension), so an image
//! does not depend on scheduling or thread count. Sample pairs are the first two dimensions of
//! the Sobol sequence, Owen-scrambled per pixel and per dimension pair with Burley's hash
//! ("Practical Hash-based Owen Scrambling", JCGT 9(4), 2020; an independent pattern per pixel
//! and dimension pair is pbrt's "padded" construction). Every prefix of `2ᵐ` points is a
//! (0, m, 2)-net: one point in each of the `2ᵐ` cells of every elementary grid `2ᵃ × 2ᵐ⁻ᵃ`,
//! so a plain render of `2ᵐ` samples and each pass of an adaptive one (the `adaptive` module,
//! passes of doubling size continue the same sequence) are stratified alike. (Kensler's
//! correlated multi-jittered patterns, used before for plain renders, are as well stratified
//! but cost ~60 ns a pair to draw: a quarter of a direct-light render.)
//!
//! Warps, each a map of `u ∈ [0, 1)²` with its density (directions in a local frame whose `z`
//! is the axis, see [`Frame`]):
//!
//! - [`concentric_disc`]: Shirley–Chiu, `o = 2u − 1`; for `|o_x| > |o_y|`, `r = o_x`,
//!   `φ = (π/4)·o_y/o_x`, else `r = o_y`, `φ = π/2 − (π/4)·o_x/o_y`; `p = r(cos φ, sin φ)`,
//!   uniform on the unit disc (density `1/π` per area) with low distortion of strata.
//! - [`cosine_hemisphere`]: Malley's method, the disc point lifted to `z = √(1 − x² − y²)`;
//!   `pdf(ω) = cos θ / π`.
//! - [`uniform_cone`]: uniform in the cone `θ ≤ θmax` about `z`,
//!   `cos θ = 1 − u_x·(1 − cos θmax)`, `φ = 2π u_y`; `pdf = 1 / (2π (1 − cos θmax))`.
//! - [`ggx_visible_normal`]: Heitz 2018, "Sampling the GGX Distribution of Visible Normals":
//!   stretch `wo` by `α` to the hemisphere configuration `v = normalize(α wo_x, α wo_y, wo_z)`,
//!   sample the projected half-disc in the frame `(t1, t2, v)` with
//!   `r = √u_x`, `φ = 2π u_y`, `p1 = r cos φ`, `p2 = lerp(√(1 − p1²), r sin φ, (1 + v_z)/2)`,
//!   lift to `n_h = p1 t1 + p2 t2 + √(1 − p1² − p2²) v` and unstretch
//!   `m = normalize(α n_h,x, α n_h,y, n_h,z)`. The density of `m` is the visible-normal
//!   distribution `D_wo(m) = G1(wo)·max(0, wo·m)·D(m) / wo_z` (GGX `D`, Smith `G1`).

use std::f32::consts::{FRAC_1_PI, PI};

use glam::{Vec2, Vec3A};

/// SplitMix64's increment, `γ = 2⁶⁴/φ` (the golden ratio), rounded to odd.
pub const SPLITMIX64_GAMMA: u64 = 0x9e37_79b9_7f4a_7c15;

/// The SplitMix64 finaliser alone: a bijective 64-bit hash (Stafford's "Mix13" variant),
/// `z ← (z ⊕ z≫30)·c1; z ← (z ⊕ z≫27)·c2; z ⊕ z≫31`. The geometry's noise hashes with it.
#[inline]
pub fn splitmix64_finalise(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// One SplitMix64 step from state `z`: adds the increment [`SPLITMIX64_GAMMA`], then
/// [`splitmix64_finalise`]s. The pixel sampler derives its independent streams with it.
#[inline]
pub fn splitmix64_step(z: u64) -> u64 {
    splitmix64_finalise(z.wrapping_add(SPLITMIX64_GAMMA))
}

/// Hashes a seed and a list of integers into one 64-bit value by [`splitmix64_step`]s.
#[inline]
pub fn hash(seed: u64, parts: &[u64]) -> u64 {
    parts
        .iter()
        .fold(splitmix64_step(seed), |h, &p| splitmix64_step(h ^ p))
}

/// The sampler for one pixel: sample `index` in each dimension pair.
#[derive(Clone, Copy, Debug)]
pub struct PixelSampler {
    seed: u64,
}

impl PixelSampler {
    /// The sampler of pixel (`col`, `row`) of a scene seeded with `scene_seed`: sample `index`
    /// is point `index` of an Owen-scrambled Sobol (0, 2)-sequence per dimension pair, with no
    /// fixed count, so the first `n` samples are stratified for every `n = 2ᵐ`.
    #[inline]
    pub fn new(scene_seed: u64, col: u32, row: u32) -> Self {
        PixelSampler {
            seed: hash(scene_seed, &[((row as u64) << 32) | col as u64]),
        }
    }

    /// Sample `index`'s point in `[0, 1)²` for dimension pair `dim`.
    #[inline]
    pub fn get_2d(&self, index: u32, dim: u32) -> Vec2 {
        owen_sobol_2d(index, hash(self.seed, &[dim as u64]))
    }

    /// A uniform number in `[0, 1)` for sample `index`, dimension `dim` (not stratified).
    #[inline]
    pub fn get_1d(&self, index: u32, dim: u32) -> f32 {
        let h = hash(self.seed, &[0x5eed_0000_0000 | dim as u64, index as u64]);
        (h >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }
}

/// Point `index` of the first two Sobol dimensions, each Owen-scrambled with its half of `seed`.
#[inline]
pub fn owen_sobol_2d(index: u32, seed: u64) -> Vec2 {
    let x = nested_uniform_scramble(index.reverse_bits(), seed as u32);
    let y = nested_uniform_scramble(sobol_second_dimension(index), (seed >> 32) as u32);
    Vec2::new(unit_float(x), unit_float(y))
}

/// The Sobol sequence's second dimension: direction numbers `v₀ = 2³¹`, `vₖ = vₖ₋₁ ⊕ vₖ₋₁≫1`.
#[inline]
fn sobol_second_dimension(mut index: u32) -> u32 {
    let mut v = 1u32 << 31;
    let mut x = 0;
    while index != 0 {
        if index & 1 != 0 {
            x ^= v;
        }
        index >>= 1;
        v ^= v >> 1;
    }
    x
}

/// Burley's nested uniform (Owen) scramble of a 32-bit fixed-point number: the Laine–Karras
/// hash applied to its reversed bits, so that every bit is flipped depending only on the bits
/// above it.
#[inline]
fn nested_uniform_scramble(x: u32, seed: u32) -> u32 {
    let mut v = x.reverse_bits();
    v = v.wrapping_add(seed);
    v ^= v.wrapping_mul(0x6c50_b47c);
    v ^= v.wrapping_mul(0xb82f_1e52);
    v ^= v.wrapping_mul(0xc7af_e638);
    v ^= v.wrapping_mul(0x8d22_f6e6);
    v.reverse_bits()
}

/// The top 24 bits of a 32-bit fixed-point number as a float in `[0, 1)`.
#[inline]
fn unit_float(x: u32) -> f32 {
    (x >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
}

/// Shirley–Chiu concentric map of the unit square onto the unit disc (uniform by area).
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

/// Cosine-weighted direction on the upper hemisphere (Malley's method on the concentric disc):
/// density [`cosine_hemisphere_pdf`], `cos θ / π`.
#[inline]
pub fn cosine_hemisphere(u: Vec2) -> Vec3A {
    let d = concentric_disc(u);
    let z = (1.0 - d.length_squared()).max(0.0).sqrt();
    Vec3A::new(d.x, d.y, z)
}

/// Density (per solid angle) of [`cosine_hemisphere`]: `max(0, cos θ) / π`.
#[inline]
pub fn cosine_hemisphere_pdf(w: Vec3A) -> f32 {
    w.z.max(0.0) * FRAC_1_PI
}

/// A direction uniform in the cone of half-angle `θmax` about `+z`, given `1 − cos θmax` (passed
/// rather than `cos θmax` so that a small cone, such as the solar disc's 0.27°, keeps its
/// precision in `f32`): `cos θ = 1 − u_x·(1 − cos θmax)`, `φ = 2π u_y`. Density
/// [`uniform_cone_pdf`].
#[inline]
pub fn uniform_cone(u: Vec2, one_minus_cos_max: f32) -> Vec3A {
    let cos_t = 1.0 - u.x * one_minus_cos_max;
    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    Vec3A::new(sin_t * phi.cos(), sin_t * phi.sin(), cos_t)
}

/// Density (per solid angle) of [`uniform_cone`] inside the cone: `1 / (2π (1 − cos θmax))`.
#[inline]
pub fn uniform_cone_pdf(one_minus_cos_max: f32) -> f32 {
    1.0 / (2.0 * PI * one_minus_cos_max)
}

/// A GGX microfacet normal visible from `wo` (`wo.z > 0`), for isotropic roughness `alpha`
/// (Heitz 2018; formula in the module doc). Its density is `G1(wo)·max(0, wo·m)·D(m) / wo.z`.
#[inline]
pub fn ggx_visible_normal(wo: Vec3A, alpha: f32, u: Vec2) -> Vec3A {
    let a = alpha;
    let vh = Vec3A::new(a * wo.x, a * wo.y, wo.z).normalize();
    let lensq = vh.x * vh.x + vh.y * vh.y;
    let t1 = if lensq > 0.0 {
        Vec3A::new(-vh.y, vh.x, 0.0) / lensq.sqrt()
    } else {
        Vec3A::X
    };
    let t2 = vh.cross(t1);
    let r = u.x.sqrt();
    let phi = 2.0 * PI * u.y;
    let p1 = r * phi.cos();
    let s = 0.5 * (1.0 + vh.z);
    let p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * r * phi.sin();
    let nh = p1 * t1 + p2 * t2 + (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt() * vh;
    Vec3A::new(a * nh.x, a * nh.y, nh.z.max(1e-6)).normalize()
}

/// An orthonormal frame around a unit normal (Duff et al. 2017, "Building an Orthonormal Basis,
/// Revisited", branchless): with `σ = sign(n_z)`, `a = −1/(σ + n_z)`, `b = n_x n_y a`,
/// `s = (1 + σ n_x² a, σ b, −σ n_x)`, `t = (b, σ + n_y² a, −n_y)`.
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
mod tests {
    use super::*;

    #[test]
    fn splitmix64_matches_the_reference_sequence() {
        // Vigna's splitmix64.c from state 0: the first two outputs.
        assert_eq!(splitmix64_step(0), 0xe220_a839_7b1d_cdaf);
        assert_eq!(splitmix64_step(SPLITMIX64_GAMMA), 0x6e78_9e6a_a1b9_65f4);
        assert_eq!(splitmix64_finalise(SPLITMIX64_GAMMA), splitmix64_step(0));
    }

    #[test]
    fn every_power_of_two_prefix_of_a_pixels_sequence_is_a_net() {
        for seed in [1u64, 0xdead_beef_1234_5678, 42] {
            let sampler = PixelSampler::new(seed, 17, 3);
            for dim in [0, 1, 4] {
                for m in 0..=10u32 {
                    let n = 1u32 << m;
                    let points: Vec<Vec2> = (0..n).map(|i| sampler.get_2d(i, dim)).collect();
                    for a in 0..=m {
                        let (cols, rows) = (1u32 << a, 1u32 << (m - a));
                        let mut seen = vec![false; n as usize];
                        for p in &points {
                            assert!((0.0..1.0).contains(&p.x) && (0.0..1.0).contains(&p.y));
                            let cell =
                                (p.y * rows as f32) as u32 * cols + (p.x * cols as f32) as u32;
                            assert!(
                                !std::mem::replace(&mut seen[cell as usize], true),
                                "seed {seed} dim {dim}: two of the first {n} points in one {cols}×{rows} cell"
                            );
                        }
                    }
                }
            }
        }
        // Different pixels and dimension pairs get different scrambles.
        let a = PixelSampler::new(1, 0, 0).get_2d(0, 0);
        assert_ne!(a, PixelSampler::new(1, 1, 0).get_2d(0, 0));
        assert_ne!(a, PixelSampler::new(1, 0, 0).get_2d(0, 1));
    }

    #[test]
    fn samples_are_pure_functions_of_their_coordinates() {
        let a = PixelSampler::new(7, 3, 4);
        let b = PixelSampler::new(7, 3, 4);
        let c = PixelSampler::new(8, 3, 4);
        assert_eq!(a.get_2d(5, 2), b.get_2d(5, 2));
        assert_ne!(a.get_2d(5, 2), c.get_2d(5, 2));
        assert_ne!(a.get_2d(5, 2), a.get_2d(5, 3));
        let mean: f32 = (0..4096).map(|i| a.get_1d(i, 9)).sum::<f32>() / 4096.0;
        assert!((mean - 0.5).abs() < 0.02);
    }

    fn grid(n: u32) -> impl Iterator<Item = Vec2> {
        (0..n).map(move |k| owen_sobol_2d(k, splitmix64_step(99)))
    }

    #[test]
    fn concentric_disc_is_uniform_on_the_disc() {
        let n = 1 << 14;
        // Uniform by area: E[r²] = 1/2, and each quadrant holds a quarter of the points.
        let mut r2 = 0.0f64;
        let mut quadrant = [0u32; 4];
        for p in grid(n).map(concentric_disc) {
            assert!(p.length() <= 1.0 + 1e-6);
            r2 += p.length_squared() as f64;
            quadrant[(p.x >= 0.0) as usize + 2 * (p.y >= 0.0) as usize] += 1;
        }
        assert!((r2 / n as f64 - 0.5).abs() < 2e-3, "{}", r2 / n as f64);
        assert!(
            quadrant.iter().all(|&q| q.abs_diff(n / 4) < n / 200),
            "{quadrant:?}"
        );
    }

    #[test]
    fn cosine_hemisphere_has_its_moments() {
        // With pdf = cos θ/π: E[cos θ] = 2/3, E[cos² θ] = 1/2.
        let n = 1 << 14;
        let (mut m1, mut m2) = (0.0f64, 0.0f64);
        for w in grid(n).map(cosine_hemisphere) {
            assert!((w.length() - 1.0).abs() < 1e-5 && w.z >= 0.0);
            m1 += w.z as f64;
            m2 += (w.z * w.z) as f64;
        }
        assert!((m1 / n as f64 - 2.0 / 3.0).abs() < 2e-3);
        assert!((m2 / n as f64 - 0.5).abs() < 2e-3);
        assert!((cosine_hemisphere_pdf(Vec3A::Z) - FRAC_1_PI).abs() < 1e-7);
        assert_eq!(cosine_hemisphere_pdf(-Vec3A::Z), 0.0);
    }

    #[test]
    fn uniform_cone_stays_in_its_cone_uniformly() {
        for &one_minus_cos in &[1.0731e-5f32, 0.01, 1.0] {
            let n = 1 << 12;
            let mut mean = 0.0f64;
            for w in grid(n).map(|u| uniform_cone(u, one_minus_cos)) {
                assert!((w.length() - 1.0).abs() < 1e-5);
                assert!(1.0 - w.z <= one_minus_cos * (1.0 + 1e-3) + 1e-7);
                mean += (1.0 - w.z) as f64;
            }
            // Uniform in cos θ: E[1 − cos θ] = (1 − cos θmax)/2.
            let want = one_minus_cos as f64 / 2.0;
            assert!(
                (mean / n as f64 - want).abs() < 2e-3 * want + 1e-7,
                "{one_minus_cos}: {} vs {want}",
                mean / n as f64
            );
            // The density integrates to one over the cone: pdf · 2π(1 − cos θmax) = 1.
            let total = uniform_cone_pdf(one_minus_cos) * 2.0 * PI * one_minus_cos;
            assert!((total - 1.0).abs() < 1e-6);
        }
    }

    #[test]
    fn ggx_visible_normals_face_the_viewer_and_follow_ggx_at_normal_view() {
        // Seen from the normal, D_wo(m) = D(m)·m.z: the GGX distribution of slopes, whose CDF is
        // P(tan² θm ≤ α² ξ / (1 − ξ)) = ξ. Oblique views are checked by the BRDF χ² tests.
        for &alpha in &[0.09f32, 0.25, 0.5, 1.0] {
            let n = 1 << 14;
            let tan2: Vec<f32> = grid(n)
                .map(|u| ggx_visible_normal(Vec3A::Z, alpha, u))
                .map(|m| (1.0 - m.z * m.z) / (m.z * m.z))
                .collect();
            for &xi in &[0.25f32, 0.5, 0.75] {
                let limit = alpha * alpha * xi / (1.0 - xi);
                let frac = tan2.iter().filter(|&&t| t <= limit).count() as f32 / n as f32;
                assert!((frac - xi).abs() < 0.01, "α={alpha} ξ={xi}: {frac}");
            }
        }
        for &(alpha, theta) in &[(0.25f32, 0.3f32), (0.5, 1.0), (0.09, 1.5)] {
            let wo = Vec3A::new(theta.sin(), 0.0, theta.cos());
            for m in grid(4096).map(|u| ggx_visible_normal(wo, alpha, u)) {
                assert!((m.length() - 1.0).abs() < 1e-4 && m.z > 0.0);
                assert!(wo.dot(m) > -1e-4, "a normal facing away from wo: {m}");
            }
        }
    }

    #[test]
    fn frame_is_orthonormal_and_inverts() {
        for k in 0..256 {
            let w = cosine_hemisphere(owen_sobol_2d(k, splitmix64_step(4)));
            for n in [w, -w, Vec3A::new(w.x, w.y, -w.z)] {
                let f = Frame::new(n);
                assert!((f.s.length() - 1.0).abs() < 1e-5 && (f.t.length() - 1.0).abs() < 1e-5);
                assert!(f.s.dot(f.t).abs() < 1e-5 && f.s.dot(n).abs() < 1e-5);
                assert!(f.t.dot(n).abs() < 1e-5);
                assert!((f.s.cross(f.t) - n).length() < 1e-4, "right-handed");
                let v = Vec3A::new(0.3, -0.5, 0.81);
                assert!((f.to_world(f.to_local(v)) - v).length() < 1e-5);
                assert!((f.to_local(n) - Vec3A::Z).length() < 1e-5);
            }
        }
    }
}
