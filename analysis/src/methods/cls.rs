//! CLS, correlation with Lambertian spheres (the method of ESA's Hera mission).
//!
//! 1. Radius guess from the lit pixel count: `R₀ = sqrt(n_px / (δ π))`, `δ = (1 + cos α) / 2`.
//! 2. Coarse search: on a box-downsampled crop of the body (radius ≈ 32 px there), NCC
//!    (equation 4, by FFT and summed-area tables) with closed-form Lambertian sphere templates
//!    of radii `R₀ · e^{0.05 k}`, `k = −7..=7` (0.70 R₀ … 1.42 R₀), under the known lighting.
//!    The best (placement, radius) is refined by a quadric fit over placements and a parabola
//!    over log-radius.
//! 3. Fine search at full resolution: templates re-rendered with the sphere centre at the
//!    current sub-pixel estimate, NCC evaluated directly over a small window of placements,
//!    quadric peak refinement; radius refined by parabolas over ±2 % and then ±0.5 %.
//!
//! With the focal length known (`Context::f_px`) the templates are the sphere seen through the
//! pinhole on the boresight, else from infinitely far away.
//!
//! In [`Mode::Binary`] (`cls-bin`, the paper's Fig. 1b) both the image and the templates are
//! binarised before correlating.
//!
//! # Choices, and which are the paper's
//!
//! The paper's: the R₀ guess from the lit pixel count, Lambertian sphere templates under the
//! known lighting, NCC (its equation 4) as the score, the best score over placements and radii
//! as the answer, and (for `cls-bin`) binarised image and templates. The paper is silent on the
//! rest, which [`Config`] holds; its defaults are this project's, chosen by measurement:
//!
//! - [`Window::Body`]: the comparison window holds the whole body (its box from any centre in
//!   the box, and [`BODY_MARGIN`] of background). With a window barely larger than the sphere
//!   ([`Window::Tight`]) the NCC at a placement also depends on how much of the body the window
//!   cuts (`NCC = (c − a s/n) / sqrt(a(1 − a/n) · s(1 − s/n))` for a binary disc of area `a`
//!   overlapping the body by `c` in a window of `n` pixels holding `s` body pixels: `s` varies
//!   with the placement), which pulls the sphere toward placements that hide protrusions
//!   outside the window. With the body window `s` and `n` are constant, and for a given radius
//!   the best placement is the one of largest overlap `c`.
//! - [`Threshold::Silhouette`]: the image is cut at the detection threshold (its lit
//!   silhouette), the templates at the same fraction of their bright level (the 99th
//!   percentile of the lit pixels) as that threshold is of the image's. Cut at Otsu's level, the
//!   principled renders at phase 0 keep only their brightly lit facets: the dark limb band and
//!   the shaded slopes drop out, and the binary image is a ragged bright core whose centre
//!   wanders from the body's.
//! - Radius family `R₀·e^{0.05 k}`, `k = −7..=7`: a finer (0.025, ±14) or coarser (0.1, ±4)
//!   family changes the layer-1 median by under 0.1 px (the fine stage refines the radius).
//!
//! Measured on the cube at the paper's setup (1024², 10°, principled, phase 0, bounding sphere
//! at 0.8 of the frame, views from +x/+y/+z): centre-of-mass error (CEE, px) over layer 1 (29
//! models × 3 views), its x views, (1,8,2) x/y/z, and 9-5-5, 9-6-4, 9-1-9 (three views each):
//!
//! | `cls-bin` window, threshold | L1 median / max | L1 x median | (1,8,2)       | L9 (3) median / max |
//! |-----------------------------|-----------------|-------------|---------------|---------------------|
//! | tight, Otsu (before)        | 13.1 / 69.6     | 16.6        | 16.5 32.3 13.3 | 102.3 / 198.9      |
//! | body, Otsu                  | 10.9 / 41.6     | 16.6        | 13.0 11.7 8.1 | 33.0 / 89.4         |
//! | tight, silhouette           | 9.8 / 76.6      | 8.7         | 21.7 11.4 6.6 | 166.8 / 192.0       |
//! | **body, silhouette** (kept) | 7.8 / 44.4      | 7.5         | 11.7 5.6 5.8  | 35.9 / 68.4         |
//! | `cls` (grey), tight         | 8.7 / 44.5      | 7.0         | 10.4 13.7 6.4 | 25.5 / 200.3        |
//! | `cls` (grey), body (kept)   | 7.6 / 23.9      | 7.2         | 8.3 5.8 6.5   | 20.2 / 74.4         |
//! | `cob`, for reference        | 7.6 / 29.1      | 7.4         | 6.9 5.8 4.1   | 6.4 / 26.4          |
//!
//! On these near-spherical bodies CLS now does as well as the centre of brightness: what is
//! left is mostly the offset between the silhouette's centre and the centre of mass of an
//! irregular body, which no fit of a sphere to the image can see. The paper's ≤ 3 px at
//! (1,8,2) is below our CoB's error there (6.9 / 5.8 / 4.1 px), so the remaining difference
//! lies in the models or the truth, not in CLS.

//!
//! # Cost
//!
//! On the paper study's 1024² images most of CLS's time is the fine stage: about ten
//! full-resolution templates per image, each rendered and then scored at a few dozen
//! placements. The templates are rendered over the sphere's box only (the body window around it
//! is 0: [`LambertSphere::lit_box`]) and kept as runs of non-zero pixels ([`RunTemplate`]), so a
//! score costs the sphere's pixels (grey) or one summed-area difference per run (binary), the
//! window's own sums coming from a summed-area table of a crop around the body; the compared
//! image is read from the frame where the crop does not reach, never built in full. Over the
//! 27 images of nine cube models (spp 4), this moved `cls` by at most 2·10⁻⁶ px (rounding), and
//! `cls-bin` by at most 0.014 px on 4 of them (≤ 10⁻¹¹ px on the others): with both images binary
//! the numerator is now an exact count, so placements of equal overlap score exactly equal and
//! the last of the equal best in the window's order wins (as `max_by` picks), where rounding noise of the summation chose
//! before. The errors (CEE) of `cls-bin` are several pixels, and the choice among equal scores
//! is arbitrary in both forms.
//!
//! The template render computes, per row, the interval of pixels surely inside the limb band
//! and samples it in one loop without tests (it vectorises), the same bits as pixel by pixel;
//! the runs' mean and norm are summed with four accumulators. Over the same 27 images this
//! moved `cls` by at most 9.3·10⁻⁷ px in the centre and 1.5·10⁻⁶ px in the radius, `cls-bin`
//! by at most 9·10⁻¹² px (centre) and 1.2·10⁻⁸ px (radius): rounding of those sums, seen through
//! the parabolas of the fine search. Instructions for all six methods on 5-5-5_y: 1.856 G →
//! 1.754 G (callgrind).
//!
//! The template render and the run scores and sums run compiled for AVX2 where the CPU has it
//! ([`crate::simd`]): the same operations in the same order, so the same bits; the fine
//! stage's crop of the compared image is filled row by row. Over 36 images of twelve cube
//! models (spp 4) no estimate moved; the whole `analyze` run of the six methods on 5-5-5 y (4
//! spp) went from 2.07 G to 1.67 G instructions (callgrind).

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use rayon::prelude::*;

use super::shared;
use super::{Context, Estimate, Method};
use crate::error::Refusal;
use crate::image_io::Image;
use crate::lighting::Lighting;
use crate::ncc::{
    DirectImage, PreparedImage, PreparedTemplate, RunTemplate, ncc_maps, parabola_vertex,
    refine_peak,
};
use crate::segment::otsu_threshold;
use crate::sphere::{LambertSphere, Projection};

/// Grey-level or binarised correlation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Mode {
    Grey,
    Binary,
}

/// How the image is binarised in [`Mode::Binary`] (and so the level the templates are cut at).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Threshold {
    /// Otsu's threshold over the body's box; templates cut at the same fraction of their
    /// bright level.
    Otsu,
    /// The detection threshold (just above the background): the image becomes the body's
    /// lit silhouette; templates cut at the same fraction of their bright level.
    Silhouette,
}

/// The window over which image and template are compared.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Window {
    /// The template's own square, just larger than the sphere (the largest sphere of the
    /// family at the coarse stage, the sphere + 3 px at the fine stage): the window cuts the
    /// body wherever it reaches beyond the sphere.
    Tight,
    /// A square holding the whole body (and a background margin) at every placement
    /// searched: the score depends on the sphere's overlap with the body, not on which parts
    /// of the body the window happens to cut.
    Body,
}

/// The choices of a CLS run; [`Config::default`] is the form measured best here (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Config {
    /// Image binarisation ([`Mode::Binary`] only).
    pub threshold: Threshold,
    /// Comparison window.
    pub window: Window,
    /// Log-radius step of the coarse template family.
    pub log_step: f64,
    /// Half-width of the coarse family in steps (radii `R₀·e^{±k·log_step}`).
    pub half_steps: i32,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            threshold: Threshold::Silhouette,
            window: Window::Body,
            log_step: 0.05,
            half_steps: 7,
        }
    }
}

/// Radius of the body at the coarse scale, in coarse pixels.
const COARSE_RADIUS: f64 = 32.0;
/// Sub-samples per pixel side at the limb when rendering templates.
const SUPERSAMPLE: usize = 4;
/// Template spectra kept between calls (cleared when full).
const CACHE_CAPACITY: usize = 512;
/// Most bytes of template spectra kept between calls (cleared when full): a study with many
/// lightings (a phase sweep) otherwise fills the count with large spectra.
const CACHE_BYTES: usize = 1 << 30;

/// Bytes of one cached template's spectrum (one complex f64 plane of the FFT size).
fn entry_bytes(key: &TemplateKey) -> usize {
    key.fft.0 * key.fft.1 * 16
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
struct TemplateKey {
    mode: Mode,
    radius_e4: i64,
    phase_e4: i64,
    azimuth_e4: i64,
    level_e4: i64,
    f_e4: i64,
    size: usize,
    fft: (usize, usize),
}

/// Correlation with Lambertian spheres.
pub struct Cls {
    mode: Mode,
    config: Config,
    cache: Mutex<HashMap<TemplateKey, Arc<PreparedTemplate>>>,
}

impl Cls {
    /// CLS in `mode` with the default choices.
    pub fn new(mode: Mode) -> Self {
        Self::with_config(mode, Config::default())
    }

    /// CLS in `mode` with the given choices.
    pub fn with_config(mode: Mode, config: Config) -> Self {
        Self {
            mode,
            config,
            cache: Mutex::new(HashMap::new()),
        }
    }

    fn coarse_template(
        &self,
        key: TemplateKey,
        radius: f64,
        projection: Projection,
        lighting: &Lighting,
        level: Option<f64>,
    ) -> Arc<PreparedTemplate> {
        if let Some(t) = self
            .cache
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .get(&key)
        {
            return t.clone();
        }
        let half = key.size as f64 / 2.0;
        let mut t = LambertSphere::new((half, half), radius, projection, lighting, SUPERSAMPLE)
            .image(key.size, key.size);
        if let Some(level) = level {
            binarise_template(&mut t, level);
        }
        let prepared = Arc::new(PreparedTemplate::new(&t, key.fft));
        let mut cache = self.cache.lock().unwrap_or_else(|e| e.into_inner());
        let bytes: usize = cache.keys().map(entry_bytes).sum();
        if cache.len() >= CACHE_CAPACITY || bytes + entry_bytes(&key) > CACHE_BYTES {
            cache.clear();
        }
        cache.insert(key, prepared.clone());
        prepared
    }
}

impl Method for Cls {
    fn name(&self) -> &'static str {
        match self.mode {
            Mode::Grey => "cls",
            Mode::Binary => "cls-bin",
        }
    }

    fn estimate(&self, image: &Image, ctx: &Context) -> Result<Estimate, Refusal> {
        let facts = shared::facts(image);
        let det = facts.detection()?;
        let lighting = ctx.lighting.ok_or(Refusal::MissingLighting)?;
        let delta = lighting.lit_fraction();
        if delta < 1e-3 {
            return Err(Refusal::Unlit);
        }
        let r0 = (det.lit_pixels as f64 / (delta * std::f64::consts::PI)).sqrt();
        if r0 < 2.0 {
            return Err(Refusal::TooSmall);
        }

        // The image the templates are compared with: background removed, or binarised.
        let bg = det.stats.background;
        let region = det.bbox.grown(2, image.width, image.height);
        // Binarised templates are cut at the same fraction of their bright level (the 99th
        // percentile of the lit pixels, robust to noise in the peak) as the image is.
        let cut = match self.config.threshold {
            Threshold::Otsu => otsu_threshold(image, region),
            Threshold::Silhouette => det.detect_threshold,
        };
        let level = (self.mode == Mode::Binary).then(|| {
            let lit = (region.y0..region.y1)
                .flat_map(|j| image.row(j)[region.x0..region.x1].iter().copied())
                .filter(|&x| x > det.detect_threshold);
            (((cut - bg) / (bright_level(lit) - bg)) as f64).max(0.0)
        });
        // Crop with room for the largest template anywhere over the body (and a walk around it);
        // pixels beyond the image are background (0).
        let (log_step, half_steps) = (self.config.log_step, self.config.half_steps);
        let r_max = r0 * (log_step * half_steps as f64).exp();
        // With the body window, every window holds the whole box of the body (plus a margin of
        // background) from any centre inside that box.
        let body_extent = match self.config.window {
            Window::Tight => 0.0,
            Window::Body => det.bbox.width().max(det.bbox.height()) as f64 + BODY_MARGIN,
        };
        let margin = (1.2 * r_max.max(body_extent)).ceil() as isize + 16;
        let (ox, oy) = (det.bbox.x0 as isize - margin, det.bbox.y0 as isize - margin);
        let (ww, wh) = (
            det.bbox.width() + 2 * margin as usize,
            det.bbox.height() + 2 * margin as usize,
        );
        let work = Work {
            image,
            mode: self.mode,
            background: bg,
            cut,
            origin: (ox, oy),
            width: ww,
            height: wh,
        };

        // Coarse search over placements and radii.
        let s = ((r0 / COARSE_RADIUS).round() as usize).max(1);
        let sf = s as f64;
        let half_c = (r_max.max(body_extent) / sf + 2.0).ceil() as isize;
        let size_c = 2 * half_c as usize;
        let cx0 = det.bbox.x0 as isize / s as isize - half_c - 1;
        let cy0 = det.bbox.y0 as isize / s as isize - half_c - 1;
        let cx1 = det.bbox.x1.div_ceil(s) as isize + half_c + 1;
        let cy1 = det.bbox.y1.div_ceil(s) as isize + half_c + 1;
        let size = ((cx1 - cx0) as usize, (cy1 - cy0) as usize);
        let coarse = downsample(&work, s, (cx0, cy0), size);
        let prepared = PreparedImage::new(&coarse);
        let quant = |x: f64| (x * 1e4).round() as i64;
        // With a known focal length the templates are seen in perspective (on the boresight).
        let projection = ctx
            .f_px
            .filter(|f| *f > 0.0)
            .map_or(Projection::Orthographic, |f_px| Projection::Perspective {
                f_px,
            });
        let coarse_projection = match projection {
            Projection::Perspective { f_px } => Projection::Perspective { f_px: f_px / sf },
            other => other,
        };
        let radii: Vec<f64> = (-half_steps..=half_steps)
            .map(|k| r0 * (log_step * k as f64).exp())
            .collect();
        let templates: Vec<Arc<PreparedTemplate>> = radii
            .iter()
            .map(|&r| {
                let key = TemplateKey {
                    mode: self.mode,
                    radius_e4: quant(r / sf),
                    phase_e4: quant(lighting.phase_deg),
                    azimuth_e4: quant(lighting.azimuth_deg),
                    f_e4: match coarse_projection {
                        Projection::Perspective { f_px } => quant(f_px),
                        Projection::Orthographic => 0,
                    },
                    level_e4: level.map_or(0, quant),
                    size: size_c,
                    fft: prepared.fft_size(),
                };
                self.coarse_template(key, r / sf, coarse_projection, &lighting, level)
            })
            .collect();
        let refs: Vec<&PreparedTemplate> = templates.iter().map(|t| &**t).collect();
        let maps = ncc_maps(&prepared, &refs);
        let peaks: Vec<(usize, usize, f64)> = maps.iter().map(|m| m.argmax()).collect();
        let k_best = (0..peaks.len())
            .max_by(|&a, &b| peaks[a].2.total_cmp(&peaks[b].2))
            .expect("non-empty family");
        if peaks[k_best].2.is_nan() || peaks[k_best].2 <= 0.0 {
            return Err(Refusal::NoCorrelation);
        }
        let dk = if k_best > 0 && k_best + 1 < peaks.len() {
            parabola_vertex(peaks[k_best - 1].2, peaks[k_best].2, peaks[k_best + 1].2)
        } else {
            0.0
        };
        let mut radius = radii[k_best] * (log_step * dk).exp();
        let (px, py, _) = peaks[k_best];
        let (dx, dy, _) = refine_peak(&maps[k_best].neighbourhood(px, py));
        let mut u = sf * ((cx0 + px as isize + half_c) as f64 + dx);
        let mut v = sf * ((cy0 + py as isize + half_c) as f64 + dy);

        // Fine search at full resolution.
        // The fine window: the sphere and 3 px, or (body window) the whole box of the body
        // from the coarse centre, and a margin.
        let body_half = match self.config.window {
            Window::Tight => 0,
            Window::Body => {
                let (bx, by) = (
                    (u - det.bbox.x0 as f64)
                        .abs()
                        .max((det.bbox.x1 as f64 - u).abs()),
                    (v - det.bbox.y0 as f64)
                        .abs()
                        .max((det.bbox.y1 as f64 - v).abs()),
                );
                (bx.max(by) + BODY_MARGIN).ceil() as isize
            }
        };
        // The placements the fine search is expected to visit (a larger sphere's window, a walk
        // of a few pixels) read a crop of the compared image with its summed-area tables; any
        // other reads the image itself, more slowly.
        let reach = body_half.max((1.25 * radius + 3.0).ceil() as isize) + FINE_WALK;
        let crop = (
            u.floor() as isize - reach - ox,
            v.floor() as isize - reach - oy,
        );
        let side = 2 * reach as usize + 1;
        let fine = Fine {
            direct: DirectImage::new(work.crop(crop, side)),
            crop,
            work,
            body_half,
            origin: (ox, oy),
            projection,
            lighting: &lighting,
            binary: level,
        };
        let (fu, fv, _) = fine.centre(radius, u, v, 2);
        (u, v) = (fu, fv);
        for h in [0.02, 0.005] {
            radius = fine.radius(radius, u, v, h);
            let (fu, fv, _) = fine.centre(radius, u, v, 1);
            (u, v) = (fu, fv);
        }
        if !(u.is_finite() && v.is_finite() && radius.is_finite()) {
            return Err(Refusal::FitFailed);
        }
        Ok(Estimate {
            u,
            v,
            radius_px: Some(radius),
            background: None,
            range: None,
        })
    }
}

/// How far (px) the fine search is expected to move its placements: the crop it reads quickly.
const FINE_WALK: isize = 24;

/// The compared image (background removed, or binarised) over the work area: pixel `(i, j)` is
/// the image's absolute pixel `(i + origin.0, j + origin.1)`; pixels beyond the image, or beyond
/// the `width × height` work area, are 0.
struct Work<'a> {
    image: &'a Image,
    mode: Mode,
    background: f32,
    /// The binarisation level ([`Mode::Binary`]).
    cut: f32,
    origin: (isize, isize),
    width: usize,
    height: usize,
}

impl Work<'_> {
    #[inline]
    fn get(&self, i: isize, j: isize) -> f32 {
        if i < 0 || j < 0 || i as usize >= self.width || j as usize >= self.height {
            return 0.0;
        }
        let (x, y) = (i + self.origin.0, j + self.origin.1);
        if x < 0 || y < 0 || x as usize >= self.image.width || y as usize >= self.image.height {
            return 0.0;
        }
        self.value(self.image.get(x as usize, y as usize))
    }

    /// The `side × side` image whose pixel `(i, j)` is `get(x0 + i, y0 + j)`, filled row by
    /// row from the frame's rows (the same values as pixel by pixel).
    fn crop(&self, (x0, y0): (isize, isize), side: usize) -> Image {
        let mut out = Image::zeros(side, side);
        let (ox, oy) = self.origin;
        let image = self.image;
        // Columns of the crop inside both the work area and the frame.
        let lo = 0isize.max(-x0).max(-(x0 + ox));
        let hi = (side as isize)
            .min(self.width as isize - x0)
            .min(image.width as isize - x0 - ox);
        if lo >= hi {
            return out;
        }
        let (lo, hi) = (lo as usize, hi as usize);
        for j in 0..side {
            let wj = y0 + j as isize;
            let y = wj + oy;
            if wj < 0 || wj as usize >= self.height || y < 0 || y as usize >= image.height {
                continue;
            }
            let x = (x0 + ox + lo as isize) as usize;
            let src = &image.row(y as usize)[x..x + (hi - lo)];
            for (dst, &v) in out.data[j * side + lo..j * side + hi].iter_mut().zip(src) {
                *dst = self.value(v);
            }
        }
        out
    }

    #[inline]
    fn value(&self, v: f32) -> f32 {
        match self.mode {
            Mode::Grey => v - self.background,
            Mode::Binary => (v > self.cut) as u8 as f32,
        }
    }
}

/// Background margin around the body's box in the body window, in pixels.
pub const BODY_MARGIN: f64 = 16.0;

/// Quantile of the lit pixels used as their bright level.
const BRIGHT_QUANTILE: f64 = 0.99;

/// The [`BRIGHT_QUANTILE`] quantile of `values` (0 when empty): the value of rank
/// `⌊0.99 n⌋` (from 0) in `f32::total_cmp` order.
///
/// Found by a histogram of the top 16 bits of the values' order-preserving keys and a selection
/// among the values of the bin holding that rank (one bin is about 1/128 of an octave wide):
/// the same value as selecting over all of them, in two passes.
fn bright_level(values: impl Iterator<Item = f32> + Clone) -> f32 {
    // Negative values: all bits flipped; others: the sign bit set.
    let key = |x: f32| {
        let b = x.to_bits();
        b ^ (((b as i32) >> 31) as u32 | 0x8000_0000)
    };
    let mut hist = vec![0u32; 1 << 16];
    let mut n = 0usize;
    for x in values.clone() {
        hist[(key(x) >> 16) as usize] += 1;
        n += 1;
    }
    if n == 0 {
        return 0.0;
    }
    let k = ((BRIGHT_QUANTILE * n as f64) as usize).min(n - 1);
    let (mut below, mut bin) = (0usize, 0u32);
    for (b, &c) in hist.iter().enumerate() {
        if below + c as usize > k {
            bin = b as u32;
            break;
        }
        below += c as usize;
    }
    let mut in_bin: Vec<f32> = values.filter(|&x| key(x) >> 16 == bin).collect();
    *in_bin.select_nth_unstable_by(k - below, f32::total_cmp).1
}

/// Sets template pixels to 1 above `level` times the bright level of its lit pixels, else 0.
fn binarise_template(t: &mut Image, level: f64) {
    let bright = bright_level(t.data.iter().copied().filter(|&x| x > 0.0));
    let cut = (level * bright as f64) as f32;
    for x in &mut t.data {
        *x = (*x > cut) as u8 as f32;
    }
}

/// The `width × height` image of `s × s` block means of `work` whose block `(0, 0)` starts at
/// absolute pixel `(s·x0, s·y0)`.
///
/// Only the pixels inside the image are read (the others are 0, and adding 0 changes no sum),
/// row by row in the order of the blocks.
fn downsample(
    work: &Work,
    s: usize,
    (x0, y0): (isize, isize),
    (width, height): (usize, usize),
) -> Image {
    let mut out = Image::zeros(width, height);
    let norm = 1.0 / (s * s) as f32;
    let si = s as isize;
    let (ox, oy) = work.origin;
    let image = work.image;
    // Work columns that hold image pixels: inside the work area and inside the image.
    let (wx0, wx1) = (
        (-ox).max(0),
        (work.width as isize).min(image.width as isize - ox),
    );
    for j in 0..height {
        for b in 0..si {
            let y = (y0 + j as isize) * si + b - oy;
            if y < 0 || y as usize >= work.height || y + oy < 0 || (y + oy) as usize >= image.height
            {
                continue;
            }
            let row = image.row((y + oy) as usize);
            for i in 0..width {
                let xs = (x0 + i as isize) * si - ox;
                let (a, e) = (xs.max(wx0), (xs + si).min(wx1));
                if a >= e {
                    continue;
                }
                let mut acc = 0.0;
                for x in a..e {
                    acc += work.value(row[(x + ox) as usize]);
                }
                out.data[j * width + i] += acc * norm;
            }
        }
    }
    out
}

/// The full-resolution stage: direct NCC over small windows of placements, with templates
/// rendered at the current sub-pixel centre.
struct Fine<'a> {
    /// The compared image, whose pixel `(0, 0)` is the absolute pixel `origin`.
    work: Work<'a>,
    /// A crop of `work` with its summed-area tables: its pixel `(0, 0)` is `work`'s `crop`.
    direct: DirectImage,
    crop: (isize, isize),
    /// The smallest half-side of the template window (0: the sphere and 3 px).
    body_half: isize,
    origin: (isize, isize),
    projection: Projection,
    lighting: &'a Lighting,
    /// In binary mode, the binarisation level as a fraction of the bright level.
    binary: Option<f64>,
}

impl Fine<'_> {
    /// The zero-mean template of `radius` with its sphere centre at `(half + fu, half + fv)`.
    fn template(&self, radius: f64, fu: f64, fv: f64) -> (RunTemplate, isize) {
        let half = ((radius + 3.0).ceil() as isize).max(self.body_half);
        let size = 2 * half as usize + 1;
        // The sphere's box of the template: every pixel beyond it is 0.
        let centre = (half as f64 + fu, half as f64 + fv);
        let (mut t, offset) =
            LambertSphere::new(centre, radius, self.projection, self.lighting, SUPERSAMPLE)
                .lit_box(size, size);
        if let Some(level) = self.binary {
            binarise_template(&mut t, level);
        }
        (RunTemplate::from_part(t, offset, (size, size)), half)
    }

    /// Equation 4 for template `t` placed with its top-left pixel on `work`'s pixel `(x0, y0)`.
    fn ncc(&self, t: &RunTemplate, x0: isize, y0: isize) -> f64 {
        let (cx, cy) = (x0 - self.crop.0, y0 - self.crop.1);
        if self.direct.holds(cx, cy, t.width, t.height) {
            self.direct.ncc_runs(t, cx as usize, cy as usize)
        } else {
            t.ncc_with(|a, b| self.work.get(x0 + a as isize, y0 + b as isize))
        }
    }

    /// The NCC-best centre near `(u, v)` for `radius`: a `(2k+1)²` window of placements
    /// (moved while its best lies on its edge), refined by a quadric; and the peak score.
    fn centre(&self, radius: f64, u: f64, v: f64, k: isize) -> (f64, f64, f64) {
        let (iu, iv) = (u.floor(), v.floor());
        let (t, half) = self.template(radius, u - iu, v - iv);
        let (bx, by) = (
            iu as isize - half - self.origin.0,
            iv as isize - half - self.origin.1,
        );
        let mut cache: HashMap<(isize, isize), f64> = HashMap::new();
        let score = |offsets: &[(isize, isize)], cache: &mut HashMap<(isize, isize), f64>| {
            let todo: Vec<(isize, isize)> = offsets
                .iter()
                .copied()
                .filter(|o| !cache.contains_key(o))
                .collect();
            let values: Vec<f64> = todo
                .par_iter()
                .map(|&(dx, dy)| self.ncc(&t, bx + dx, by + dy))
                .collect();
            cache.extend(todo.into_iter().zip(values));
        };
        let (mut cx, mut cy) = (0isize, 0isize);
        for _ in 0..8 {
            let window: Vec<(isize, isize)> = (-k..=k)
                .flat_map(|dy| (-k..=k).map(move |dx| (cx + dx, cy + dy)))
                .collect();
            score(&window, &mut cache);
            let best = window
                .iter()
                .copied()
                .max_by(|a, b| cache[a].total_cmp(&cache[b]))
                .expect("non-empty window");
            let on_edge = (best.0 - cx).abs() == k || (best.1 - cy).abs() == k;
            (cx, cy) = best;
            if !on_edge {
                break;
            }
        }
        let ring: Vec<(isize, isize)> = (-1..=1)
            .flat_map(|dy| (-1..=1).map(move |dx| (cx + dx, cy + dy)))
            .collect();
        score(&ring, &mut cache);
        let mut nb = [[0.0; 3]; 3];
        for (j, row) in nb.iter_mut().enumerate() {
            for (i, z) in row.iter_mut().enumerate() {
                *z = cache[&(cx + i as isize - 1, cy + j as isize - 1)];
            }
        }
        let (ox, oy, peak) = refine_peak(&nb);
        (u + (cx as f64 + ox), v + (cy as f64 + oy), peak)
    }

    /// The radius maximising the peak NCC, by a parabola in log-radius over `r·e^{±h}`
    /// (stepping outward while the best lies at an end).
    fn radius(&self, radius: f64, u: f64, v: f64, h: f64) -> f64 {
        let score = |m: i32| self.centre(radius * (h * m as f64).exp(), u, v, 1).2;
        let mut m = 0;
        let (mut lo, mut mid, mut hi) = (score(-1), score(0), score(1));
        for _ in 0..6 {
            if lo > mid && lo >= hi {
                m -= 1;
                (hi, mid) = (mid, lo);
                lo = score(m - 1);
            } else if hi > mid && hi > lo {
                m += 1;
                (lo, mid) = (mid, hi);
                hi = score(m + 1);
            } else {
                break;
            }
        }
        radius * (h * (m as f64 + parabola_vertex(lo, mid, hi))).exp()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The row-by-row crop holds the pixels that `Work::get` reads one by one, wherever the crop
    /// lies against the frame and the work area.
    #[test]
    fn crop_is_get_pixel_by_pixel() {
        let image = Image::from_fn(40, 30, |i, j| ((i * 7 + j * 13) % 17) as f32);
        for mode in [Mode::Grey, Mode::Binary] {
            let work = Work {
                image: &image,
                mode,
                background: 3.0,
                cut: 8.0,
                origin: (-5, 4),
                width: 38,
                height: 33,
            };
            for (crop, side) in [((0, 0), 10), ((-7, -3), 25), ((20, 10), 30), ((50, 0), 5)] {
                let c = work.crop(crop, side);
                for j in 0..side {
                    for i in 0..side {
                        let want = work.get(crop.0 + i as isize, crop.1 + j as isize);
                        assert_eq!(c.get(i, j).to_bits(), want.to_bits(), "{crop:?} ({i}, {j})");
                    }
                }
            }
        }
    }
}
