//! Zero-mean normalised cross-correlation (equation 4 of the study) of an image with a template
//! over every placement where the template lies inside the image:
//!
//! `NCC(p) = Σ (I − Ī_p)(T − T̄) / sqrt(Σ (I − Ī_p)² · Σ (T − T̄)²)`, `Ī_p` the image mean under
//! the template at placement `p`.
//!
//! The numerator is one FFT correlation with the zero-mean template (the `Ī_p` term vanishes
//! against it); the image term of the denominator comes from summed-area tables of `I` and `I²`.
//! A window of constant image (zero variance) scores 0.

use std::sync::Arc;

use rustfft::num_complex::Complex64;

use crate::fft::{Fft2, fast_len, plan};
use crate::image_io::Image;

/// NCC values over placements: entry `(x, y)` puts the template's top-left pixel on image pixel
/// `(x, y)`; `width = W − w + 1`, `height = H − h + 1`.
#[derive(Debug, Clone)]
pub struct NccMap {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f64>,
}

impl NccMap {
    #[inline]
    pub fn get(&self, x: usize, y: usize) -> f64 {
        self.data[y * self.width + x]
    }

    /// The best placement and its score.
    pub fn argmax(&self) -> (usize, usize, f64) {
        let (k, v) = self
            .data
            .iter()
            .enumerate()
            .fold((0, f64::NEG_INFINITY), |best, (k, &v)| {
                if v > best.1 { (k, v) } else { best }
            });
        (k % self.width, k / self.width, v)
    }

    /// The 3×3 neighbourhood of `(x, y)`, edges clamped.
    pub fn neighbourhood(&self, x: usize, y: usize) -> [[f64; 3]; 3] {
        let mut out = [[0.0; 3]; 3];
        for (dy, row) in out.iter_mut().enumerate() {
            for (dx, v) in row.iter_mut().enumerate() {
                let xx = (x + dx).saturating_sub(1).min(self.width - 1);
                let yy = (y + dy).saturating_sub(1).min(self.height - 1);
                *v = self.get(xx, yy);
            }
        }
        out
    }
}

/// An image made ready for correlation: its spectrum (zero-padded to a fast FFT size) and its
/// summed-area tables.
pub struct PreparedImage {
    pub width: usize,
    pub height: usize,
    fft: Arc<Fft2>,
    spectrum: Vec<Complex64>,
    sat: SummedArea,
}

impl PreparedImage {
    pub fn new(image: &Image) -> Self {
        let (fh, fw) = (fast_len(image.height), fast_len(image.width));
        let fft = plan(fh, fw);
        let mut spectrum = vec![Complex64::default(); fh * fw];
        for j in 0..image.height {
            for (i, &x) in image.row(j).iter().enumerate() {
                spectrum[j * fw + i].re = x as f64;
            }
        }
        let mut scratch = vec![Complex64::default(); fh * fw];
        fft.forward(&mut spectrum, &mut scratch);
        Self {
            width: image.width,
            height: image.height,
            fft,
            spectrum,
            sat: SummedArea::new(image),
        }
    }

    /// The FFT grid `(height, width)` templates must be prepared for.
    pub fn fft_size(&self) -> (usize, usize) {
        (self.fft.height, self.fft.width)
    }
}

/// A zero-mean template's conjugate spectrum on a given FFT grid.
pub struct PreparedTemplate {
    pub width: usize,
    pub height: usize,
    fft_size: (usize, usize),
    conj_spectrum: Vec<Complex64>,
    /// `sqrt(Σ (T − T̄)²)`.
    norm: f64,
}

impl PreparedTemplate {
    pub fn new(template: &Image, fft_size: (usize, usize)) -> Self {
        let (fh, fw) = fft_size;
        assert!(
            template.width <= fw && template.height <= fh,
            "template larger than FFT grid"
        );
        let zm = ZeroMean::new(template);
        let mut spectrum = vec![Complex64::default(); fh * fw];
        for j in 0..zm.height {
            for i in 0..zm.width {
                spectrum[j * fw + i].re = zm.data[j * zm.width + i];
            }
        }
        let mut scratch = vec![Complex64::default(); fh * fw];
        plan(fh, fw).forward(&mut spectrum, &mut scratch);
        for c in &mut spectrum {
            *c = c.conj();
        }
        Self {
            width: template.width,
            height: template.height,
            fft_size,
            conj_spectrum: spectrum,
            norm: zm.norm,
        }
    }
}

/// NCC maps of `image` with each template (two templates share one inverse FFT, as the real and
/// imaginary parts of one complex correlation).
pub fn ncc_maps(image: &PreparedImage, templates: &[&PreparedTemplate]) -> Vec<NccMap> {
    let (fh, fw) = image.fft_size();
    let n = fh * fw;
    let scale = 1.0 / n as f64;
    let mut buf = vec![Complex64::default(); n];
    let mut scratch = vec![Complex64::default(); n];
    let mut out = Vec::with_capacity(templates.len());
    for pair in templates.chunks(2) {
        for t in pair {
            assert_eq!(
                t.fft_size,
                (fh, fw),
                "template prepared for another FFT grid"
            );
        }
        let i = Complex64::new(0.0, 1.0);
        match pair {
            [a, b] => {
                for (k, c) in buf.iter_mut().enumerate() {
                    let s = image.spectrum[k];
                    *c = s * a.conj_spectrum[k] + i * (s * b.conj_spectrum[k]);
                }
            }
            [a] => {
                for (k, c) in buf.iter_mut().enumerate() {
                    *c = image.spectrum[k] * a.conj_spectrum[k];
                }
            }
            _ => unreachable!(),
        }
        image.fft.inverse(&mut buf, &mut scratch);
        out.push(normalise(image, pair[0], &buf, fw, scale, |c| c.re));
        if let [_, b] = pair {
            out.push(normalise(image, b, &buf, fw, scale, |c| c.im));
        }
    }
    out
}

fn normalise(
    image: &PreparedImage,
    t: &PreparedTemplate,
    corr: &[Complex64],
    fw: usize,
    scale: f64,
    part: impl Fn(&Complex64) -> f64,
) -> NccMap {
    let (mw, mh) = (image.width + 1 - t.width, image.height + 1 - t.height);
    let k = (t.width * t.height) as f64;
    let mut data = Vec::with_capacity(mw * mh);
    for y in 0..mh {
        for x in 0..mw {
            let (s1, s2) = image.sat.window(x, y, t.width, t.height);
            let var = s2 - s1 * s1 / k;
            let num = part(&corr[y * fw + x]) * scale;
            data.push(score(num, var, s2, t.norm));
        }
    }
    NccMap {
        width: mw,
        height: mh,
        data,
    }
}

#[inline]
fn score(num: f64, var_image: f64, sum_sq: f64, norm_t: f64) -> f64 {
    if var_image <= 1e-12 * sum_sq || var_image <= 0.0 || norm_t <= 0.0 {
        0.0
    } else {
        (num / (var_image.sqrt() * norm_t)).clamp(-1.0, 1.0)
    }
}

/// Summed-area tables of `I` and `I²` (`(W+1) × (H+1)`, a zero first row and column).
struct SummedArea {
    stride: usize,
    s1: Vec<f64>,
    s2: Vec<f64>,
}

impl SummedArea {
    fn new(image: &Image) -> Self {
        let stride = image.width + 1;
        let mut s1 = vec![0.0; stride * (image.height + 1)];
        let mut s2 = vec![0.0; stride * (image.height + 1)];
        for j in 0..image.height {
            let (mut r1, mut r2) = (0.0, 0.0);
            for (i, &x) in image.row(j).iter().enumerate() {
                let x = x as f64;
                r1 += x;
                r2 += x * x;
                let k = (j + 1) * stride + i + 1;
                s1[k] = s1[k - stride] + r1;
                s2[k] = s2[k - stride] + r2;
            }
        }
        Self { stride, s1, s2 }
    }

    /// `(Σ I, Σ I²)` over the `w × h` window with top-left pixel `(x, y)`.
    #[inline]
    fn window(&self, x: usize, y: usize, w: usize, h: usize) -> (f64, f64) {
        let (a, b) = (y * self.stride + x, y * self.stride + x + w);
        let (c, d) = ((y + h) * self.stride + x, (y + h) * self.stride + x + w);
        (
            self.s1[d] - self.s1[b] - self.s1[c] + self.s1[a],
            self.s2[d] - self.s2[b] - self.s2[c] + self.s2[a],
        )
    }
}

/// A template less its mean, for direct evaluation at chosen placements.
#[derive(Debug, Clone)]
pub struct ZeroMean {
    pub width: usize,
    pub height: usize,
    pub data: Vec<f64>,
    pub norm: f64,
}

impl ZeroMean {
    pub fn new(template: &Image) -> Self {
        let n = template.data.len() as f64;
        let mean = template.data.iter().map(|&x| x as f64).sum::<f64>() / n;
        let data: Vec<f64> = template.data.iter().map(|&x| x as f64 - mean).collect();
        let norm = data.iter().map(|x| x * x).sum::<f64>().sqrt();
        Self {
            width: template.width,
            height: template.height,
            data,
            norm,
        }
    }
}

/// An image with its summed-area tables, for direct NCC at chosen placements.
pub struct DirectImage {
    pub image: Image,
    sat: SummedArea,
}

impl DirectImage {
    pub fn new(image: Image) -> Self {
        let sat = SummedArea::new(&image);
        Self { image, sat }
    }

    /// Equation 4 at one placement (top-left pixel `(x0, y0)`); pixels outside the image read
    /// as 0. The same value as [`ncc_at`], with the window sums from the summed-area tables.
    pub fn ncc(&self, t: &ZeroMean, x0: isize, y0: isize) -> f64 {
        let inside = x0 >= 0
            && y0 >= 0
            && x0 as usize + t.width <= self.image.width
            && y0 as usize + t.height <= self.image.height;
        if !inside {
            return ncc_at(&self.image, t, x0, y0, 0.0);
        }
        let (x0, y0) = (x0 as usize, y0 as usize);
        let (s1, s2) = self.sat.window(x0, y0, t.width, t.height);
        let mut num = 0.0;
        for b in 0..t.height {
            let row = &self.image.row(y0 + b)[x0..x0 + t.width];
            num += dot(row, &t.data[b * t.width..(b + 1) * t.width]);
        }
        let k = (t.width * t.height) as f64;
        score(num, s2 - s1 * s1 / k, s2, t.norm)
    }

    /// Whether the `w × h` window with top-left pixel `(x0, y0)` lies inside the image.
    pub fn holds(&self, x0: isize, y0: isize, w: usize, h: usize) -> bool {
        x0 >= 0
            && y0 >= 0
            && x0 as usize + w <= self.image.width
            && y0 as usize + h <= self.image.height
    }

    /// Equation 4 at one placement (top-left pixel `(x0, y0)`, the window inside the image:
    /// [`DirectImage::holds`]) of a [`RunTemplate`]; the same value as [`DirectImage::ncc`] with
    /// the template's [`ZeroMean`], to rounding.
    ///
    /// On a CPU with AVX2 it runs compiled for it: the same operations in the same order (four
    /// `f64` accumulators are one AVX2 register), so the same bits.
    pub fn ncc_runs(&self, t: &RunTemplate, x0: usize, y0: usize) -> f64 {
        #[cfg(target_arch = "x86_64")]
        if crate::simd::avx2() {
            // SAFETY: `simd::avx2` checked that the CPU has AVX2.
            return unsafe { x86::ncc_runs_avx2(self, t, x0, y0) };
        }
        self.ncc_runs_baseline(t, x0, y0)
    }

    /// [`DirectImage::ncc_runs`] for the crate's baseline instruction set.
    fn ncc_runs_baseline(&self, t: &RunTemplate, x0: usize, y0: usize) -> f64 {
        self.ncc_runs_with(t, x0, y0, dot32)
    }

    /// [`DirectImage::ncc_runs`] with the dot product `dot` of a grey run (inlined into the
    /// AVX2 kernel).
    #[inline(always)]
    fn ncc_runs_with(
        &self,
        t: &RunTemplate,
        x0: usize,
        y0: usize,
        dot: impl Fn(&[f32], &[f32]) -> f64,
    ) -> f64 {
        let (s1, s2) = self.sat.window(x0, y0, t.width, t.height);
        let mut sum = 0.0;
        if t.binary {
            for &(j, i0, i1, _) in &t.runs {
                sum += self.sat.window(x0 + i0, y0 + j, i1 - i0, 1).0;
            }
        } else {
            for &(j, i0, i1, off) in &t.runs {
                let row = &self.image.row(y0 + j)[x0 + i0..x0 + i1];
                sum += dot(row, &t.values[off..off + (i1 - i0)]);
            }
        }
        let k = (t.width * t.height) as f64;
        score(sum - t.mean * s1, s2 - s1 * s1 / k, s2, t.norm)
    }
}

/// A template for direct NCC at chosen placements, kept as the runs of its non-zero pixels
/// along rows: equation 4's numerator `Σ I·(T − T̄)` is `Σ I·T − T̄·Σ I`, the first sum over the
/// runs only and the second from the image's summed-area table, so a template whose sphere
/// covers part of its window (CLS's body window) costs its sphere's pixels, and a binary one
/// (every non-zero pixel 1) costs one summed-area difference per run.
#[derive(Debug, Clone)]
pub struct RunTemplate {
    pub width: usize,
    pub height: usize,
    /// `(row, first column, end column, offset of the first value in `values`)`.
    runs: Vec<(usize, usize, usize, usize)>,
    /// The part's pixels, row-major: the runs' values among them.
    values: Vec<f32>,
    /// Every non-zero pixel is 1.
    binary: bool,
    mean: f64,
    /// `sqrt(Σ (T − T̄)²)` over the whole template, as [`ZeroMean::norm`].
    pub norm: f64,
}

impl RunTemplate {
    pub fn new(template: &Image) -> Self {
        Self::from_part(template.clone(), (0, 0), (template.width, template.height))
    }

    /// The `width × height` template that is 0 outside `part`, whose pixel `(0, 0)` is the
    /// template's `offset`; the cost goes with the part's size. The mean is the whole
    /// template's and the norm adds the pixels outside the part as one term, both summed with
    /// four accumulators (equal to rounding).
    pub fn from_part(part: Image, offset: (usize, usize), (width, height): (usize, usize)) -> Self {
        assert!(
            offset.0 + part.width <= width && offset.1 + part.height <= height,
            "part outside the template"
        );
        let n = (width * height) as f64;
        let (sum, _) = sums(&part.data, 0.0);
        let mean = sum / n;
        // `Σ (T − T̄)²`: the part's pixels (its zeros among them), and the pixels outside it.
        let (_, part_sq) = sums(&part.data, mean);
        let outside = (width * height - part.data.len()) as f64;
        let sum_sq = part_sq + outside * mean * mean;
        let binary = part
            .data
            .chunks(BLOCK)
            .all(|b| b.iter().fold(true, |acc, &x| acc & (x == 0.0 || x == 1.0)));
        let mut runs = Vec::new();
        let w = part.width;
        for j in 0..part.height {
            let row = part.row(j);
            let mut i = 0;
            while let Some(i0) = find_from(row, i, false) {
                i = find_from(row, i0, true).unwrap_or(w);
                runs.push((j + offset.1, i0 + offset.0, i + offset.0, j * w + i0));
            }
        }
        Self {
            width,
            height,
            runs,
            values: part.data,
            binary,
            mean,
            norm: sum_sq.sqrt(),
        }
    }

    /// Equation 4 at a placement whose image pixels are given one by one (`pixel(a, b)` under
    /// template pixel `(a, b)`): the slow path, for placements partly outside a
    /// [`DirectImage`].
    pub fn ncc_with(&self, pixel: impl Fn(usize, usize) -> f32) -> f64 {
        let (mut s1, mut s2) = (0.0, 0.0);
        for b in 0..self.height {
            for a in 0..self.width {
                let v = pixel(a, b) as f64;
                s1 += v;
                s2 += v * v;
            }
        }
        let mut sum = 0.0;
        for &(j, i0, i1, off) in &self.runs {
            for (a, &t) in (i0..i1).zip(&self.values[off..off + (i1 - i0)]) {
                sum += pixel(a, j) as f64 * t as f64;
            }
        }
        let k = (self.width * self.height) as f64;
        score(sum - self.mean * s1, s2 - s1 * s1 / k, s2, self.norm)
    }
}

/// Pixels a block of [`find_from`] and of [`RunTemplate::from_part`]'s binary test holds.
const BLOCK: usize = 16;

/// The first index `i ≥ from` of `row` whose pixel is 0 (`zero`) or is not (`!zero`, NaN
/// among them), the same as `position` from `from`: whole blocks of [`BLOCK`] pixels are
/// tested without a branch per pixel (so that they vectorise) until one holds it.
fn find_from(row: &[f32], from: usize, zero: bool) -> Option<usize> {
    let mut i = from;
    while i + BLOCK <= row.len()
        && !row[i..i + BLOCK]
            .iter()
            .fold(false, |acc, &x| acc | ((x == 0.0) == zero))
    {
        i += BLOCK;
    }
    row[i..]
        .iter()
        .position(|&x| (x == 0.0) == zero)
        .map(|p| i + p)
}

/// `(Σ x, Σ (x − centre)²)` over `values` in `f64`, with four independent accumulators (so that
/// it vectorises; with AVX2 where the CPU has it, the same bits).
fn sums(values: &[f32], centre: f64) -> (f64, f64) {
    #[cfg(target_arch = "x86_64")]
    if crate::simd::avx2() {
        // SAFETY: `simd::avx2` checked that the CPU has AVX2.
        return unsafe { x86::sums_avx2(values, centre) };
    }
    sums_baseline(values, centre)
}

/// [`sums`] for the crate's baseline instruction set.
fn sums_baseline(values: &[f32], centre: f64) -> (f64, f64) {
    let (mut s1, mut s2) = ([0.0f64; 4], [0.0f64; 4]);
    let chunks = values.chunks_exact(4);
    let rest = chunks.remainder();
    for x in chunks {
        for k in 0..4 {
            let d = x[k] as f64 - centre;
            s1[k] += x[k] as f64;
            s2[k] += d * d;
        }
    }
    let (mut t1, mut t2) = (0.0, 0.0);
    for &x in rest {
        let d = x as f64 - centre;
        t1 += x as f64;
        t2 += d * d;
    }
    (
        s1[0] + s1[1] + s1[2] + s1[3] + t1,
        s2[0] + s2[1] + s2[2] + s2[3] + t2,
    )
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    //! The direct scores' inner loops compiled for AVX2: the four `f64` accumulators of the
    //! baseline loops are the four lanes of one register, added, multiplied and summed in the
    //! same order (no fused multiply-add), so the results have the same bits.

    use std::arch::x86_64::{
        __m256d, _mm_loadu_ps, _mm256_add_pd, _mm256_cvtps_pd, _mm256_mul_pd, _mm256_set1_pd,
        _mm256_setzero_pd, _mm256_storeu_pd, _mm256_sub_pd,
    };

    use super::{DirectImage, RunTemplate};

    /// The four lanes of `v`.
    #[target_feature(enable = "avx2")]
    fn lanes(v: __m256d) -> [f64; 4] {
        let mut out = [0.0; 4];
        // SAFETY: `out` holds four f64.
        unsafe { _mm256_storeu_pd(out.as_mut_ptr(), v) };
        out
    }

    /// Four `f32` widened to `f64`.
    #[target_feature(enable = "avx2")]
    fn widen(x: &[f32]) -> __m256d {
        assert!(x.len() >= 4);
        // SAFETY: `x` holds at least four f32.
        _mm256_cvtps_pd(unsafe { _mm_loadu_ps(x.as_ptr()) })
    }

    /// [`DirectImage::ncc_runs`] compiled with AVX2 enabled.
    #[target_feature(enable = "avx2")]
    pub(super) fn ncc_runs_avx2(image: &DirectImage, t: &RunTemplate, x0: usize, y0: usize) -> f64 {
        image.ncc_runs_with(t, x0, y0, |a, b| {
            // SAFETY: called only from this AVX2 kernel.
            unsafe { dot32_avx2(a, b) }
        })
    }

    /// [`super::dot32`] with AVX2.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[target_feature(enable = "avx2")]
    unsafe fn dot32_avx2(a: &[f32], b: &[f32]) -> f64 {
        let mut acc = _mm256_setzero_pd();
        let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
        let (ra, rb) = (ca.remainder(), cb.remainder());
        for (x, y) in ca.zip(cb) {
            acc = _mm256_add_pd(acc, _mm256_mul_pd(widen(x), widen(y)));
        }
        let tail: f64 = ra.iter().zip(rb).map(|(&x, &y)| x as f64 * y as f64).sum();
        let acc = lanes(acc);
        acc[0] + acc[1] + acc[2] + acc[3] + tail
    }

    /// [`super::sums`] with AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) fn sums_avx2(values: &[f32], centre: f64) -> (f64, f64) {
        let (mut s1, mut s2) = (_mm256_setzero_pd(), _mm256_setzero_pd());
        let c = _mm256_set1_pd(centre);
        let chunks = values.chunks_exact(4);
        let rest = chunks.remainder();
        for x in chunks {
            let v = widen(x);
            let d = _mm256_sub_pd(v, c);
            s1 = _mm256_add_pd(s1, v);
            s2 = _mm256_add_pd(s2, _mm256_mul_pd(d, d));
        }
        let (mut t1, mut t2) = (0.0, 0.0);
        for &x in rest {
            let d = x as f64 - centre;
            t1 += x as f64;
            t2 += d * d;
        }
        let (s1, s2) = (lanes(s1), lanes(s2));
        (
            s1[0] + s1[1] + s1[2] + s1[3] + t1,
            s2[0] + s2[1] + s2[2] + s2[3] + t2,
        )
    }
}

/// `Σ a·b` in `f64`, with four independent accumulators (so that it vectorises).
#[inline]
fn dot32(a: &[f32], b: &[f32]) -> f64 {
    let mut acc = [0.0f64; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            acc[k] += x[k] as f64 * y[k] as f64;
        }
    }
    let tail: f64 = ra.iter().zip(rb).map(|(&x, &y)| x as f64 * y as f64).sum();
    acc[0] + acc[1] + acc[2] + acc[3] + tail
}

/// `Σ a·b` with four independent accumulators (so that it vectorises).
#[inline]
fn dot(a: &[f32], b: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            acc[k] += x[k] as f64 * y[k];
        }
    }
    let tail: f64 = ra.iter().zip(rb).map(|(&x, &y)| x as f64 * y).sum();
    acc[0] + acc[1] + acc[2] + acc[3] + tail
}

/// Equation 4 evaluated directly at one placement (top-left pixel `(x0, y0)`, which may lie
/// partly outside the image: pixels outside read as `outside`).
pub fn ncc_at(image: &Image, t: &ZeroMean, x0: isize, y0: isize, outside: f32) -> f64 {
    let (mut s1, mut s2, mut num) = (0.0, 0.0, 0.0);
    let inside_x = x0 >= 0 && x0 as usize + t.width <= image.width;
    for b in 0..t.height {
        let y = y0 + b as isize;
        let trow = &t.data[b * t.width..(b + 1) * t.width];
        if y >= 0 && (y as usize) < image.height && inside_x {
            let row = &image.row(y as usize)[x0 as usize..x0 as usize + t.width];
            for (&iv, &tv) in row.iter().zip(trow) {
                let iv = iv as f64;
                s1 += iv;
                s2 += iv * iv;
                num += iv * tv;
            }
        } else {
            for (a, &tv) in trow.iter().enumerate() {
                let x = x0 + a as isize;
                let inside =
                    y >= 0 && (y as usize) < image.height && x >= 0 && (x as usize) < image.width;
                let iv = if inside {
                    image.get(x as usize, y as usize)
                } else {
                    outside
                } as f64;
                s1 += iv;
                s2 += iv * iv;
                num += iv * tv;
            }
        }
    }
    let k = (t.width * t.height) as f64;
    score(num, s2 - s1 * s1 / k, s2, t.norm)
}

/// The NCC map by the textbook double sum of equation 4, image mean subtracted in every window:
/// the slow reference the FFT path is tested against.
pub fn ncc_direct(image: &Image, template: &Image) -> NccMap {
    let (w, h) = (template.width, template.height);
    let (mw, mh) = (image.width + 1 - w, image.height + 1 - h);
    let tmean = template.data.iter().map(|&x| x as f64).sum::<f64>() / (w * h) as f64;
    let mut data = Vec::with_capacity(mw * mh);
    for y in 0..mh {
        for x in 0..mw {
            let mut imean = 0.0;
            for b in 0..h {
                for a in 0..w {
                    imean += image.get(x + a, y + b) as f64;
                }
            }
            imean /= (w * h) as f64;
            let (mut num, mut di, mut dt) = (0.0, 0.0, 0.0);
            for b in 0..h {
                for a in 0..w {
                    let ii = image.get(x + a, y + b) as f64 - imean;
                    let tt = template.get(a, b) as f64 - tmean;
                    num += ii * tt;
                    di += ii * ii;
                    dt += tt * tt;
                }
            }
            data.push(if di > 0.0 && dt > 0.0 {
                num / (di * dt).sqrt()
            } else {
                0.0
            });
        }
    }
    NccMap {
        width: mw,
        height: mh,
        data,
    }
}

/// Sub-pixel peak from a least-squares quadric `z = a + bx + cy + dx² + exy + fy²` over a 3×3
/// neighbourhood (`values[dy][dx]`, offsets −1..=1): the offset of the maximum (each coordinate
/// clamped to ±1) and the fitted peak value. Where the quadric has no maximum, each axis falls back
/// to a parabola through its three central values.
pub fn refine_peak(values: &[[f64; 3]; 3]) -> (f64, f64, f64) {
    let (mut sx, mut sy, mut sxy, mut sxx, mut syy, mut mean) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for (j, row) in values.iter().enumerate() {
        for (i, &z) in row.iter().enumerate() {
            let (x, y) = (i as f64 - 1.0, j as f64 - 1.0);
            sx += x * z;
            sy += y * z;
            sxy += x * y * z;
            sxx += (x * x - 2.0 / 3.0) * z;
            syy += (y * y - 2.0 / 3.0) * z;
            mean += z / 9.0;
        }
    }
    let (b, c, e) = (sx / 6.0, sy / 6.0, sxy / 4.0);
    let (d, f) = (sxx / 2.0, syy / 2.0);
    let a = mean - (d + f) * 2.0 / 3.0;
    let det = 4.0 * d * f - e * e;
    let (x, y) = if d < 0.0 && det > 0.0 {
        ((-b * 2.0 * f + c * e) / det, (-c * 2.0 * d + b * e) / det)
    } else {
        (
            parabola_vertex(values[1][0], values[1][1], values[1][2]),
            parabola_vertex(values[0][1], values[1][1], values[2][1]),
        )
    };
    let (x, y) = (x.clamp(-1.0, 1.0), y.clamp(-1.0, 1.0));
    (x, y, a + b * x + c * y + d * x * x + e * x * y + f * y * y)
}

/// Vertex offset (in −1..=1) of the parabola through `(−1, a)`, `(0, b)`, `(1, c)`; 0 if flat or
/// not a maximum.
pub fn parabola_vertex(a: f64, b: f64, c: f64) -> f64 {
    let curv = a - 2.0 * b + c;
    if curv >= 0.0 {
        0.0
    } else {
        (0.5 * (a - c) / curv).clamp(-1.0, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pseudo_random(w: usize, h: usize, seed: u64) -> Image {
        let mut s = seed;
        Image::from_fn(w, h, |_, _| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 40) % 1000) as f32 / 7.0
        })
    }

    #[test]
    fn fft_ncc_matches_direct_equation_4() {
        let image = pseudo_random(37, 29, 1);
        let mut image2 = image.clone();
        // A flat patch: windows of zero variance score 0 on both paths.
        for j in 0..12 {
            for i in 0..12 {
                image2.data[j * 37 + i] = 5.0;
            }
        }
        for img in [image, image2] {
            let t1 = pseudo_random(9, 7, 2);
            let t2 = pseudo_random(11, 8, 3);
            let t3 = Image::from_fn(6, 5, |i, j| img.get(i + 10, j + 3));
            let prepared = PreparedImage::new(&img);
            let size = prepared.fft_size();
            let pts: Vec<PreparedTemplate> = [&t1, &t2, &t3]
                .iter()
                .map(|t| PreparedTemplate::new(t, size))
                .collect();
            let maps = ncc_maps(&prepared, &pts.iter().collect::<Vec<_>>());
            let direct = DirectImage::new(img.clone());
            for (t, fast) in [&t1, &t2, &t3].iter().zip(&maps) {
                let slow = ncc_direct(&img, t);
                assert_eq!((fast.width, fast.height), (slow.width, slow.height));
                let zm = ZeroMean::new(t);
                let rt = RunTemplate::new(t);
                for y in 0..slow.height {
                    for x in 0..slow.width {
                        let (f, s) = (fast.get(x, y), slow.get(x, y));
                        assert!((f - s).abs() < 1e-6, "({x},{y}): fft {f} vs direct {s}");
                        let d = ncc_at(&img, &zm, x as isize, y as isize, 0.0);
                        assert!((d - s).abs() < 1e-6, "({x},{y}): ncc_at {d} vs {s}");
                        let w = direct.ncc(&zm, x as isize, y as isize);
                        assert!((w - s).abs() < 1e-6, "({x},{y}): DirectImage {w} vs {s}");
                        let r = direct.ncc_runs(&rt, x, y);
                        assert!((r - s).abs() < 1e-6, "({x},{y}): runs {r} vs {s}");
                        let p = rt.ncc_with(|a, b| img.get(x + a, y + b));
                        assert!((p - s).abs() < 1e-6, "({x},{y}): runs, slow {p} vs {s}");
                    }
                }
            }
            // A binary template with zeros around it (a disc), by its runs.
            let disc = Image::from_fn(9, 9, |i, j| {
                ((i as f64 - 4.0).hypot(j as f64 - 4.2) < 3.5) as u8 as f32
            });
            let rt = RunTemplate::new(&disc);
            assert!(rt.binary);
            // The same disc as a part of a larger template, and that template in full.
            let big = Image::from_fn(13, 12, |i, j| {
                if (2..11).contains(&i) && (1..10).contains(&j) {
                    disc.get(i - 2, j - 1)
                } else {
                    0.0
                }
            });
            let (part, whole) = (
                RunTemplate::from_part(disc.clone(), (2, 1), (13, 12)),
                RunTemplate::new(&big),
            );
            assert!((part.norm - whole.norm).abs() < 1e-12 * whole.norm);
            for (x, y) in [(0, 0), (5, 7), (24, 17)] {
                let (a, b) = (direct.ncc_runs(&part, x, y), direct.ncc_runs(&whole, x, y));
                assert!((a - b).abs() < 1e-12, "({x},{y}): {a} vs {b}");
            }
            let zm = ZeroMean::new(&disc);
            for (x, y) in [(0, 0), (5, 7), (28, 20)] {
                let (a, b) = (
                    direct.ncc(&zm, x as isize, y as isize),
                    direct.ncc_runs(&rt, x, y),
                );
                assert!((a - b).abs() < 1e-9, "({x},{y}): {a} vs {b}");
            }
            // The template cut from the image matches itself exactly.
            let (x, y, v) = maps[2].argmax();
            assert_eq!((x, y), (10, 3));
            assert!((v - 1.0).abs() < 1e-9);
        }
    }

    /// The scores and sums dispatched on the CPU's features (AVX2 where it has them) give the
    /// bits of the crate's baseline build.
    #[test]
    fn avx2_kernels_are_the_baseline_ones() {
        let img = pseudo_random(41, 33, 5);
        let direct = DirectImage::new(img.clone());
        let grey = RunTemplate::new(&pseudo_random(13, 11, 6));
        let disc = Image::from_fn(15, 14, |i, j| {
            ((i as f64 - 7.1).hypot(j as f64 - 6.6) < 5.5) as u8 as f32
        });
        let binary = RunTemplate::new(&disc);
        assert!(binary.binary && !grey.binary);
        for t in [&grey, &binary] {
            for (x, y) in [(0, 0), (3, 9), (20, 15), (26, 19)] {
                let (a, b) = (direct.ncc_runs(t, x, y), direct.ncc_runs_baseline(t, x, y));
                assert_eq!(a.to_bits(), b.to_bits(), "({x},{y})");
            }
        }
        for n in [0, 3, 4, 7, 1000] {
            let v = &img.data[..n];
            let (a, b) = (sums(v, 1.25), sums_baseline(v, 1.25));
            assert_eq!(
                (a.0.to_bits(), a.1.to_bits()),
                (b.0.to_bits(), b.1.to_bits()),
                "{n}"
            );
        }
    }

    /// The block scan finds what a scan pixel by pixel finds, wherever the zeros are.
    #[test]
    fn find_from_is_position() {
        let mut row = vec![0.0f32; 70];
        for (k, x) in row.iter_mut().enumerate() {
            if (k / 7) % 3 != 0 || k == 40 || k == 69 {
                *x = if k == 50 { f32::NAN } else { 0.25 + k as f32 };
            }
        }
        row[20] = -0.0;
        for zero in [false, true] {
            for from in 0..=row.len() {
                let want = row[from..]
                    .iter()
                    .position(|&x| (x == 0.0) == zero)
                    .map(|p| from + p);
                assert_eq!(find_from(&row, from, zero), want, "{from} {zero}");
            }
        }
    }

    #[test]
    fn quadric_peak() {
        let f = |x: f64, y: f64| {
            1.0 - 0.3 * (x - 0.25).powi(2) - 0.2 * (y + 0.4).powi(2) + 0.05 * (x - 0.25) * (y + 0.4)
        };
        let mut v = [[0.0; 3]; 3];
        for (j, row) in v.iter_mut().enumerate() {
            for (i, z) in row.iter_mut().enumerate() {
                *z = f(i as f64 - 1.0, j as f64 - 1.0);
            }
        }
        let (x, y, p) = refine_peak(&v);
        assert!((x - 0.25).abs() < 1e-12 && (y + 0.4).abs() < 1e-12 && (p - 1.0).abs() < 1e-12);
    }
}
