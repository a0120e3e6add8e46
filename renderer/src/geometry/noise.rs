//! Seeded randomness for procedural shapes: a small counter-based generator and 3-D gradient noise.
//!
//! Procedural shapes must be reproducible bit for bit from its spec, whatever the version of external
//! crates, so the generator is defined here (SplitMix64, Steele et al. 2014) rather than taken
//! from `rand`, whose `StdRng` is not guaranteed stable across releases.

use glam::DVec3;

use crate::sampling::{SPLITMIX64_GAMMA, splitmix64_finalise};

/// SplitMix64: a fast 64-bit generator with a full period; adequate for placing craters.
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator from `seed`; `stream` separates independent uses of the same seed.
    pub fn new(seed: u64, stream: u64) -> Self {
        let mut g = SplitMix64(seed ^ stream.wrapping_mul(0xD6E8_FEB8_6659_FD93));
        g.next_u64();
        g
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(SPLITMIX64_GAMMA);
        splitmix64_finalise(self.0)
    }

    /// Uniform in `[0, 1)` with 53 random bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// A uniformly distributed unit vector.
    pub fn unit_vector(&mut self) -> DVec3 {
        let z = self.range(-1.0, 1.0);
        let phi = self.range(0.0, std::f64::consts::TAU);
        let s = (1.0 - z * z).max(0.0).sqrt();
        DVec3::new(s * phi.cos(), s * phi.sin(), z)
    }

    /// A sample of a truncated power law `p(r) ∝ r^-(slope+1)` on `[lo, hi]`, i.e. a cumulative
    /// size distribution `N(>r) ∝ r^-slope` as observed for craters and boulders.
    pub fn power_law(&mut self, lo: f64, hi: f64, slope: f64) -> f64 {
        let u = self.uniform();
        if slope.abs() < 1e-12 {
            return lo * (hi / lo).powf(u);
        }
        let a = lo.powf(-slope);
        let b = hi.powf(-slope);
        (a + u * (b - a)).powf(-1.0 / slope)
    }
}

/// Seeded 3-D gradient (Perlin-type) noise in about `[-1, 1]`, smooth (C² quintic fade).
pub fn gradient_noise(seed: u64, p: DVec3) -> f64 {
    let cell = p.floor();
    let f = p - cell;
    let (ix, iy, iz) = (cell.x as i64, cell.y as i64, cell.z as i64);
    let fade = |t: f64| t * t * t * (t * (t * 6.0 - 15.0) + 10.0);
    let (u, v, w) = (fade(f.x), fade(f.y), fade(f.z));
    let grad = |dx: i64, dy: i64, dz: i64| -> f64 {
        let h = splitmix64_finalise(
            seed ^ splitmix64_finalise(
                ((ix + dx) as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
                    ^ ((iy + dy) as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
                    ^ ((iz + dz) as u64).wrapping_mul(0x1656_67B1_9E37_79F9),
            ),
        );
        // A pseudo-random unit gradient from the hash.
        let z = (h >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
        let phi = (h & 0x7FF) as f64 / 2048.0 * std::f64::consts::TAU;
        let s = (1.0 - z * z).max(0.0).sqrt();
        let g = DVec3::new(s * phi.cos(), s * phi.sin(), z);
        g.dot(f - DVec3::new(dx as f64, dy as f64, dz as f64))
    };
    let lerp = |a: f64, b: f64, t: f64| a + t * (b - a);
    let x00 = lerp(grad(0, 0, 0), grad(1, 0, 0), u);
    let x10 = lerp(grad(0, 1, 0), grad(1, 1, 0), u);
    let x01 = lerp(grad(0, 0, 1), grad(1, 0, 1), u);
    let x11 = lerp(grad(0, 1, 1), grad(1, 1, 1), u);
    // Gradient noise of unit gradients stays within about ±0.87; scale towards ±1.
    1.15 * lerp(lerp(x00, x10, v), lerp(x01, x11, v), w)
}

/// Fractional Brownian motion: `octaves` of gradient noise, frequency ×2 and amplitude ×`gain`
/// per octave, normalised so the sum of the amplitudes is 1.
pub fn fbm(seed: u64, p: DVec3, base_frequency: f64, octaves: u32, gain: f64) -> f64 {
    let mut sum = 0.0;
    let mut norm = 0.0;
    let mut amp = 1.0;
    let mut freq = base_frequency;
    for o in 0..octaves {
        sum += amp * gradient_noise(splitmix64_finalise(seed.wrapping_add(o as u64)), p * freq);
        norm += amp;
        amp *= gain;
        freq *= 2.0;
    }
    if norm > 0.0 { sum / norm } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generator_is_reproducible_and_uniform() {
        let mut a = SplitMix64::new(7, 1);
        let mut b = SplitMix64::new(7, 1);
        let mut c = SplitMix64::new(7, 2);
        let xs: Vec<f64> = (0..10_000).map(|_| a.uniform()).collect();
        assert!(
            xs.iter()
                .zip((0..).map(|_| b.uniform()))
                .all(|(x, y)| *x == y)
        );
        assert_ne!(xs[0], c.uniform());
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        assert!((mean - 0.5).abs() < 0.01, "{mean}");
        assert!(xs.iter().all(|x| (0.0..1.0).contains(x)));
    }

    #[test]
    fn power_law_respects_bounds_and_favours_small_sizes() {
        let mut g = SplitMix64::new(3, 0);
        let r: Vec<f64> = (0..5000).map(|_| g.power_law(0.01, 0.2, 2.0)).collect();
        assert!(r.iter().all(|&x| (0.01..=0.2).contains(&x)));
        let small = r.iter().filter(|&&x| x < 0.02).count() as f64 / r.len() as f64;
        // N(>r) ∝ r^-2 on [0.01, 0.2]: P(r < 0.02) = (1 - 1/4) / (1 - 1/400) ≈ 0.752.
        assert!((small - 0.752).abs() < 0.03, "{small}");
    }

    #[test]
    fn noise_is_continuous_bounded_and_seeded() {
        let p = DVec3::new(0.3, 1.7, -2.2);
        let a = fbm(1, p, 3.0, 5, 0.5);
        let b = fbm(1, p + DVec3::splat(1e-7), 3.0, 5, 0.5);
        assert!((a - b).abs() < 1e-4);
        assert_ne!(a, fbm(2, p, 3.0, 5, 0.5));
        let mut g = SplitMix64::new(9, 9);
        for _ in 0..2000 {
            let q = 10.0 * (DVec3::new(g.uniform(), g.uniform(), g.uniform()) - 0.5);
            assert!(gradient_noise(5, q).abs() <= 1.05);
        }
    }
}
