//! Shape features of one image: what the silhouette and its shading say about the body's shape,
//! for choosing a centroiding method on board ([`super::Selector`]).
//!
//! Every feature is dimensionless and independent of the body's apparent size, so that images
//! of different resolutions and ranges compare. They are measured on the body's pixels `M`
//! ([`body_mask`]), with pixel centres at `(i + ½, j + ½)`
//! (docs/conventions.md §1), `A = |M|` pixels and centroid `c̄` of `M`:
//!
//! | feature | formula | sphere | elongated / irregular |
//! |---|---|---|---|
//! | `elongation` | `√(λ₁/λ₂)`, `λ₁ ≥ λ₂` the eigenvalues of `M`'s central second moments | 1 | > 1 |
//! | `solidity` | `A / A_hull`, the hull of the pixel squares of `M` | ≈ 1 | < 1 |
//! | `fill` | `A / (π r_max²)`, `r_max` the largest contour radius from `c̄` | ≈ 1 | < 1 |
//! | `limb_roughness` | `rms_θ (r(θ) − r_e(θ)) / √(ab)` against the moment ellipse | ≈ 0 | > 0 |
//! | `curvature_energy` | `P/(4π²) · ∮ κ² ds` of the low-passed contour | 1 | > 1 |
//! | `shading_spread` | standard deviation / mean of the pixel values over `M` | — | — |
//! | `light_offset` | `‖CoB − c̄‖ / √(A/π)` | small | larger |
//!
//! - The contour `r(θ)` is the outermost boundary seen from `c̄` along [`CONTOUR_RAYS`] rays:
//!   the last crossing of ½ by the bilinearly interpolated mask (0 outside, 1 inside), so a
//!   silhouette with concavities is followed where the ray leaves it for the last time.
//! - The moment ellipse has semi-axes `a = 2√λ₁`, `b = 2√λ₂` along `M`'s principal axes (an
//!   ellipse's own moments give these back); `r_e(θ)` is its radius toward `θ`. This is the
//!   method-of-moments fit, which needs no limb selection and never refuses.
//! - Curvature: the contour radius `r(θ)` is low-passed to its first [`CURVATURE_HARMONICS`]
//!   harmonics (the pixel staircase would otherwise dominate), and `κ`, `ds` and the perimeter
//!   `P` follow from the series: a circle (any radius) gives 1, an ellipse of axis ratio 3
//!   gives 2.97, each lobe or dent adds to it.
//! - `shading_spread` and `light_offset` see the lighting as well as the shape: at the study's
//!   phase angle, craters, facets and limb darkening make them differ between bodies of one
//!   outline.

use serde::{Deserialize, Serialize};

use crate::error::Refusal;
use crate::image_io::Image;
use crate::methods::shared::{self, MemoKey};
use crate::segment::{body_mask, detect};

/// Rays along which the contour is followed from the silhouette's centroid.
pub const CONTOUR_RAYS: usize = 128;

/// The features' names, in the order of [`ShapeFeatures::values`].
pub const FEATURE_NAMES: [&str; 7] = [
    "elongation",
    "solidity",
    "fill",
    "limb_roughness",
    "curvature_energy",
    "shading_spread",
    "light_offset",
];

/// The shape features of one image (see the module's table for each formula).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ShapeFeatures {
    /// Ratio of the silhouette's principal axes, `√(λ₁/λ₂)` (≥ 1).
    pub elongation: f64,
    /// Silhouette area over its convex hull's area (≤ 1).
    pub solidity: f64,
    /// Silhouette area over the area of the circle through its farthest contour point.
    pub fill: f64,
    /// RMS distance of the contour from the moment ellipse, in units of `√(ab)`.
    pub limb_roughness: f64,
    /// Contour curvature energy, 1 for a circle.
    pub curvature_energy: f64,
    /// Standard deviation over mean of the body's pixel values.
    pub shading_spread: f64,
    /// Distance of the centre of brightness from the silhouette's centroid, in units of the
    /// silhouette's equivalent radius `√(A/π)`.
    pub light_offset: f64,
}

impl ShapeFeatures {
    /// The features of `image`, or the refusal of its body's detection (blank, touching the
    /// border, ...), or [`Refusal::TooSmall`] for a body of fewer than 16 pixels.
    ///
    /// The detection and body mask are the image's shared ones ([`crate::methods::shared`]),
    /// which the methods run on it before (CoB, IWC, ...) have already derived, and the
    /// features themselves are kept with them: `auto` and `auto-all` on one image measure
    /// them once. The same values as [`ShapeFeatures::of_fresh`].
    pub fn of(image: &Image) -> Result<ShapeFeatures, Refusal> {
        let facts = shared::facts(image);
        let key = MemoKey {
            what: "shape features",
            params: Vec::new(),
        };
        *facts.memo(key, || features_of_mask(facts.image(), facts.body_mask()?))
    }

    /// [`ShapeFeatures::of`] computed afresh, with the image's own detection and body mask.
    pub fn of_fresh(image: &Image) -> Result<ShapeFeatures, Refusal> {
        let detection = detect(image)?;
        features_of_mask(image, &body_mask(image, &detection))
    }

    /// The features in the order of [`FEATURE_NAMES`].
    pub fn values(&self) -> [f64; 7] {
        [
            self.elongation,
            self.solidity,
            self.fill,
            self.limb_roughness,
            self.curvature_energy,
            self.shading_spread,
            self.light_offset,
        ]
    }
}

/// The features of the body whose pixels `mask` marks in `image`.
fn features_of_mask(image: &Image, mask: &[bool]) -> Result<ShapeFeatures, Refusal> {
    let (w, h) = (image.width, image.height);
    // Every sum below runs over the mask's pixels in row-major order; only the columns from
    // each row's first to its last mask pixel are visited (the others add nothing).
    let spans = row_spans(mask, w, h);
    let mut area = 0.0f64;
    let (mut sx, mut sy) = (0.0f64, 0.0f64);
    let (mut flux, mut fx, mut fy, mut f2) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for (y, &(first, end)) in spans.iter().enumerate() {
        let row = image.row(y);
        for x in first..end {
            if mask[y * w + x] {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                let value = f64::from(row[x]);
                area += 1.0;
                sx += px;
                sy += py;
                flux += value;
                fx += value * px;
                fy += value * py;
                f2 += value * value;
            }
        }
    }
    if area < 16.0 || flux <= 0.0 {
        return Err(Refusal::TooSmall);
    }
    let centre = (sx / area, sy / area);
    let (mut m20, mut m02, mut m11) = (0.0f64, 0.0f64, 0.0f64);
    for (y, &(first, end)) in spans.iter().enumerate() {
        for x in first..end {
            if mask[y * w + x] {
                let dx = x as f64 + 0.5 - centre.0;
                let dy = y as f64 + 0.5 - centre.1;
                m20 += dx * dx;
                m02 += dy * dy;
                m11 += dx * dy;
            }
        }
    }
    let (m20, m02, m11) = (m20 / area, m02 / area, m11 / area);
    let half_trace = 0.5 * (m20 + m02);
    let root = (0.25 * (m20 - m02).powi(2) + m11 * m11).sqrt();
    let (l1, l2) = (half_trace + root, (half_trace - root).max(1e-12));
    let major_angle = 0.5 * (2.0 * m11).atan2(m20 - m02);
    let (a, b) = (2.0 * l1.sqrt(), 2.0 * l2.sqrt());

    let radii = contour(mask, w, h, &spans, centre);
    let r_max = radii.iter().copied().fold(0.0, f64::max);
    let ellipse_radius = |theta: f64| {
        let t = theta - major_angle;
        a * b / ((b * t.cos()).powi(2) + (a * t.sin()).powi(2)).sqrt()
    };
    let step = std::f64::consts::TAU / CONTOUR_RAYS as f64;
    let rms = (radii
        .iter()
        .enumerate()
        .map(|(k, r)| (r - ellipse_radius(k as f64 * step)).powi(2))
        .sum::<f64>()
        / CONTOUR_RAYS as f64)
        .sqrt();
    let mean = flux / area;
    let variance = (f2 / area - mean * mean).max(0.0);
    let cob = (fx / flux, fy / flux);
    Ok(ShapeFeatures {
        elongation: (l1 / l2).sqrt(),
        solidity: area / hull_area(&spans),
        fill: area / (std::f64::consts::PI * r_max * r_max),
        limb_roughness: rms / (a * b).sqrt(),
        curvature_energy: curvature_energy(&radii),
        shading_spread: variance.sqrt() / mean,
        light_offset: (cob.0 - centre.0).hypot(cob.1 - centre.1)
            / (area / std::f64::consts::PI).sqrt(),
    })
}

/// Per row of the `w × h` mask, the columns `first..last` from its first to just past its last
/// marked pixel (`(0, 0)` for a row without one).
fn row_spans(mask: &[bool], w: usize, h: usize) -> Vec<(usize, usize)> {
    (0..h)
        .map(|y| {
            let row = &mask[y * w..(y + 1) * w];
            match (row.iter().position(|&m| m), row.iter().rposition(|&m| m)) {
                (Some(first), Some(last)) => (first, last + 1),
                _ => (0, 0),
            }
        })
        .collect()
}

/// The columns `x0..x1` and rows `y0..y1` of the box holding every marked pixel of the mask
/// whose [`row_spans`] are `spans` (empty: `x0 ≥ x1`).
fn mask_box(spans: &[(usize, usize)]) -> (f64, f64, f64, f64) {
    let rows: Vec<usize> = (0..spans.len()).filter(|&y| spans[y].1 > 0).collect();
    let (Some(&y0), Some(&y1)) = (rows.first(), rows.last()) else {
        return (0.0, 0.0, 0.0, 0.0);
    };
    let x0 = rows.iter().map(|&y| spans[y].0).min().unwrap_or(0);
    let x1 = rows.iter().map(|&y| spans[y].1).max().unwrap_or(0);
    (x0 as f64, x1 as f64, y0 as f64, y1 as f64 + 1.0)
}

/// The mask at a point, interpolated bilinearly between pixel centres (0 outside the image).
fn mask_at(mask: &[bool], w: usize, h: usize, x: f64, y: f64) -> f64 {
    let (gx, gy) = (x - 0.5, y - 0.5);
    let (x0, y0) = (gx.floor(), gy.floor());
    let (tx, ty) = (gx - x0, gy - y0);
    let at = |i: f64, j: f64| -> f64 {
        if i < 0.0 || j < 0.0 || i >= w as f64 || j >= h as f64 {
            0.0
        } else {
            f64::from(u8::from(mask[j as usize * w + i as usize]))
        }
    };
    (1.0 - ty) * ((1.0 - tx) * at(x0, y0) + tx * at(x0 + 1.0, y0))
        + ty * ((1.0 - tx) * at(x0, y0 + 1.0) + tx * at(x0 + 1.0, y0 + 1.0))
}

/// The contour's radius from `centre` along each of [`CONTOUR_RAYS`] rays (angle `2πk/N` from
/// image `+u` toward `+v`): where the interpolated mask last crosses ½, marching inward from
/// outside the image in quarter-pixel steps and refining the crossing linearly.
fn contour(
    mask: &[bool],
    w: usize,
    h: usize,
    spans: &[(usize, usize)],
    centre: (f64, f64),
) -> Vec<f64> {
    // The box of the marked pixels grown by 2 px. A point beyond it along an axis, by however
    // little, has the columns (or rows) `⌊x − ½⌋` and the next it interpolates all outside the
    // box, so all four of its pixels are unmarked and the mask there is exactly 0 (its weights
    // are never negative): the march steps through without reading it. The centroid lies
    // inside the box, so each ray leaves the grown box once, at `clear`.
    let (bx0, bx1, by0, by1) = mask_box(spans);
    let exit = |c: f64, d: f64, lo: f64, hi: f64| {
        if d > 0.0 {
            (hi - c) / d
        } else if d < 0.0 {
            (lo - c) / d
        } else {
            f64::INFINITY
        }
    };
    let far = (w as f64).hypot(h as f64);
    let step = 0.25;
    (0..CONTOUR_RAYS)
        .map(|k| {
            let theta = std::f64::consts::TAU * k as f64 / CONTOUR_RAYS as f64;
            let (dx, dy) = (theta.cos(), theta.sin());
            let clear = exit(centre.0, dx, bx0 - 2.0, bx1 + 2.0).min(exit(
                centre.1,
                dy,
                by0 - 2.0,
                by1 + 2.0,
            ));
            let value = |r: f64| {
                if r > clear {
                    return -0.5;
                }
                mask_at(mask, w, h, centre.0 + r * dx, centre.1 + r * dy) - 0.5
            };
            let mut r = far;
            let mut outside = value(r);
            // The steps beyond `clear`, where `value` is −½, taken without evaluating it.
            while r > 0.0 && r - step > clear {
                outside = -0.5;
                r -= step;
            }
            while r > 0.0 {
                let inner = r - step;
                let v = value(inner);
                if v >= 0.0 {
                    // Linear crossing between `inner` (inside) and `r` (outside).
                    let t = v / (v - outside);
                    return inner + t * step;
                }
                outside = v;
                r = inner;
            }
            0.0
        })
        .collect()
}

/// Harmonics of the contour radius `r(θ)` the curvature energy keeps: the outline at the scale
/// of 1/32 of a turn, without the pixel staircase.
pub const CURVATURE_HARMONICS: usize = 16;

/// The contour's curvature energy `P/(4π²) · ∮ κ² ds` (1 for a circle), from its radius `r(θ)`
/// low-passed to [`CURVATURE_HARMONICS`] harmonics: with `r`, `r′`, `r″` from the series,
/// `κ = (r² + 2r′² − r r″) / (r² + r′²)^{3/2}` and `ds = √(r² + r′²) dθ`, summed over 512 angles.
fn curvature_energy(radii: &[f64]) -> f64 {
    let n = radii.len();
    let tau = std::f64::consts::TAU;
    let harmonics = CURVATURE_HARMONICS.min(n / 2 - 1);
    let coefficients: Vec<(f64, f64)> = (0..=harmonics)
        .map(|h| {
            let (mut a, mut b) = (0.0, 0.0);
            for (k, r) in radii.iter().enumerate() {
                let phi = tau * (h * k) as f64 / n as f64;
                a += r * phi.cos();
                b += r * phi.sin();
            }
            let scale = if h == 0 { 1.0 } else { 2.0 } / n as f64;
            (a * scale, b * scale)
        })
        .collect();
    let samples = 512;
    let dtheta = tau / samples as f64;
    let (mut perimeter, mut energy) = (0.0, 0.0);
    for k in 0..samples {
        let theta = k as f64 * dtheta;
        let (mut r, mut r1, mut r2) = (0.0, 0.0, 0.0);
        for (h, (a, b)) in coefficients.iter().enumerate() {
            let hf = h as f64;
            let (c, s) = ((hf * theta).cos(), (hf * theta).sin());
            r += a * c + b * s;
            r1 += hf * (b * c - a * s);
            r2 -= hf * hf * (a * c + b * s);
        }
        let speed = (r * r + r1 * r1).sqrt();
        if speed > 0.0 {
            let kappa = (r * r + 2.0 * r1 * r1 - r * r2) / speed.powi(3);
            perimeter += speed * dtheta;
            energy += kappa * kappa * speed * dtheta;
        }
    }
    perimeter * energy / (4.0 * std::f64::consts::PI.powi(2))
}

/// Area of the convex hull of the pixel squares of a mask (its [`row_spans`]): Andrew's monotone chain over the
/// outer corners of each row's first and last pixel, then the shoelace formula.
fn hull_area(spans: &[(usize, usize)]) -> f64 {
    let mut points: Vec<(f64, f64)> = Vec::new();
    for (y, &(first, end)) in spans.iter().enumerate() {
        if end == 0 {
            continue;
        }
        let (x0, x1, y0, y1) = (first as f64, end as f64, y as f64, y as f64 + 1.0);
        points.extend([(x0, y0), (x0, y1), (x1, y0), (x1, y1)]);
    }
    points.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    points.dedup();
    if points.len() < 3 {
        return 0.0;
    }
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut hull: Vec<(f64, f64)> = Vec::with_capacity(points.len() + 1);
    for pass in 0..2 {
        let start = hull.len();
        let ordered: Box<dyn Iterator<Item = &(f64, f64)>> = if pass == 0 {
            Box::new(points.iter())
        } else {
            Box::new(points.iter().rev())
        };
        for &p in ordered {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    let n = hull.len();
    0.5 * (0..n)
        .map(|k| {
            let (p, q) = (hull[k], hull[(k + 1) % n]);
            p.0 * q.1 - q.0 * p.1
        })
        .sum::<f64>()
        .abs()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lighting::Lighting;
    use crate::sphere::lambert_sphere;

    /// A noiseless frame with a uniform body wherever `inside(x, y)` holds at the pixel centre.
    fn silhouette(w: usize, h: usize, inside: impl Fn(f64, f64) -> bool) -> Image {
        let mut image = Image::zeros(w, h);
        for y in 0..h {
            for x in 0..w {
                if inside(x as f64 + 0.5, y as f64 + 0.5) {
                    image.data[y * w + x] = 1.0;
                }
            }
        }
        image
    }

    #[test]
    fn a_disc_is_round_full_and_smooth() {
        let disc = silhouette(256, 256, |x, y| (x - 128.3).hypot(y - 121.7) < 80.0);
        let f = ShapeFeatures::of(&disc).unwrap();
        assert!((f.elongation - 1.0).abs() < 0.005, "{f:?}");
        // The hull of the pixel squares is larger than the disc by about half a pixel all round.
        assert!(f.solidity > 0.98 && f.solidity <= 1.0, "{f:?}");
        assert!((f.fill - 1.0).abs() < 0.01, "{f:?}");
        assert!(f.limb_roughness < 0.003, "{f:?}");
        assert!((f.curvature_energy - 1.0).abs() < 0.05, "{f:?}");
        assert!(f.shading_spread < 1e-9 && f.light_offset < 1e-9, "{f:?}");
    }

    #[test]
    fn an_ellipse_gives_its_axis_ratio_and_still_fits_its_moment_ellipse() {
        // Semi-axes 180 and 60, major axis at 30° from +u.
        let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
        let img = silhouette(512, 512, |x, y| {
            let (dx, dy) = (x - 256.0, y - 256.0);
            let (p, q) = (c * dx + s * dy, -s * dx + c * dy);
            (p / 180.0).powi(2) + (q / 60.0).powi(2) < 1.0
        });
        let f = ShapeFeatures::of(&img).unwrap();
        assert!((f.elongation - 3.0).abs() < 0.02, "{f:?}");
        assert!(f.solidity > 0.98, "{f:?}");
        assert!((f.fill - 1.0 / 3.0).abs() < 0.01, "{f:?}");
        assert!(f.limb_roughness < 0.005, "{f:?}");
        // An ellipse of axis ratio 3 bends more than a circle: its energy is 2.971 (the
        // integral of κ² ds times the perimeter over 4π², summed over 200 000 steps), 2.957 from
        // its radius's first 16 harmonics; the pixel staircase adds a little to that.
        assert!((f.curvature_energy - 2.96).abs() < 0.12, "{f:?}");
    }

    #[test]
    fn a_dented_outline_is_rough_and_not_convex() {
        // A disc with a 60°-wide bite out of it, and a disc with five lobes.
        let bitten = silhouette(256, 256, |x, y| {
            let (dx, dy) = (x - 128.0, y - 128.0);
            dx.hypot(dy) < 80.0 && !(dy.atan2(dx).abs() < 30f64.to_radians() && dx.hypot(dy) > 40.0)
        });
        let lobed = silhouette(256, 256, |x, y| {
            let (dx, dy) = (x - 128.0, y - 128.0);
            dx.hypot(dy) < 70.0 * (1.0 + 0.2 * (5.0 * dy.atan2(dx)).cos())
        });
        let disc = ShapeFeatures::of(&silhouette(256, 256, |x, y| {
            (x - 128.0).hypot(y - 128.0) < 80.0
        }))
        .unwrap();
        for img in [bitten, lobed] {
            let f = ShapeFeatures::of(&img).unwrap();
            assert!(f.solidity < 0.95, "{f:?}");
            assert!(f.limb_roughness > 10.0 * disc.limb_roughness, "{f:?}");
            assert!(f.curvature_energy > 1.5, "{f:?}");
        }
    }

    #[test]
    fn shading_moves_the_light_off_the_silhouette_centre() {
        let front = lambert_sphere(200, 200, 100.0, 100.0, 60.0, &Lighting::new(0.0, 0.0), 4);
        let side = lambert_sphere(200, 200, 100.0, 100.0, 60.0, &Lighting::new(60.0, 0.0), 4);
        let (f, s) = (
            ShapeFeatures::of(&front).unwrap(),
            ShapeFeatures::of(&side).unwrap(),
        );
        assert!(f.light_offset < 0.01, "{f:?}");
        assert!(s.light_offset > 0.1, "{s:?}");
        assert!(f.shading_spread > 0.1, "{f:?}");
    }

    #[test]
    fn a_blank_frame_is_refused() {
        assert_eq!(
            ShapeFeatures::of(&Image::zeros(32, 32)),
            Err(Refusal::Blank)
        );
        let speck = silhouette(64, 64, |x, y| (x - 32.0).hypot(y - 32.0) < 1.5);
        assert_eq!(ShapeFeatures::of(&speck), Err(Refusal::TooSmall));
    }

    /// The features through the image's shared facts are the fresh ones, bit for bit, whether
    /// a method derived the detection first or not, and asked again they are not recomputed.
    #[test]
    fn shared_features_are_the_fresh_ones() {
        let lit = lambert_sphere(160, 150, 70.3, 81.6, 45.0, &Lighting::new(40.0, 20.0), 4);
        let lobed = silhouette(200, 200, |x, y| {
            let (dx, dy) = (x - 97.0, y - 103.0);
            dx.hypot(dy) < 60.0 * (1.0 + 0.2 * (3.0 * dy.atan2(dx)).cos())
        });
        for (k, img) in [lit, lobed].iter().enumerate() {
            let fresh = ShapeFeatures::of_fresh(img).unwrap();
            if k == 0 {
                // A method has already derived the body mask of this image.
                shared::facts(img).body_mask().unwrap();
            }
            let shared_once = ShapeFeatures::of(img).unwrap();
            let again = ShapeFeatures::of(&img.clone()).unwrap();
            for f in [shared_once, again] {
                let bits = |g: ShapeFeatures| g.values().map(f64::to_bits);
                assert_eq!(bits(f), bits(fresh), "{f:?} {fresh:?}");
            }
        }
        assert_eq!(
            ShapeFeatures::of(&Image::zeros(32, 32)),
            ShapeFeatures::of_fresh(&Image::zeros(32, 32))
        );
    }
}
