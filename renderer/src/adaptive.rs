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
//! With `render.centroid_target_px` (alone or beside `render.target`) the passes are the same,
//! but the samples go where the image's centroids need them ([`CentroidPlan`]). A pixel's
//! noise moves the centre of brightness `(ū, v̄) = Σ xᵢ(uᵢ, vᵢ) / F` by its distance from it:
//! with `aᵢ = |(uᵢ − ū, vᵢ − v̄)| sᵢ / F`, the CoB's (distance) variance is `Σ aᵢ²/nᵢ`, and the
//! fewest samples that bring it to `T²` (`T` the target, pixels) are, by a Lagrange multiplier,
//!
//!    ```text
//!    nᵢ = λ aᵢ,   λ = Σⱼ aⱼ / T²;
//!    ```
//!
//! likewise for the intensity-weighted centroid `Σ xᵢ²(uᵢ, vᵢ) / W`, `W = Σ xᵢ²`, whose
//! sensitivity to a pixel is `2xᵢ(uᵢ − ū_w) / W`. After the first pass each pixel's `aᵢ` is
//! fixed, its `sᵢ` and `xᵢ` taken from its eight neighbours' samples, not its own; after every
//! pass one `λ` per centroid is found at which the current estimates' variance, each pixel at
//! `max(nᵢ, min(λaᵢ, spp))`, is `T²`, and a pixel below the larger of its two counts takes part
//! in the next pass. A pixel's count thus depends on its own samples only through two
//! image-wide sums, and stopping does not favour pixels whose samples happened to look quiet
//! (with its own `s²`, Bennu's flux came out 2.4e-3 low and its CoB 0.04 px off; with the
//! neighbours' `s²` re-read after every pass, a rare bright sample raised its neighbours'
//! counts and through them its own: flux 1e-4 low in every run). Pixels near the centroids,
//! whose noise moves them least, keep their first samples.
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
//! flux and centroids, `σ_F = √(Σσᵢ²)`, `σ_u = √(Σ(uᵢ − ū)²σᵢ²) / F` for the centre of
//! brightness and `√(Σ(2xᵢ(uᵢ − ū_w))²σᵢ²) / W` for the intensity-weighted centroid (likewise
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
    /// Σy over the same samples' interreflection parts `y ≤ x` (for
    /// [`crate::indirect_filter`]).
    pub indirect_sum: f64,
    /// Σy².
    pub indirect_sum_sq: f64,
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

    /// Adds the interreflection part of the sample just [`PixelEstimate::add`]ed.
    #[inline]
    pub fn add_indirect(&mut self, indirect: f32) {
        let y = indirect as f64;
        self.indirect_sum += y;
        self.indirect_sum_sq += y * y;
    }

    /// The mean of the samples' interreflection parts (0 without samples).
    pub fn indirect_mean(&self) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            self.indirect_sum / self.n as f64
        }
    }

    /// Replaces the pixel's interreflection estimate by another of mean `mean` (a filtered
    /// one), keeping its sample variances: the sums become those of `n` samples of the new
    /// mean and the old spread. The sampling report's errors then stay those of the unfiltered
    /// estimate, which is what they are for the centre of brightness: an average over
    /// neighbours moves each path's light about its pixel without moving its first moment.
    pub fn replace_indirect(&mut self, mean: f64) {
        if self.n == 0 {
            return;
        }
        let n = self.n as f64;
        let old_mean = self.indirect_mean();
        let spread = self.sum_sq - self.sum * self.sum / n;
        let indirect_spread = self.indirect_sum_sq - self.indirect_sum * old_mean;
        self.sum += (mean - old_mean) * n;
        self.sum_sq = spread + self.sum * self.sum / n;
        self.indirect_sum = mean * n;
        self.indirect_sum_sq = indirect_spread + self.indirect_sum * mean;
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

    /// The sample variance `s²` (0 with fewer than two samples).
    #[inline]
    pub fn sample_variance(&self) -> f64 {
        if self.n < 2 {
            return 0.0;
        }
        let n = self.n as f64;
        ((self.sum_sq - self.sum * self.sum / n) / (n - 1.0)).max(0.0)
    }

    /// The estimated variance of the mean, `s²/n` (0 with fewer than two samples).
    #[inline]
    pub fn variance_of_mean(&self) -> f64 {
        if self.n < 2 {
            return 0.0;
        }
        self.sample_variance() / self.n as f64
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

/// The samples of each pass of a render: one pass of `spp` unless `adaptive`; else
/// [`FIRST_PASS`] and then doublings of the running total up to `spp`.
pub fn pass_sizes(spp: u32, adaptive: bool) -> Vec<u32> {
    if !adaptive || spp <= FIRST_PASS {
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

/// What an adaptive render aims at: either goal, or both (a pixel then takes part in a pass
/// when either asks for it).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Goals {
    /// `render.target`: each pixel's relative standard error, against `floor`.
    pub relative_error: Option<f64>,
    /// `render.centroid_target_px`: the standard error of the image's centroids, pixels.
    pub centroid_px: Option<f64>,
    /// The relative error's floor, `FLOOR_FRACTION · L_ref` (set after the first pass).
    pub floor: f64,
}

/// Which pixels of a `width`-wide image take part in the next pass, if below `spp` samples:
/// those above the relative-error goal and their eight neighbours, and those below their
/// count in `centroid_counts` ([`CentroidPlan::counts`], for the centroid goal).
pub fn pixels_to_refine(
    pixels: &[PixelEstimate],
    width: usize,
    spp: u32,
    goals: &Goals,
    centroid_counts: Option<&[f64]>,
) -> Vec<bool> {
    let noisy: Vec<bool> = match goals.relative_error {
        Some(target) => pixels
            .iter()
            .map(|p| p.n < spp && p.relative_error(goals.floor) > target)
            .collect(),
        None => vec![false; pixels.len()],
    };
    if width == 0 {
        return noisy;
    }
    let mut refine = noisy.clone();
    for k in 0..pixels.len() / width * width {
        if !refine[k] && pixels[k].n < spp {
            refine[k] = neighbours(k, width, pixels.len()).any(|j| noisy[j]);
        }
    }
    if let Some(counts) = centroid_counts {
        for ((flag, p), &want) in refine.iter_mut().zip(pixels).zip(counts) {
            *flag |= p.n < spp && (p.n as f64) < want;
        }
    }
    refine
}

/// The image's flux, centre of brightness and intensity-weighted centroid from the pixels'
/// means (pixel centres at `i + 0.5`); `None` for a black (or empty) image.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Centroids {
    flux: f64,
    cob: [f64; 2],
    /// `W = Σ xᵢ²`.
    weight: f64,
    iwc: [f64; 2],
}

impl Centroids {
    fn of(pixels: &[PixelEstimate], width: usize) -> Option<Centroids> {
        if width == 0 {
            return None;
        }
        let (mut flux, mut weight) = (0.0, 0.0);
        let (mut cob, mut iwc) = ([0.0; 2], [0.0; 2]);
        for (k, p) in pixels.iter().enumerate() {
            let m = p.mean();
            let (u, v) = pixel_centre(k, width);
            flux += m;
            weight += m * m;
            cob = [cob[0] + m * u, cob[1] + m * v];
            iwc = [iwc[0] + m * m * u, iwc[1] + m * m * v];
        }
        (flux > 0.0 && weight > 0.0).then(|| Centroids {
            flux,
            cob: [cob[0] / flux, cob[1] / flux],
            weight,
            iwc: [iwc[0] / weight, iwc[1] / weight],
        })
    }

    /// Pixel `k`'s sensitivities per unit of its mean: of the centre of brightness,
    /// `(u − ū, v − v̄) / F`, and of the intensity-weighted centroid, `2x(u − ū_w, v − v̄_w) / W`.
    fn sensitivities(&self, k: usize, width: usize, mean: f64) -> ([f64; 2], [f64; 2]) {
        let (u, v) = pixel_centre(k, width);
        let iwc_scale = 2.0 * mean / self.weight;
        (
            [(u - self.cob[0]) / self.flux, (v - self.cob[1]) / self.flux],
            [(u - self.iwc[0]) * iwc_scale, (v - self.iwc[1]) * iwc_scale],
        )
    }
}

/// The indices of pixel `k`'s (up to) eight neighbours in a `width`-wide image of `len` pixels.
fn neighbours(k: usize, width: usize, len: usize) -> impl Iterator<Item = usize> {
    let (col, row) = (k % width, k / width);
    let height = len / width;
    let rows = row.saturating_sub(1)..=(row + 1).min(height - 1);
    rows.flat_map(move |r| {
        (col.saturating_sub(1)..=(col + 1).min(width - 1)).map(move |c| r * width + c)
    })
    .filter(move |&j| j != k)
}

/// Pixel `k`'s centre `(u, v)` in a `width`-wide image.
fn pixel_centre(k: usize, width: usize) -> (f64, f64) {
    ((k % width) as f64 + 0.5, (k / width) as f64 + 0.5)
}

/// The centroid goal's plan (module doc): per pixel, how strongly its noise moves each
/// centroid, `aᵢ = |∂centroid/∂xᵢ| · sᵢ`, from the first pass's estimates of its eight
/// neighbours; the counts wanted after a pass are `λ·aᵢ` with one scale `λ` per centroid.
#[derive(Clone, Debug, PartialEq)]
pub struct CentroidPlan {
    /// Per pixel, `aᵢ` for the centre of brightness and for the intensity-weighted centroid.
    shares: Vec<[f64; 2]>,
    target_px: f64,
}

impl CentroidPlan {
    /// The plan of a `width`-wide image from the first pass's estimates `pilot`.
    pub fn new(pilot: &[PixelEstimate], width: usize, target_px: f64) -> CentroidPlan {
        let Some(c) = Centroids::of(pilot, width) else {
            return CentroidPlan {
                shares: vec![[0.0; 2]; pilot.len()],
                target_px,
            };
        };
        let shares = (0..pilot.len())
            .map(|k| {
                let (mut s2, mut m, mut count) = (0.0, 0.0, 0u32);
                for q in neighbours(k, width, pilot.len()).map(|j| &pilot[j]) {
                    s2 += q.sample_variance();
                    m += q.mean();
                    count += 1;
                }
                let count = count.max(1) as f64;
                let (s, mean) = ((s2 / count).sqrt(), m / count);
                let ([cu, cv], [iu, iv]) = c.sensitivities(k, width, mean);
                [cu.hypot(cv) * s, iu.hypot(iv) * s]
            })
            .collect();
        CentroidPlan { shares, target_px }
    }

    /// The samples each pixel should have, from the current estimates `pixels`: per centroid,
    /// the least scale `λ` at which the estimated variance `Σ cᵢ / max(nᵢ, min(λaᵢ, spp))`
    /// (`cᵢ`: the pixel's current per-sample share, its own `s²` times the squared
    /// sensitivity) reaches `T²`, found by bisection; the larger of the two centroids'
    /// `min(λaᵢ, spp)`. A pixel's own samples enter only through these image-wide sums. When the
    /// target cannot be reached under `spp`, every pixel with a share is asked for `spp`.
    pub fn counts(&self, pixels: &[PixelEstimate], width: usize, spp: u32) -> Vec<f64> {
        let mut counts = vec![0.0; pixels.len()];
        let Some(c) = Centroids::of(pixels, width) else {
            return counts;
        };
        let spp = spp as f64;
        let t2 = self.target_px * self.target_px;
        // Per centroid, (aᵢ, cᵢ, nᵢ) of the pixels that have a share or a variance.
        let mut all_terms: [Vec<(f64, f64, f64)>; 2] = [Vec::new(), Vec::new()];
        for (k, p) in pixels.iter().enumerate() {
            let (cob, iwc) = c.sensitivities(k, width, p.mean());
            let s2 = p.sample_variance();
            for (estimator, [du, dv]) in [cob, iwc].into_iter().enumerate() {
                let share = self.shares[k][estimator];
                let c_i = (du * du + dv * dv) * s2;
                if share > 0.0 || c_i > 0.0 {
                    all_terms[estimator].push((share, c_i, p.n.max(1) as f64));
                }
            }
        }
        for (estimator, terms) in all_terms.iter().enumerate() {
            let variance = |lambda: f64| -> f64 {
                terms
                    .iter()
                    .map(|&(a, c_i, n)| c_i / n.max((lambda * a).min(spp)))
                    .sum()
            };
            if variance(0.0) <= t2 {
                continue;
            }
            let smallest = terms
                .iter()
                .map(|t| t.0)
                .filter(|&a| a > 0.0)
                .fold(f64::INFINITY, f64::min);
            if !smallest.is_finite() {
                continue;
            }
            // At `hi` every pixel with a share is at the ceiling.
            let (mut lo, mut hi) = (0.0, spp / smallest);
            if variance(hi) > t2 {
                lo = hi;
            } else {
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    if variance(mid) > t2 {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
            }
            let lambda = hi.max(lo);
            for (count, share) in counts.iter_mut().zip(&self.shares) {
                *count = count.max((lambda * share[estimator]).min(spp));
            }
        }
        counts
    }
}

/// What an adaptive (or plain) render spent and how accurate it estimates itself to be.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SamplingReport {
    /// The target relative error per pixel (`render.target`), if any.
    pub target: Option<f64>,
    /// The target standard error of the centroids, pixels (`render.centroid_target_px`), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub centroid_target_px: Option<f64>,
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
    /// Estimated standard error of the intensity-weighted centroid, pixels, `[u, v]`.
    #[serde(default)]
    pub iwc_error_px: [f64; 2],
}

impl SamplingReport {
    /// Summarises the final per-pixel estimates of a `width`-wide image.
    pub fn summarise(
        pixels: &[PixelEstimate],
        width: usize,
        spp_max: u32,
        goals: &Goals,
        passes: u32,
        pixels_skipped: u64,
    ) -> SamplingReport {
        let count = pixels.len().max(1) as f64;
        let total: u64 = pixels.iter().map(|p| p.n as u64).sum();
        let (on_body, on_body_samples) = pixels
            .iter()
            .filter(|p| p.hits > 0)
            .fold((0u64, 0u64), |(c, s), p| (c + 1, s + p.n as u64));
        let centroids = Centroids::of(pixels, width);
        let (mut var_flux, mut var_cob, mut var_iwc, mut max_rel) =
            (0.0, [0.0; 2], [0.0; 2], 0.0f64);
        for (k, p) in pixels.iter().enumerate() {
            let var = p.variance_of_mean();
            var_flux += var;
            if let Some(c) = &centroids {
                let (cob, iwc) = c.sensitivities(k, width, p.mean());
                for axis in 0..2 {
                    var_cob[axis] += cob[axis] * cob[axis] * var;
                    var_iwc[axis] += iwc[axis] * iwc[axis] * var;
                }
            }
            max_rel = max_rel.max(p.relative_error(goals.floor));
        }
        let flux = centroids.map_or(0.0, |c| c.flux);
        SamplingReport {
            target: goals.relative_error,
            centroid_target_px: goals.centroid_px,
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
            flux_relative_error: if flux > 0.0 {
                var_flux.sqrt() / flux
            } else {
                0.0
            },
            cob_error_px: var_cob.map(f64::sqrt),
            iwc_error_px: var_iwc.map(f64::sqrt),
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
        assert_eq!(pass_sizes(64, false), vec![64]);
        assert_eq!(pass_sizes(4, true), vec![4]);
        assert_eq!(pass_sizes(64, true), vec![8, 8, 16, 32]);
        assert_eq!(pass_sizes(100, true), vec![8, 8, 16, 32, 36]);
        assert_eq!(pass_sizes(100, true).iter().sum::<u32>(), 100);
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
    fn a_replaced_interreflection_moves_the_mean_and_keeps_the_spread() {
        let mut p = PixelEstimate::default();
        for (x, y) in [(1.0f32, 0.25f32), (2.0, 0.0), (3.0, 0.75), (4.0, 0.5)] {
            p.add(x, true);
            p.add_indirect(y);
        }
        let before = p.variance_of_mean();
        assert_eq!(p.indirect_mean(), 0.375);
        p.replace_indirect(0.125);
        assert!((p.mean() - 2.25).abs() < 1e-12);
        assert!((p.indirect_mean() - 0.125).abs() < 1e-12);
        assert!((p.variance_of_mean() - before).abs() < 1e-12);
        assert_eq!(p.n, 4);
    }

    #[test]
    fn a_noisy_pixel_and_its_neighbours_are_refined() {
        // 4×3 image: one noisy pixel at (1, 1), one pixel at the ceiling at (2, 1).
        let mut pixels = vec![pixel(&[0.5; 8]); 12];
        pixels[5] = pixel(&[0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0]);
        pixels[6].n = 64;
        let goals = Goals {
            relative_error: Some(0.01),
            centroid_px: None,
            floor: 0.05,
        };
        let dilated = pixels_to_refine(&pixels, 4, 64, &goals, None);
        let expected: Vec<bool> = (0..12)
            .map(|k| {
                let (c, r) = (k % 4, k / 4);
                c <= 2 && r <= 2 && k != 6
            })
            .collect();
        assert_eq!(dilated, expected);
    }

    #[test]
    fn centroid_counts_follow_the_lagrange_optimum() {
        // 4×1 image: equal means, equal variances; the two outer pixels sit 1.5 px from the
        // centroid (u = 2), the inner two 0.5 px. CoB sensitivity |u − ū| / F with F = 4.
        let noisy = pixel(&[0.0, 2.0, 0.0, 2.0, 0.0, 2.0, 0.0, 2.0]);
        let pixels = vec![noisy; 4];
        let s = noisy.sample_variance().sqrt();
        let roots = [1.5, 0.5, 0.5, 1.5].map(|d: f64| d / 4.0 * s);
        let sum: f64 = roots.iter().sum();
        let target = 0.01;
        let counts = CentroidPlan::new(&pixels, 4, target).counts(&pixels, 4, 1 << 20);
        // The IWC's sensitivity is 2x(u − ū_w)/W = 1/2 per px (x = 1, W = 4), twice the
        // CoB's 1/F = 1/4: its counts, four times the CoB's, are the ones asked for.
        for (k, &root) in roots.iter().enumerate() {
            let expected = 4.0 * root * sum / (target * target);
            assert!((counts[k] - expected).abs() < 1e-9 * expected, "pixel {k}");
        }
        // With those counts the estimated variance is the target's square (IWC, the binding one).
        let variance: f64 = roots
            .iter()
            .zip(&counts)
            .map(|(r, n)| (2.0 * r).powi(2) / n)
            .sum();
        assert!((variance.sqrt() - target).abs() < 1e-9);
        // Under a ceiling below those counts, every pixel is asked for the ceiling.
        let capped = CentroidPlan::new(&pixels, 4, target).counts(&pixels, 4, 64);
        assert_eq!(capped, vec![64.0; 4]);
        // The outer pixels want three times the inner ones' samples.
        assert!((counts[0] / counts[1] - 3.0).abs() < 1e-12);
        // A black image asks for nothing.
        let black = vec![pixel(&[0.0; 8]); 4];
        let plan = CentroidPlan::new(&black, 4, target);
        assert_eq!(plan.counts(&black, 4, 64), vec![0.0; 4]);
    }

    #[test]
    fn either_goal_refines_a_pixel() {
        // 6×1 image: noisy pairs at both ends, far from the centroid, steady pixels between.
        // Their relative error is under the loose per-pixel target; the centroid goal asks for
        // every pixel with a noisy neighbour.
        let steady = pixel(&[1.0; 8]);
        let noisy = pixel(&[0.9, 1.1, 0.9, 1.1, 0.9, 1.1, 0.9, 1.1]);
        let pixels = vec![noisy, noisy, steady, steady, noisy, noisy];
        let relative = Goals {
            relative_error: Some(0.5),
            centroid_px: None,
            floor: 0.0,
        };
        // The first pass's estimates are the pilot the plan is made from.
        let refine = |pilot: &[PixelEstimate], now: &[PixelEstimate], goals: &Goals| {
            let counts = goals
                .centroid_px
                .map(|t| CentroidPlan::new(pilot, pilot.len(), t).counts(now, now.len(), 64));
            pixels_to_refine(now, now.len(), 64, goals, counts.as_deref())
        };
        assert_eq!(refine(&pixels, &pixels, &relative), vec![false; 6]);
        let both = Goals {
            centroid_px: Some(1e-3),
            ..relative
        };
        assert_eq!(refine(&pixels, &pixels, &both), vec![true; 6]);
        // A pixel at the ceiling takes no part.
        let mut capped = pixels.clone();
        capped[0].n = 64;
        let rest = vec![false, true, true, true, true, true];
        assert_eq!(refine(&pixels, &capped, &both), rest);
        // A generous centroid target is met already.
        let loose = Goals {
            centroid_px: Some(10.0),
            ..relative
        };
        assert_eq!(refine(&pixels, &pixels, &loose), vec![false; 6]);
        // A pixel's count comes from its neighbours' samples, not its own: a noisy pixel
        // among steady ones is not refined, its neighbour is.
        let lone = vec![noisy, steady, steady, steady, steady];
        let refined = vec![false, true, false, false, false];
        assert_eq!(refine(&lone, &lone, &both), refined);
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
        let goals = Goals {
            relative_error: Some(0.01),
            ..Goals::default()
        };
        let r = SamplingReport::summarise(&pixels, 2, 64, &goals, 1, 0);
        let var = a.variance_of_mean();
        assert!((r.flux_relative_error - (2.0 * var).sqrt() / 2.0).abs() < 1e-12);
        // ū = 1; each pixel is 0.5 px from it.
        assert!((r.cob_error_px[0] - (2.0 * 0.25 * var).sqrt() / 2.0).abs() < 1e-12);
        assert_eq!(r.cob_error_px[1], 0.0);
        // ū_w = 1 too; sensitivity 2·1·0.5 / W, W = 2.
        assert!((r.iwc_error_px[0] - (2.0 * 0.25 * var).sqrt()).abs() < 1e-12);
        assert_eq!(r.mean_spp, 4.0);
        assert_eq!(r.pixels_at_ceiling, 0);
    }
}
