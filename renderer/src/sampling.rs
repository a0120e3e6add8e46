//! Deterministic sample generation: every number is a pure function of (scene seed, pixel,
//! sample index, dimension), so an image does not depend on scheduling or thread count.
//!
//! Sample pairs come from Kensler's correlated multi-jittered patterns ("Correlated
//! Multi-Jittered Sampling", Pixar TM 13-01, 2013): stratified in 2-D and in each 1-D
//! projection for any sample count, with an independent pattern per pixel and per dimension
//! pair (pbrt's "padded" construction).

use glam::Vec2;

/// A 64-bit finaliser (SplitMix64) used to derive independent streams.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Hashes a seed and a list of integers into one 64-bit value.
#[inline]
pub fn hash(seed: u64, parts: &[u64]) -> u64 {
    parts.iter().fold(mix64(seed), |h, &p| mix64(h ^ p))
}

/// The sampler for one pixel: samples `index` of `count` in each dimension pair.
#[derive(Clone, Copy, Debug)]
pub struct PixelSampler {
    seed: u64,
    count: u32,
}

impl PixelSampler {
    /// A sampler for pixel (`col`, `row`) of a scene seeded with `seed`, drawing `count` samples.
    #[inline]
    pub fn new(scene_seed: u64, col: u32, row: u32, count: u32) -> Self {
        PixelSampler {
            seed: hash(scene_seed, &[((row as u64) << 32) | col as u64]),
            count,
        }
    }

    /// Sample `index`'s point in `[0, 1)²` for dimension pair `dim`.
    #[inline]
    pub fn get_2d(&self, index: u32, dim: u32) -> Vec2 {
        let pattern = hash(self.seed, &[dim as u64]) as u32;
        cmj(index, self.count, pattern)
    }

    /// A uniform number in `[0, 1)` for sample `index`, dimension `dim` (not stratified).
    #[inline]
    pub fn get_1d(&self, index: u32, dim: u32) -> f32 {
        let h = hash(self.seed, &[0x5eed_0000_0000 | dim as u64, index as u64]);
        (h >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }
}

/// Kensler's correlated multi-jittered sample `s` of `n` for pattern `p`.
#[inline]
pub fn cmj(s: u32, n: u32, p: u32) -> Vec2 {
    let m = ((n as f32).sqrt() as u32).max(1);
    let rows = n.div_ceil(m);
    let s = permute(s, n, p.wrapping_mul(0x5163_3e2d));
    let sx = permute(s % m, m, p.wrapping_mul(0x68bc_21eb));
    let sy = permute(s / m, rows, p.wrapping_mul(0x02e5_be93));
    let jx = randfloat(s, p.wrapping_mul(0x967a_889b));
    let jy = randfloat(s, p.wrapping_mul(0x368c_c8b7));
    let x = (sx as f32 + (sy as f32 + jx) / rows as f32) / m as f32;
    let y = (s as f32 + jy) / n as f32;
    Vec2::new(x.min(ONE_MINUS_EPSILON), y.min(ONE_MINUS_EPSILON))
}

const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;

#[inline]
fn permute(mut i: u32, l: u32, p: u32) -> u32 {
    if l <= 1 {
        return 0;
    }
    let mut w = l - 1;
    w |= w >> 1;
    w |= w >> 2;
    w |= w >> 4;
    w |= w >> 8;
    w |= w >> 16;
    loop {
        i ^= p;
        i = i.wrapping_mul(0xe170_893d);
        i ^= p >> 16;
        i ^= (i & w) >> 4;
        i ^= p >> 8;
        i = i.wrapping_mul(0x0929_eb3f);
        i ^= p >> 23;
        i ^= (i & w) >> 1;
        i = i.wrapping_mul(1 | (p >> 27));
        i = i.wrapping_mul(0x6935_fa69);
        i ^= (i & w) >> 11;
        i = i.wrapping_mul(0x74dc_b303);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0x9e50_1cc3);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0xc860_a3df);
        i &= w;
        i ^= i >> 5;
        if i < l {
            break;
        }
    }
    (i.wrapping_add(p)) % l
}

#[inline]
fn randfloat(mut i: u32, p: u32) -> f32 {
    i ^= p;
    i ^= i >> 17;
    i ^= i >> 10;
    i = i.wrapping_mul(0xb365_34e5);
    i ^= i >> 12;
    i ^= i >> 21;
    i = i.wrapping_mul(0x93fc_4795);
    i ^= 0xdf6e_307f;
    i ^= i >> 17;
    i = i.wrapping_mul(1 | (p >> 18));
    i as f32 * (1.0 / 4_294_967_808.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cmj_is_stratified_in_both_projections() {
        for &n in &[1u32, 7, 16, 64, 100, 256] {
            let pts: Vec<Vec2> = (0..n).map(|s| cmj(s, n, 12345)).collect();
            let mut xs: Vec<u32> = pts.iter().map(|p| (p.x * n as f32) as u32).collect();
            let mut ys: Vec<u32> = pts.iter().map(|p| (p.y * n as f32) as u32).collect();
            xs.sort_unstable();
            ys.sort_unstable();
            ys.dedup();
            assert_eq!(ys.len(), n as usize, "y strata for n={n}");
            if (n as f32).sqrt().fract() == 0.0 {
                xs.dedup();
                assert_eq!(xs.len(), n as usize, "x strata for n={n}");
            }
            assert!(
                pts.iter()
                    .all(|p| (0.0..1.0).contains(&p.x) && (0.0..1.0).contains(&p.y))
            );
        }
    }

    #[test]
    fn samples_are_pure_functions_of_their_coordinates() {
        let a = PixelSampler::new(7, 3, 4, 64);
        let b = PixelSampler::new(7, 3, 4, 64);
        let c = PixelSampler::new(8, 3, 4, 64);
        assert_eq!(a.get_2d(5, 2), b.get_2d(5, 2));
        assert_ne!(a.get_2d(5, 2), c.get_2d(5, 2));
        assert_ne!(a.get_2d(5, 2), a.get_2d(5, 3));
        let mean: f32 = (0..4096).map(|i| a.get_1d(i, 9)).sum::<f32>() / 4096.0;
        assert!((mean - 0.5).abs() < 0.02);
    }
}
