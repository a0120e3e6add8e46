//! Adaptive sampling: how many samples each pixel gets when `render.target` is set.
//!
//! Most of a small-body image is black sky or the smooth interior of lit facets, where a few
//! samples already give the pixel's exact value; the error lives at limbs, terminators, shadow
//! edges and facet edges. A render with a target therefore runs in passes:
//!
//! 1. Pass 0 draws [`FIRST_PASS`] samples in every pixel (all of `render.spp` if fewer).
//! 2. After each pass, a pixel with `n` samples `x₁…xₙ` has the sample variance
//!    `s² = (Σx² − (Σx)²/n) / (n − 1)` and the estimated relative standard error of its mean
//!
//!    ```text
//!    ε = √(s²/n) / max(x̄, floor),   floor = FLOOR_FRACTION · L_ref,
//!    ```
//!
//!    where `L_ref` is the 99th percentile of the lit pixels' means after pass 0 (the floor keeps
//!    dark pixels from asking for samples no 8-bit sensor could show). The samples are
//!    stratified, so `s²/n` can overestimate the error of the mean: the rule is conservative.
//!    (An estimate from the difference of the two halves of a pixel's latest power-of-two
//!    prefix, each itself a net, spent 192 samples per body pixel where `s²/n` spent 188, on
//!    Bennu 1-5-5 x at 3 bounces: indirect light, not stratification, sets these pixels'
//!    error.)
//! 3. A pixel with `ε > target` and fewer than `render.spp` samples takes part in the next pass,
//!    which doubles its sample count (capped at `render.spp`), and so do its eight neighbours: a
//!    pixel whose samples all missed an edge its neighbour sees (a limb crossing 2 % of it, say)
//!    has no variance to show, and letting it stop would bias the image's flux at the limb.
//!
//! A pixel's samples continue one Owen-scrambled Sobol sequence from pass to pass
//! ([`crate::sampling::PixelSampler`]), so the samples of a pixel after any pass
//! are as well stratified as one pattern of that size (independent patterns per pass measured
//! 1.5× the coverage error at limbs), and the pixel's value is the mean of all its samples.
//! Decisions are made between passes from per-pixel data only, so the image is the same on any
//! number of threads; with the target → 0 every pixel reaches `render.spp` and the render is
//! the plain (unbiased) one: without a target there is one pass of `render.spp` samples of the
//! same sequences.
//!
//! The [`SamplingReport`] summarises what was spent and the estimated error of the image's
//! flux and centre of brightness, `σ_F = √(Σσᵢ²)` and `σ_u = √(Σ(uᵢ − ū)²σᵢ²) / F` (likewise
//! `v`), from the per-pixel variances of the mean `σᵢ² = s²/n`.

use serde::{Deserialize, Serialize};

/// Samples per pixel of the first pass of an adaptive render.
pub const FIRST_PASS: u32 = 8;

/// The floor of the relative-error denominator, as a fraction of the reference radiance.
pub const FLOOR_FRACTION: f64 = 0.05;

/// The running sums of one pixel's samples.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PixelEstimate {
    /// Σx.
    pub sum: f64,
    /// Σx².
    pub sum_sq: f64,
    /// Samples taken.
    pub n: u32,
    /// Samples whose camera ray hit the body.
    pub hits: u32,
}

impl PixelEstimate {
    /// Adds one sample.
    #[inline]
    pub fn add(&mut self, radiance: f32, hit: bool) {
        let x = radiance as f64;
        self.sum += x;
        self.sum_sq += x * x;
        self.n += 1;
        self.hits += hit as u32;
    }

    /// The mean of the samples (0 without samples).
    #[inline]
    pub fn mean(&self) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            self.sum / self.n as f64
        }
    }

    /// The estimated variance of the mean, `s²/n` (0 with fewer than two samples).
    #[inline]
    pub fn variance_of_mean(&self) -> f64 {
        if self.n < 2 {
            return 0.0;
        }
        let n = self.n as f64;
        let s2 = ((self.sum_sq - self.sum * self.sum / n) / (n - 1.0)).max(0.0);
        s2 / n
    }

    /// The estimated relative standard error of the mean against `max(mean, floor)`.
    #[inline]
    pub fn relative_error(&self, floor: f64) -> f64 {
        let denominator = self.mean().max(floor);
        if denominator <= 0.0 {
            return 0.0;
        }
        self.variance_of_mean().sqrt() / denominator
    }
}

/// The samples of each pass of a render: one pass of `spp` without a target; with one,
/// [`FIRST_PASS`] and then doublings of the running total up to `spp`.
pub fn pass_sizes(spp: u32, target: Option<f64>) -> Vec<u32> {
    if target.is_none() || spp <= FIRST_PASS {
        return vec![spp];
    }
    let mut sizes = vec![FIRST_PASS];
    let mut total = FIRST_PASS;
    while total < spp {
        let next = (total * 2).min(spp);
        sizes.push(next - total);
        total = next;
    }
    sizes
}

/// The reference radiance `L_ref`: the 99th percentile of the means of the lit pixels (0 when
/// none is lit).
pub fn reference_radiance(pixels: &[PixelEstimate]) -> f64 {
    let mut lit: Vec<f64> = pixels
        .iter()
        .map(PixelEstimate::mean)
        .filter(|&m| m > 0.0)
        .collect();
    if lit.is_empty() {
        return 0.0;
    }
    let k = ((lit.len() - 1) as f64 * 0.99).round() as usize;
    let (_, value, _) = lit.select_nth_unstable_by(k, f64::total_cmp);
    *value
}

/// Which pixels of a `width`-wide image take part in the next pass: those whose relative error
/// exceeds `target`, and their eight neighbours, if below `spp` samples.
pub fn pixels_to_refine(
    pixels: &[PixelEstimate],
    width: usize,
    spp: u32,
    target: f64,
    floor: f64,
) -> Vec<bool> {
    let noisy: Vec<bool> = pixels
        .iter()
        .map(|p| p.n < spp && p.relative_error(floor) > target)
        .collect();
    if width == 0 {
        return noisy;
    }
    let height = pixels.len() / width;
    let mut refine = noisy.clone();
    for row in 0..height {
        for col in 0..width {
            let k = row * width + col;
            if refine[k] || pixels[k].n >= spp {
                continue;
            }
            let rows = row.saturating_sub(1)..=(row + 1).min(height - 1);
            refine[k] = rows.into_iter().any(|r| {
                (col.saturating_sub(1)..=(col + 1).min(width - 1)).any(|c| noisy[r * width + c])
            });
        }
    }
    refine
}

/// What an adaptive (or plain) render spent and how accurate it estimates itself to be.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SamplingReport {
    /// The target relative error per pixel, if adaptive.
    pub target: Option<f64>,
    /// The samples-per-pixel ceiling (`render.spp`).
    pub spp_max: u32,
    /// Passes run.
    pub passes: u32,
    /// Mean samples per pixel over the image.
    pub mean_spp: f64,
    /// Mean samples per pixel over the pixels the body covers (any hit).
    pub mean_spp_on_body: f64,
    /// Pixels that reached the ceiling.
    pub pixels_at_ceiling: u64,
    /// Pixels in tiles that could not see the body, left black without tracing.
    pub pixels_skipped: u64,
    /// Largest estimated relative error of a pixel (against the floor), after the last pass.
    pub max_relative_error: f64,
    /// Estimated relative standard error of the image's total flux.
    pub flux_relative_error: f64,
    /// Estimated standard error of the centre of brightness, pixels, `[u, v]`.
    pub cob_error_px: [f64; 2],
}

impl SamplingReport {
    /// Summarises the final per-pixel estimates of a `width`-wide image.
    pub fn summarise(
        pixels: &[PixelEstimate],
        width: usize,
        spp_max: u32,
        target: Option<f64>,
        passes: u32,
        floor: f64,
        pixels_skipped: u64,
    ) -> SamplingReport {
        let count = pixels.len().max(1) as f64;
        let total: u64 = pixels.iter().map(|p| p.n as u64).sum();
        let (on_body, on_body_samples) = pixels
            .iter()
            .filter(|p| p.hits > 0)
            .fold((0u64, 0u64), |(c, s), p| (c + 1, s + p.n as u64));
        let flux: f64 = pixels.iter().map(PixelEstimate::mean).sum();
        let (mut su, mut sv) = (0.0, 0.0);
        for (k, p) in pixels.iter().enumerate() {
            let m = p.mean();
            su += m * ((k % width) as f64 + 0.5);
            sv += m * ((k / width) as f64 + 0.5);
        }
        let (u_bar, v_bar) = if flux > 0.0 {
            (su / flux, sv / flux)
        } else {
            (0.0, 0.0)
        };
        let (mut var_flux, mut var_u, mut var_v, mut max_rel) = (0.0, 0.0, 0.0, 0.0f64);
        for (k, p) in pixels.iter().enumerate() {
            let var = p.variance_of_mean();
            let du = (k % width) as f64 + 0.5 - u_bar;
            let dv = (k / width) as f64 + 0.5 - v_bar;
            var_flux += var;
            var_u += du * du * var;
            var_v += dv * dv * var;
            max_rel = max_rel.max(p.relative_error(floor));
        }
        let per_flux = |v: f64| if flux > 0.0 { v.sqrt() / flux } else { 0.0 };
        SamplingReport {
            target,
            spp_max,
            passes,
            mean_spp: total as f64 / count,
            mean_spp_on_body: if on_body > 0 {
                on_body_samples as f64 / on_body as f64
            } else {
                0.0
            },
            pixels_at_ceiling: pixels.iter().filter(|p| p.n >= spp_max).count() as u64,
            pixels_skipped,
            max_relative_error: max_rel,
            flux_relative_error: per_flux(var_flux),
            cob_error_px: [per_flux(var_u), per_flux(var_v)],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pixel(samples: &[f32]) -> PixelEstimate {
        let mut p = PixelEstimate::default();
        for &x in samples {
            p.add(x, x > 0.0);
        }
        p
    }

    #[test]
    fn passes_double_the_running_total_up_to_the_ceiling() {
        assert_eq!(pass_sizes(64, None), vec![64]);
        assert_eq!(pass_sizes(4, Some(0.01)), vec![4]);
        assert_eq!(pass_sizes(64, Some(0.01)), vec![8, 8, 16, 32]);
        assert_eq!(pass_sizes(100, Some(0.01)), vec![8, 8, 16, 32, 36]);
        assert_eq!(pass_sizes(100, Some(0.01)).iter().sum::<u32>(), 100);
    }

    #[test]
    fn the_error_of_a_mean_is_the_textbook_one() {
        let p = pixel(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(p.mean(), 2.5);
        // s² = 5/3, s²/n = 5/12.
        assert!((p.variance_of_mean() - 5.0 / 12.0).abs() < 1e-12);
        assert!((p.relative_error(0.0) - (5.0f64 / 12.0).sqrt() / 2.5).abs() < 1e-12);
        // A dark pixel is measured against the floor.
        let dark = pixel(&[0.0, 0.01, 0.0, 0.01]);
        assert!(dark.relative_error(1.0) < 0.01);
        assert!(dark.relative_error(0.0) > 0.5);
        assert_eq!(pixel(&[0.7; 8]).variance_of_mean(), 0.0);
        assert_eq!(pixel(&[0.7]).variance_of_mean(), 0.0);
    }

    #[test]
    fn a_noisy_pixel_and_its_neighbours_are_refined() {
        // 4×3 image: one noisy pixel at (1, 1), one pixel at the ceiling at (2, 1).
        let mut pixels = vec![pixel(&[0.5; 8]); 12];
        pixels[5] = pixel(&[0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0]);
        pixels[6].n = 64;
        let dilated = pixels_to_refine(&pixels, 4, 64, 0.01, 0.05);
        let expected: Vec<bool> = (0..12)
            .map(|k| {
                let (c, r) = (k % 4, k / 4);
                c <= 2 && r <= 2 && k != 6
            })
            .collect();
        assert_eq!(dilated, expected);
    }

    #[test]
    fn the_reference_is_a_high_percentile_of_the_lit_pixels() {
        let mut pixels: Vec<PixelEstimate> = (1..=1000).map(|k| pixel(&[k as f32])).collect();
        pixels.extend(vec![PixelEstimate::default(); 5000]);
        assert_eq!(reference_radiance(&pixels), 990.0);
        assert_eq!(reference_radiance(&[PixelEstimate::default()]), 0.0);
    }

    #[test]
    fn the_report_propagates_pixel_variances_to_flux_and_centre() {
        // Two pixels of a 2×1 image, means 1 and 1, variances of the mean 0.25/4 each.
        let a = pixel(&[0.5, 1.5, 0.5, 1.5]);
        let pixels = vec![a, a];
        let r = SamplingReport::summarise(&pixels, 2, 64, Some(0.01), 1, 0.0, 0);
        let var = a.variance_of_mean();
        assert!((r.flux_relative_error - (2.0 * var).sqrt() / 2.0).abs() < 1e-12);
        // ū = 1; each pixel is 0.5 px from it.
        assert!((r.cob_error_px[0] - (2.0 * 0.25 * var).sqrt() / 2.0).abs() < 1e-12);
        assert_eq!(r.cob_error_px[1], 0.0);
        assert_eq!(r.mean_spp, 4.0);
        assert_eq!(r.pixels_at_ceiling, 0);
    }
}
