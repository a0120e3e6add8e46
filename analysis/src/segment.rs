//! Finding the body in an image: background and noise level, the documented refusals (blank,
//! saturated, touching the border), the body's bounding box, Otsu's threshold, and connected
//! components.

use crate::error::Refusal;
use crate::image_io::Image;

/// Robust grey-level statistics of an image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stats {
    pub min: f32,
    pub max: f32,
    /// Median of the frame's rim (its outer 4 rows and columns): the background level, as long
    /// as the body covers less than half the rim.
    pub background: f32,
    /// Noise standard deviation of the rim: the larger of `1.4826 · MAD` and the spread from the
    /// median to the 84th percentile; 0 for a noiseless image with a flat background.
    pub noise_sigma: f32,
}

const HIST_BINS: usize = 4096;
/// Width of the frame's rim the background is measured on.
const RIM: usize = 4;

/// Median and median absolute deviation of the rim from histograms (exact to 1/4096 of the range).
pub fn stats(image: &Image) -> Stats {
    let (min, max) = image.min_max();
    if max <= min {
        return Stats {
            min,
            max,
            background: min,
            noise_sigma: 0.0,
        };
    }
    let rim = RIM.min(image.width / 8).min(image.height / 8).max(1);
    let (w, h) = (image.width, image.height);
    let rim_values = || {
        (0..h).flat_map(move |y| {
            let row = image.row(y);
            let (left, right): (&[f32], &[f32]) = if y < rim || y + rim >= h {
                (row, &[])
            } else {
                (
                    &row[..rim.min(w)],
                    &row[w.saturating_sub(rim).max(rim.min(w))..],
                )
            };
            left.iter().chain(right).copied()
        })
    };
    let median = quantile_lower_edge(rim_values(), min, max, 0.5);
    let dev_max = (max - median).max(median - min);
    let mad = if dev_max > 0.0 {
        quantile_lower_edge(rim_values().map(|x| (x - median).abs()), 0.0, dev_max, 0.5)
    } else {
        0.0
    };
    // Quantised noise clipped at zero can leave more than half the rim at one value (MAD = 0):
    // the one-sided spread up to the 84th percentile (σ for Gaussian noise) still sees it.
    let upper = quantile_lower_edge(rim_values(), min, max, 0.8413) - median;
    Stats {
        min,
        max,
        background: median,
        noise_sigma: (1.4826 * mad).max(upper),
    }
}

/// The lower edge of the histogram bin holding quantile `q` of `values` in `[lo, hi]`.
fn quantile_lower_edge(values: impl Iterator<Item = f32>, lo: f32, hi: f32, q: f64) -> f32 {
    let mut hist = vec![0u32; HIST_BINS];
    let scale = HIST_BINS as f64 / (hi - lo) as f64;
    let mut n = 0u64;
    for x in values {
        let b = (((x - lo) as f64) * scale) as usize;
        hist[b.min(HIST_BINS - 1)] += 1;
        n += 1;
    }
    let target = (q * n as f64).ceil().max(1.0) as u64;
    let mut acc = 0u64;
    for (b, &c) in hist.iter().enumerate() {
        acc += c as u64;
        if acc >= target {
            return lo + (b as f64 / scale) as f32;
        }
    }
    hi
}

/// A pixel rectangle `[x0, x1) × [y0, y1)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BBox {
    pub x0: usize,
    pub y0: usize,
    pub x1: usize,
    pub y1: usize,
}

impl BBox {
    /// Columns spanned.
    pub fn width(&self) -> usize {
        self.x1 - self.x0
    }
    /// Rows spanned.
    pub fn height(&self) -> usize {
        self.y1 - self.y0
    }
    /// The box grown by `margin` pixels on every side, clipped to a `width × height` image.
    pub fn grown(&self, margin: usize, width: usize, height: usize) -> BBox {
        BBox {
            x0: self.x0.saturating_sub(margin),
            y0: self.y0.saturating_sub(margin),
            x1: (self.x1 + margin).min(width),
            y1: (self.y1 + margin).min(height),
        }
    }
}

/// Where the body is, and the levels that separate it from the background.
#[derive(Debug, Clone)]
pub struct Detection {
    pub stats: Stats,
    /// Pixels above this belong to the body (background + 5σ, at least 0.1 % of the contrast).
    pub detect_threshold: f32,
    /// A lower level, for following faint edges (background + 3σ, at least 0.1 % of the contrast).
    pub faint_threshold: f32,
    /// Bounding box of the body's pixels (all components above `detect_threshold` that are not
    /// noise specks).
    pub bbox: BBox,
    /// Number of the body's pixels above `detect_threshold` (the lit pixel count).
    pub lit_pixels: usize,
}

/// Finds the body, or says why there is none to measure.
///
/// * [`Refusal::InvalidImage`]: the image is empty or holds a NaN or infinite pixel;
/// * [`Refusal::Saturated`]: every pixel has one non-zero value, or the frame's rim (the
///   background) sits at the brightest level;
/// * [`Refusal::Blank`]: nothing rises above the background (all black, or noise alone);
/// * [`Refusal::TouchesBorder`]: a body pixel lies on the image's outermost rows or columns.
pub fn detect(image: &Image) -> Result<Detection, Refusal> {
    image.check_finite().map_err(|_| Refusal::InvalidImage)?;
    let stats = stats(image);
    // The background in the histogram's top bin: the frame is (mostly) saturated.
    let top_bin = (stats.max - stats.min) / HIST_BINS as f32;
    if stats.max > 0.0
        && (stats.max == stats.min || stats.background >= stats.max - 1.001 * top_bin)
    {
        return Err(Refusal::Saturated);
    }
    let contrast = stats.max - stats.background;
    if contrast <= 0.0 {
        return Err(Refusal::Blank);
    }
    let floor = 1e-3 * contrast;
    let detect_threshold = stats.background + (5.0 * stats.noise_sigma).max(floor);
    let faint_threshold = stats.background + (3.0 * stats.noise_sigma).max(floor);

    let mask: Vec<bool> = image.data.iter().map(|&x| x > detect_threshold).collect();
    let comps = components(&mask, image.width, image.height);
    let largest = comps.iter().map(|c| c.area).max().unwrap_or(0);
    let keep_area = keep_area(&stats, largest);
    let kept: Vec<&Component> = comps.iter().filter(|c| c.area >= keep_area).collect();
    if kept.is_empty() {
        return Err(Refusal::Blank);
    }
    let bbox = kept
        .iter()
        .map(|c| c.bbox)
        .reduce(|a, b| BBox {
            x0: a.x0.min(b.x0),
            y0: a.y0.min(b.y0),
            x1: a.x1.max(b.x1),
            y1: a.y1.max(b.y1),
        })
        .expect("non-empty");
    if kept.iter().any(|c| {
        c.bbox.x0 == 0 || c.bbox.y0 == 0 || c.bbox.x1 == image.width || c.bbox.y1 == image.height
    }) {
        return Err(Refusal::TouchesBorder);
    }
    Ok(Detection {
        stats,
        detect_threshold,
        faint_threshold,
        bbox,
        lit_pixels: kept.iter().map(|c| c.area).sum(),
    })
}

/// The smallest component above the detection threshold that counts as part of the body: 1 % of
/// the largest, and at least 3 pixels in a noisy image (1 in a noiseless one).
fn keep_area(stats: &Stats, largest: usize) -> usize {
    let min_area = if stats.noise_sigma > 0.0 { 3 } else { 1 };
    min_area.max(largest / 100)
}

/// The body's pixels, row-major: with a noise-free background (`noise_sigma = 0`) every pixel
/// above the background level; otherwise the components [`detect`] keeps (above its detection
/// threshold, background + 5σ, not noise specks), grown by hysteresis through the 8-connected
/// pixels above its faint threshold (background + 3σ), so that the dim limb and terminator
/// belong to the body while the background's noise does not.
pub fn body_mask(image: &Image, det: &Detection) -> Vec<bool> {
    let bg = det.stats.background;
    if det.stats.noise_sigma == 0.0 {
        return image.data.iter().map(|&x| x > bg).collect();
    }
    let (w, h) = (image.width, image.height);
    let mask: Vec<bool> = image
        .data
        .iter()
        .map(|&x| x > det.detect_threshold)
        .collect();
    let (labels, comps) = label_components(&mask, w, h);
    let largest = comps.iter().map(|c| c.area).max().unwrap_or(0);
    let keep = keep_area(&det.stats, largest);
    let kept: Vec<bool> = std::iter::once(false)
        .chain(comps.iter().map(|c| c.area >= keep))
        .collect();
    let mut inside: Vec<bool> = labels.iter().map(|&l| kept[l as usize]).collect();
    grow(&mut inside, w, h, |k| image.data[k] > det.faint_threshold);
    inside
}

/// Hysteresis: adds to `inside` every pixel 8-connected to it through pixels where `keep` holds.
pub(crate) fn grow(inside: &mut [bool], w: usize, h: usize, keep: impl Fn(usize) -> bool) {
    let mut stack: Vec<usize> = (0..inside.len()).filter(|&k| inside[k]).collect();
    while let Some(k) = stack.pop() {
        let (x, y) = (k % w, k / w);
        for ny in y.saturating_sub(1)..(y + 2).min(h) {
            for nx in x.saturating_sub(1)..(x + 2).min(w) {
                let n = ny * w + nx;
                if !inside[n] && keep(n) {
                    inside[n] = true;
                    stack.push(n);
                }
            }
        }
    }
}

/// Otsu's threshold of the pixels inside `region`: the level that maximises the between-class
/// variance of a 256-bin histogram.
pub fn otsu_threshold(image: &Image, region: BBox) -> f32 {
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for j in region.y0..region.y1 {
        for &x in &image.row(j)[region.x0..region.x1] {
            lo = lo.min(x);
            hi = hi.max(x);
        }
    }
    if hi <= lo {
        return lo;
    }
    const BINS: usize = 256;
    let scale = BINS as f64 / (hi - lo) as f64;
    let mut hist = [0f64; BINS];
    for j in region.y0..region.y1 {
        for &x in &image.row(j)[region.x0..region.x1] {
            hist[((((x - lo) as f64) * scale) as usize).min(BINS - 1)] += 1.0;
        }
    }
    let total: f64 = hist.iter().sum();
    let sum_all: f64 = hist.iter().enumerate().map(|(b, &c)| b as f64 * c).sum();
    let (mut w0, mut sum0) = (0.0, 0.0);
    let (mut best, mut best_b) = (-1.0, 0usize);
    for (b, &c) in hist.iter().enumerate().take(BINS - 1) {
        w0 += c;
        sum0 += b as f64 * c;
        let w1 = total - w0;
        if w0 == 0.0 || w1 == 0.0 {
            continue;
        }
        let m0 = sum0 / w0;
        let m1 = (sum_all - sum0) / w1;
        let between = w0 * w1 * (m0 - m1) * (m0 - m1);
        if between > best {
            best = between;
            best_b = b;
        }
    }
    // Pixels in bins 0..=best_b are background: the threshold is the top edge of that bin.
    lo + ((best_b + 1) as f64 / scale) as f32
}

/// One 8-connected component of a mask.
#[derive(Debug, Clone)]
pub struct Component {
    pub label: u32,
    pub area: usize,
    pub bbox: BBox,
}

/// Labels the 8-connected components of `mask` (row-major, `width × height`).
pub fn components(mask: &[bool], width: usize, height: usize) -> Vec<Component> {
    label_components(mask, width, height).1
}

/// Like [`components`], also returning the label image (0 = not in the mask, else `label`).
///
/// Labels are numbered in raster order of each component's first pixel. The mask is read as
/// row runs, joined across rows by union–find (8-connectivity: runs on adjacent rows touch when
/// they overlap or meet at a corner), so the cost goes with the number of runs, not of pixels.
pub fn label_components(mask: &[bool], width: usize, height: usize) -> (Vec<u32>, Vec<Component>) {
    assert_eq!(mask.len(), width * height, "mask size");
    // Runs `[x0, x1)` of row `y`, in raster order; `row_start[y]` indexes the first of row `y`.
    let mut runs: Vec<(usize, usize, usize)> = Vec::new();
    let mut row_start = Vec::with_capacity(height + 1);
    for y in 0..height {
        row_start.push(runs.len());
        let row = &mask[y * width..(y + 1) * width];
        let mut x = 0;
        while x < width {
            if !row[x] {
                x += 1;
                continue;
            }
            let x0 = x;
            while x < width && row[x] {
                x += 1;
            }
            runs.push((y, x0, x));
        }
    }
    row_start.push(runs.len());
    fn find(parent: &mut [usize], mut k: usize) -> usize {
        while parent[k] != k {
            parent[k] = parent[parent[k]];
            k = parent[k];
        }
        k
    }
    let mut parent: Vec<usize> = (0..runs.len()).collect();
    for y in 1..height {
        let (mut p, p_end) = (row_start[y - 1], row_start[y]);
        for r in row_start[y]..row_start[y + 1] {
            let (_, x0, x1) = runs[r];
            // Previous-row runs ending before x0 − 1 touch neither this run nor later ones.
            while p < p_end && runs[p].2 < x0 {
                p += 1;
            }
            let mut q = p;
            while q < p_end && runs[q].1 <= x1 {
                let (a, b) = (find(&mut parent, r), find(&mut parent, q));
                if a != b {
                    // The root is the earlier run, so that a root is its set's first run.
                    let (lo, hi) = (a.min(b), a.max(b));
                    parent[hi] = lo;
                }
                q += 1;
            }
        }
    }
    let mut labels = vec![0u32; mask.len()];
    let mut comps: Vec<Component> = Vec::new();
    let mut label_of_root = vec![0u32; runs.len()];
    for (r, &(y, x0, x1)) in runs.iter().enumerate() {
        let root = find(&mut parent, r);
        if label_of_root[root] == 0 {
            comps.push(Component {
                label: comps.len() as u32 + 1,
                area: 0,
                bbox: BBox {
                    x0: usize::MAX,
                    y0: usize::MAX,
                    x1: 0,
                    y1: 0,
                },
            });
            label_of_root[root] = comps.len() as u32;
        }
        let label = label_of_root[root];
        let c = &mut comps[label as usize - 1];
        c.area += x1 - x0;
        c.bbox.x0 = c.bbox.x0.min(x0);
        c.bbox.y0 = c.bbox.y0.min(y);
        c.bbox.x1 = c.bbox.x1.max(x1);
        c.bbox.y1 = c.bbox.y1.max(y + 1);
        labels[y * width + x0..y * width + x1].fill(label);
    }
    (labels, comps)
}

/// [`label_components`] by a flood fill from each unlabelled pixel: the reference the run-based
/// labelling is tested against.
#[cfg(test)]
fn label_components_flood(
    mask: &[bool],
    width: usize,
    height: usize,
) -> (Vec<u32>, Vec<Component>) {
    let mut labels = vec![0u32; mask.len()];
    let mut comps = Vec::new();
    let mut stack = Vec::new();
    for start in 0..mask.len() {
        if !mask[start] || labels[start] != 0 {
            continue;
        }
        let label = comps.len() as u32 + 1;
        let (mut area, mut bbox) = (
            0usize,
            BBox {
                x0: usize::MAX,
                y0: usize::MAX,
                x1: 0,
                y1: 0,
            },
        );
        labels[start] = label;
        stack.push(start);
        while let Some(k) = stack.pop() {
            let (x, y) = (k % width, k / width);
            area += 1;
            bbox.x0 = bbox.x0.min(x);
            bbox.y0 = bbox.y0.min(y);
            bbox.x1 = bbox.x1.max(x + 1);
            bbox.y1 = bbox.y1.max(y + 1);
            for ny in y.saturating_sub(1)..(y + 2).min(height) {
                for nx in x.saturating_sub(1)..(x + 2).min(width) {
                    let n = ny * width + nx;
                    if mask[n] && labels[n] == 0 {
                        labels[n] = label;
                        stack.push(n);
                    }
                }
            }
        }
        comps.push(Component { label, area, bbox });
    }
    (labels, comps)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn disc(w: usize, h: usize, cu: f64, cv: f64, r: f64, level: f32) -> Image {
        Image::from_fn(w, h, |i, j| {
            let (x, y) = (i as f64 + 0.5 - cu, j as f64 + 0.5 - cv);
            if x * x + y * y < r * r { level } else { 0.0 }
        })
    }

    #[test]
    fn blank_saturated_border() {
        assert!(matches!(detect(&Image::zeros(32, 32)), Err(Refusal::Blank)));
        let white = Image::from_fn(32, 32, |_, _| 255.0);
        assert!(matches!(detect(&white), Err(Refusal::Saturated)));
        let mostly_white = Image::from_fn(32, 32, |i, _| if i < 3 { 0.0 } else { 255.0 });
        assert!(matches!(detect(&mostly_white), Err(Refusal::Saturated)));
        let edge = disc(64, 64, 5.0, 30.0, 10.0, 200.0);
        assert!(matches!(detect(&edge), Err(Refusal::TouchesBorder)));
    }

    #[test]
    fn finds_the_body_and_ignores_noise_specks() {
        let mut img = disc(64, 48, 30.0, 20.0, 8.0, 200.0);
        let d = detect(&img).unwrap();
        let disc_box = BBox {
            x0: 22,
            y0: 12,
            x1: 38,
            y1: 28,
        };
        assert_eq!(d.bbox, disc_box);
        // Gaussian-like noise with a lone hot pixel: the speck does not widen the box.
        let mut state = 12345u64;
        for x in img.data.iter_mut() {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            *x += 10.0 + ((state >> 33) % 5) as f32;
        }
        img.data[5 * 64 + 60] = 250.0;
        let d = detect(&img).unwrap();
        assert!(d.stats.noise_sigma > 0.0);
        assert_eq!(d.bbox, disc_box);
    }

    #[test]
    fn quantised_clipped_noise_is_noise() {
        // A 12-bit sensor's dark frame in a 16-bit PNG: 60 % zeros, the rest one or two steps up,
        // and a body in the middle.
        let img = Image::from_fn(64, 64, |i, j| {
            let (x, y) = (i as f32 - 32.0, j as f32 - 32.0);
            if x * x + y * y < 100.0 {
                40000.0
            } else {
                [0.0, 0.0, 0.0, 256.0, 512.0][(i * 7 + j * 13) % 5]
            }
        });
        let d = detect(&img).unwrap();
        assert!(d.stats.noise_sigma >= 256.0, "{:?}", d.stats);
        assert_eq!(
            d.bbox,
            BBox {
                x0: 23,
                y0: 23,
                x1: 42,
                y1: 42
            }
        );
    }

    #[test]
    fn otsu_separates_two_levels() {
        let img = Image::from_fn(10, 10, |i, _| if i < 5 { 10.0 } else { 200.0 });
        let t = otsu_threshold(
            &img,
            BBox {
                x0: 0,
                y0: 0,
                x1: 10,
                y1: 10,
            },
        );
        assert!(t > 10.0 && t < 200.0, "{t}");
    }

    #[test]
    fn run_labelling_matches_flood_fill() {
        // Random masks of several densities (specks, touching corners, U shapes joined late).
        let mut state = 99u64;
        for (w, h, density) in [(37, 23, 0.3), (64, 64, 0.55), (13, 51, 0.7), (1, 9, 0.5)] {
            let mask: Vec<bool> = (0..w * h)
                .map(|_| {
                    state = state
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    ((state >> 33) as f64 / (1u64 << 31) as f64) < density
                })
                .collect();
            let (labels, comps) = label_components(&mask, w, h);
            let (want_labels, want) = label_components_flood(&mask, w, h);
            assert_eq!(labels, want_labels, "{w}x{h} at {density}");
            assert_eq!(comps.len(), want.len());
            for (a, b) in comps.iter().zip(&want) {
                assert_eq!((a.label, a.area, a.bbox), (b.label, b.area, b.bbox));
            }
        }
    }

    #[test]
    fn median_and_mad() {
        let img = Image::from_fn(100, 1, |i, _| i as f32); // a 1-px image is all rim
        let s = stats(&img);
        assert!((s.background - 49.5).abs() < 0.6, "{s:?}");
        assert!((s.noise_sigma / 1.4826 - 25.0).abs() < 0.6, "{s:?}");
    }
}
