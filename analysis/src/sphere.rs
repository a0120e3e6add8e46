//! Closed-form images of a Lambertian sphere, as CLS uses for templates: orthographic (a distant
//! observer), or seen through a pinhole of known focal length with the sphere on the boresight.
//!
//! Kept apart on purpose from `renderer::closed_form`, the renderer's test oracle: these are the
//! templates a spacecraft would compute on board (Lambert only, unit brightness, no pixel-area
//! integration), so a change to one never silently changes the other.

use crate::image_io::Image;
use crate::lighting::Lighting;

/// Lambert reflectance `max(0, n·s)` of the visible hemisphere of a unit-radius sphere at the
/// image-plane offset `(x, y)` from its centre (in radii; `y` down), or `None` off the disc.
#[inline]
pub fn lambert_unit(x: f64, y: f64, sun: &[f64; 3]) -> Option<f64> {
    let rho2 = x * x + y * y;
    if rho2 >= 1.0 {
        return None;
    }
    // Normal toward the camera: (x, y, −sqrt(1 − ρ²)) in the camera frame.
    let nz = -(1.0 - rho2).sqrt();
    Some((x * sun[0] + y * sun[1] + nz * sun[2]).max(0.0))
}

/// How the sphere is seen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Projection {
    /// From infinitely far away.
    Orthographic,
    /// Through a pinhole of focal length `f_px` pixels, the sphere's centre on the boresight.
    Perspective { f_px: f64 },
}

/// Lambert reflectance at the image-plane offset `(x, y)` px (`d2 = x·x + y·y`) from the
/// centre's projection of a sphere whose limb has radius `radius` px, or `None` off the disc.
#[inline]
fn lambert_at_d2(
    x: f64,
    y: f64,
    d2: f64,
    radius: f64,
    projection: Projection,
    sun: &[f64; 3],
) -> Option<f64> {
    match projection {
        Projection::Orthographic => lambert_unit(x / radius, y / radius, sun),
        Projection::Perspective { f_px } => {
            // Unit sphere at distance D on the axis, with angular radius asin(1/D) = atan(r/f).
            let dist = (radius * radius + f_px * f_px).sqrt() / radius;
            lambert_perspective(x, y, d2, dist, f_px, sun)
        }
    }
}

/// [`lambert_at_d2`] in perspective, for the sphere at `dist` radii on the boresight.
#[inline]
fn lambert_perspective(
    x: f64,
    y: f64,
    d2: f64,
    dist: f64,
    f_px: f64,
    sun: &[f64; 3],
) -> Option<f64> {
    let norm = (d2 + f_px * f_px).sqrt();
    let (dx, dy, dz) = (x / norm, y / norm, f_px / norm);
    // Ray t·d meets |p − (0, 0, D)| = 1 at t = D·dz − sqrt(1 − D²(dx² + dy²)); written
    // without the cancellation of D² − (D·dz)² for a distant sphere.
    let off2 = dx * dx + dy * dy;
    let disc = 1.0 - dist * dist * off2;
    if disc <= 0.0 {
        return None;
    }
    let root = disc.sqrt();
    let t = dist * dz - root;
    let n = [t * dx, t * dy, -dist * off2 - dz * root];
    Some((n[0] * sun[0] + n[1] * sun[1] + n[2] * sun[2]).max(0.0))
}

/// Renders a Lambertian sphere of apparent radius `radius` px centred at image coordinates
/// `(cu, cv)`, peak reflectance 1 (the sub-solar point), each pixel the mean over its area.
///
/// Pixels within 1.5 px of the limb are averaged over `supersample²` sub-samples; the rest,
/// where the intensity is smooth, are sampled at their centre.
pub fn lambert_sphere(
    width: usize,
    height: usize,
    cu: f64,
    cv: f64,
    radius: f64,
    lighting: &Lighting,
    supersample: usize,
) -> Image {
    LambertSphere::new(
        (cu, cv),
        radius,
        Projection::Orthographic,
        lighting,
        supersample,
    )
    .image(width, height)
}

/// A Lambertian sphere as an image sees it: its centre `(cu, cv)` and limb radius in pixels, the
/// projection, the Sun in the camera frame, and the sub-samples per pixel side in the limb's
/// band. [`LambertSphere::image`] draws it as [`lambert_sphere`] does, under any projection.
#[derive(Clone, Copy, Debug)]
pub struct LambertSphere {
    cu: f64,
    cv: f64,
    radius: f64,
    projection: Projection,
    sun: [f64; 3],
    supersample: usize,
}

impl LambertSphere {
    /// The sphere of limb radius `radius` px centred at `(cu, cv)`, lit as `lighting` says,
    /// limb pixels averaged over `supersample²` sub-samples.
    pub fn new(
        (cu, cv): (f64, f64),
        radius: f64,
        projection: Projection,
        lighting: &Lighting,
        supersample: usize,
    ) -> LambertSphere {
        LambertSphere {
            cu,
            cv,
            radius,
            projection,
            sun: lighting.sun_camera(),
            supersample: supersample.max(1),
        }
    }

    /// The sphere's `width × height` image.
    pub fn image(&self, width: usize, height: usize) -> Image {
        let mut img = Image::zeros(width, height);
        self.render_into(&mut img);
        img
    }

    /// Draws the sphere into an existing image, overwriting only the pixels of the disc's box.
    pub fn render_into(&self, img: &mut Image) {
        let rect = disc_box(img.width, img.height, self.cu, self.cv, self.radius);
        let width = img.width;
        self.render(&mut img.data, width, (0, 0), rect);
    }

    /// The part of [`LambertSphere::image`]`(width, height)` that the sphere can light: the
    /// pixels of the disc's box (the same values), and the box's top-left pixel. Every pixel
    /// outside the box is 0.
    pub fn lit_box(&self, width: usize, height: usize) -> (Image, (usize, usize)) {
        let rect = disc_box(width, height, self.cu, self.cv, self.radius);
        let (i0, i1, j0, j1) = rect;
        let mut img = Image::zeros(i1.saturating_sub(i0), j1.saturating_sub(j0));
        let stride = img.width;
        self.render(&mut img.data, stride, (i0, j0), rect);
        (img, (i0, j0))
    }
}

/// Columns `i0..i1` and rows `j0..j1` of a `width × height` image holding the disc of `radius`
/// centred at `(cu, cv)` and a pixel around it.
fn disc_box(
    width: usize,
    height: usize,
    cu: f64,
    cv: f64,
    radius: f64,
) -> (usize, usize, usize, usize) {
    let j0 = (cv - radius - 1.0).floor().max(0.0) as usize;
    let j1 = ((cv + radius + 1.0).ceil().max(0.0) as usize).min(height);
    let i0 = (cu - radius - 1.0).floor().max(0.0) as usize;
    let i1 = ((cu + radius + 1.0).ceil().max(0.0) as usize).min(width);
    (i0, i1, j0, j1)
}

impl LambertSphere {
    /// Renders the pixels `(i, j)` of `rect = (i0, i1, j0, j1)` into `out[(j − oy)·stride + i − ox]`.
    ///
    /// On a CPU with AVX2 the same loops are compiled for it (four `f64` lanes where the
    /// baseline has two): the same operations in the same order, so the same bits
    /// (`avx2_render_is_the_baseline_render`), in about half the instructions.
    fn render(
        &self,
        out: &mut [f32],
        stride: usize,
        origin: (usize, usize),
        rect: (usize, usize, usize, usize),
    ) {
        #[cfg(target_arch = "x86_64")]
        if crate::simd::avx2() {
            // SAFETY: `simd::avx2` checked that the CPU has AVX2.
            unsafe { x86::render_avx2(self, out, stride, origin, rect) };
            return;
        }
        self.render_baseline(out, stride, origin, rect);
    }

    /// [`LambertSphere::render`] for the instruction set the crate is built for (inlined into
    /// the AVX2 kernel, which compiles it again with wider vectors).
    #[inline(always)]
    fn render_baseline(
        &self,
        out: &mut [f32],
        stride: usize,
        origin: (usize, usize),
        rect: (usize, usize, usize, usize),
    ) {
        let (radius, sun) = (self.radius, &self.sun);
        // One loop per projection, so that the reflectance inlines without a branch on it.
        match self.projection {
            Projection::Orthographic => self.render_with(out, stride, origin, rect, |x, y, d2| {
                lambert_at_d2(x, y, d2, radius, Projection::Orthographic, sun)
            }),
            Projection::Perspective { f_px } => {
                let dist = (radius * radius + f_px * f_px).sqrt() / radius;
                self.render_with(out, stride, origin, rect, |x, y, d2| {
                    lambert_perspective(x, y, d2, dist, f_px, sun)
                })
            }
        }
    }

    /// [`LambertSphere::render`] with the reflectance `lambert(x, y, x² + y²)` at an offset from the
    /// centre.
    #[inline(always)]
    fn render_with(
        &self,
        out: &mut [f32],
        stride: usize,
        (ox, oy): (usize, usize),
        (i0, i1, j0, j1): (usize, usize, usize, usize),
        lambert: impl Fn(f64, f64, f64) -> Option<f64>,
    ) {
        let (cu, cv, radius) = (self.cu, self.cv, self.radius);
        let n = self.supersample;
        let band = 1.5;
        // Squared distances surely inside the band's inner edge or beyond its outer edge
        // (margins far above rounding); only between them is the distance itself compared with
        // the band. Beyond the outer edge the pixel centre is off the disc: 0.
        let (inner, outer) = (radius - band, radius + band);
        let surely_inner = if inner > 0.0 {
            inner * inner * (1.0 - 1e-9)
        } else {
            -1.0
        };
        let surely_outer = outer * outer * (1.0 + 1e-9);
        if i1 <= i0 {
            return;
        }
        // Per column: the offset from the centre and its square (the same values as computed
        // pixel by pixel).
        let xs: Vec<f64> = (i0..i1).map(|i| i as i64 as f64 + 0.5 - cu).collect();
        let xx: Vec<f64> = xs.iter().map(|x| x * x).collect();
        // The column nearest the centre.
        let nearest = xx
            .iter()
            .enumerate()
            .min_by(|p, q| p.1.total_cmp(q.1))
            .map_or(0, |(k, _)| k);
        for j in j0..j1 {
            let y = j as i64 as f64 + 0.5 - cv;
            let yy = y * y;
            let start = (j - oy) * stride + i0 - ox;
            let row = &mut out[start..start + (i1 - i0)];
            // The columns surely inside the band's inner edge: one interval (`d2` grows with
            // the distance from the centre's column), sampled at the pixel centre without a
            // test per pixel, so that the loop vectorises.
            let (a, b) = inner_span(&xx, nearest, yy, surely_inner);
            // The other columns: tested pixel by pixel (written in the loop, not as a closure,
            // so that it compiles into the AVX2 kernel too).
            for k in (0..a).chain(b..row.len()) {
                let (x, d2) = (xs[k], xx[k] + yy);
                if d2 > surely_outer {
                    row[k] = 0.0;
                    continue;
                }
                let in_band = d2 >= surely_inner && (d2.sqrt() - radius).abs() <= band;
                let value = if in_band {
                    let mut acc = 0.0;
                    for sj in 0..n {
                        let yy = y - 0.5 + (sj as f64 + 0.5) / n as f64;
                        for si in 0..n {
                            let xx = x - 0.5 + (si as f64 + 0.5) / n as f64;
                            acc += lambert(xx, yy, xx * xx + yy * yy).unwrap_or(0.0);
                        }
                    }
                    acc / (n * n) as f64
                } else {
                    lambert(x, y, d2).unwrap_or(0.0)
                };
                row[k] = value as f32;
            }
            for ((slot, &x), &x2) in row[a..b].iter_mut().zip(&xs[a..b]).zip(&xx[a..b]) {
                *slot = lambert(x, y, x2 + yy).unwrap_or(0.0) as f32;
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    //! The template render compiled for AVX2.

    use super::LambertSphere;

    /// [`LambertSphere::render`]'s loops, compiled with AVX2 enabled.
    #[target_feature(enable = "avx2")]
    pub(super) fn render_avx2(
        sphere: &LambertSphere,
        out: &mut [f32],
        stride: usize,
        origin: (usize, usize),
        rect: (usize, usize, usize, usize),
    ) {
        sphere.render_baseline(out, stride, origin, rect);
    }
}

/// The columns `a..b` of the pixels with `xx[k] + yy < limit` (`xx` the squared column offsets
/// from the centre, decreasing then increasing, least at `m`): an interval, empty as `(0, 0)`.
fn inner_span(xx: &[f64], m: usize, yy: f64, limit: f64) -> (usize, usize) {
    let inside = |k: usize| xx[k] + yy < limit;
    // The column nearest the centre is inside if any is.
    if xx.is_empty() || !inside(m) {
        return (0, 0);
    }
    // Start from the closed-form half-width and correct it column by column.
    let half = (limit - yy).max(0.0).sqrt();
    let c = m as f64;
    let mut a = ((c - half).floor().max(0.0) as usize).min(m);
    while a > 0 && inside(a - 1) {
        a -= 1;
    }
    while !inside(a) {
        a += 1;
    }
    let mut b = ((c + half).ceil() as usize).clamp(m + 1, xx.len());
    while b < xx.len() && inside(b) {
        b += 1;
    }
    while !inside(b - 1) {
        b -= 1;
    }
    (a, b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lit_side_faces_the_sun() {
        // Sun toward image up (az = 90°) at α = 90°: the upper half is lit, the lower dark.
        let l = Lighting::new(90.0, 90.0);
        let img = lambert_sphere(64, 64, 32.0, 32.0, 20.0, &l, 4);
        assert!(img.get(32, 16) > 0.5);
        assert_eq!(img.get(32, 48), 0.0);
        // Full phase: peak at the centre, fading to the limb.
        let img = lambert_sphere(64, 64, 32.0, 32.0, 20.0, &Lighting::new(0.0, 0.0), 4);
        assert!((img.get(31, 31) - 1.0).abs() < 0.01);
        assert!(img.get(51, 31) < 0.35);
    }

    #[test]
    fn box_render_is_the_full_render() {
        let l = Lighting::new(35.0, 120.0);
        for (cu, cv, r, p) in [
            (40.3, 37.9, 20.0, Projection::Orthographic),
            (40.3, 37.9, 20.0, Projection::Perspective { f_px: 300.0 }),
            (5.2, 70.6, 12.5, Projection::Perspective { f_px: 900.0 }),
        ] {
            let sphere = LambertSphere::new((cu, cv), r, p, &l, 4);
            let full = sphere.image(80, 76);
            let (part, (x0, y0)) = sphere.lit_box(80, 76);
            for j in 0..full.height {
                for i in 0..full.width {
                    let inside =
                        (x0..x0 + part.width).contains(&i) && (y0..y0 + part.height).contains(&j);
                    let want = if inside {
                        part.get(i - x0, j - y0)
                    } else {
                        0.0
                    };
                    assert_eq!(full.get(i, j).to_bits(), want.to_bits(), "({i}, {j})");
                }
            }
        }
    }

    /// The pixel-by-pixel render the span-split loop replaces: the same bits.
    #[test]
    fn span_render_is_the_pixel_by_pixel_render() {
        let l = Lighting::new(35.0, 120.0);
        for (cu, cv, r, p) in [
            (40.3, 37.9, 20.0, Projection::Orthographic),
            (40.5, 38.0, 20.0, Projection::Perspective { f_px: 300.0 }),
            (5.2, 70.6, 12.5, Projection::Perspective { f_px: 900.0 }),
            (30.0, 30.0, 1.2, Projection::Orthographic),
        ] {
            let img = LambertSphere::new((cu, cv), r, p, &l, 4).image(80, 76);
            let sun = l.sun_camera();
            let (inner, outer) = (r - 1.5, r + 1.5);
            let surely_inner = if inner > 0.0 {
                inner * inner * (1.0 - 1e-9)
            } else {
                -1.0
            };
            for j in 0..img.height {
                for i in 0..img.width {
                    let (x, y) = (i as f64 + 0.5 - cu, j as f64 + 0.5 - cv);
                    let d2 = x * x + y * y;
                    let want = if d2 > outer * outer * (1.0 + 1e-9) {
                        0.0
                    } else if d2 >= surely_inner && (d2.sqrt() - r).abs() <= 1.5 {
                        let mut acc = 0.0;
                        for sj in 0..4 {
                            let yy = y - 0.5 + (sj as f64 + 0.5) / 4.0;
                            for si in 0..4 {
                                let xx = x - 0.5 + (si as f64 + 0.5) / 4.0;
                                acc += lambert_at_d2(xx, yy, xx * xx + yy * yy, r, p, &sun)
                                    .unwrap_or(0.0);
                            }
                        }
                        acc / 16.0
                    } else {
                        lambert_at_d2(x, y, d2, r, p, &sun).unwrap_or(0.0)
                    };
                    assert_eq!(
                        img.get(i, j).to_bits(),
                        (want as f32).to_bits(),
                        "({i}, {j})"
                    );
                }
            }
        }
    }

    /// The render dispatched on the CPU's features (AVX2 where it has them) gives the bits of
    /// the render compiled for the crate's baseline.
    #[test]
    fn avx2_render_is_the_baseline_render() {
        for (cu, cv, r, p, phase, az) in [
            (40.3, 37.9, 20.0, Projection::Orthographic, 35.0, 120.0),
            (
                40.5,
                38.0,
                31.7,
                Projection::Perspective { f_px: 300.0 },
                0.0,
                0.0,
            ),
            (
                5.2,
                70.6,
                12.5,
                Projection::Perspective { f_px: 900.0 },
                95.0,
                250.0,
            ),
            (30.0, 30.0, 1.2, Projection::Orthographic, 10.0, 0.0),
        ] {
            let sphere = LambertSphere::new((cu, cv), r, p, &Lighting::new(phase, az), 4);
            let (w, h) = (83, 76);
            let dispatched = sphere.image(w, h);
            let mut baseline = vec![0.0f32; w * h];
            let rect = disc_box(w, h, cu, cv, r);
            sphere.render_baseline(&mut baseline, w, (0, 0), rect);
            assert!(dispatched.data.iter().any(|&x| x > 0.0));
            for (k, (a, b)) in dispatched.data.iter().zip(&baseline).enumerate() {
                assert_eq!(a.to_bits(), b.to_bits(), "pixel {k} of {cu}, {cv}, {r}");
            }
        }
    }

    #[test]
    fn perspective_tends_to_orthographic_far_away() {
        let l = Lighting::new(50.0, 200.0);
        let ortho = lambert_sphere(64, 64, 32.0, 32.0, 20.0, &l, 4);
        let far = LambertSphere::new(
            (32.0, 32.0),
            20.0,
            Projection::Perspective { f_px: 1e7 },
            &l,
            4,
        )
        .image(64, 64);
        let near = LambertSphere::new(
            (32.0, 32.0),
            20.0,
            Projection::Perspective { f_px: 200.0 },
            &l,
            4,
        )
        .image(64, 64);
        let diff = |a: &Image, b: &Image| {
            a.data
                .iter()
                .zip(&b.data)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0f32, f32::max)
        };
        assert!(diff(&ortho, &far) < 1e-4);
        assert!(diff(&ortho, &near) > 0.01);
        // The limb stays where it was put: at full phase (all the visible disc lit) the same
        // area to within the edge pixels.
        let full = Lighting::new(0.0, 0.0);
        let area = |p: Projection| {
            let img = LambertSphere::new((32.0, 32.0), 20.0, p, &full, 4).image(64, 64);
            img.data.iter().filter(|&&x| x > 0.0).count() as f64
        };
        let (a, b) = (
            area(Projection::Orthographic),
            area(Projection::Perspective { f_px: 200.0 }),
        );
        assert!((a - b).abs() < 0.01 * a, "{a} vs {b}");
    }
}
