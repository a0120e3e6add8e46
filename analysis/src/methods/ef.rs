//! EF, least-squares ellipse fitting to the body's usable limb.
//!
//! 1. Binarise (Otsu's threshold by default) and keep the largest 8-connected component,
//!    grown by hysteresis through the pixels above the faint level (background + 3σ) connected
//!    to it, so that its outline reaches the dim parts of the lit limb too.
//! 2. Boundary points: from each pixel of the component's outer boundary, step outward along
//!    the row or column (whichever is closer to the edge normal) to where the image falls to the
//!    background; the sub-pixel edge is where the last five pixels are best fitted by the
//!    profile of a smooth limb, `A + B·sqrt(e − x)` inside the edge `e` and 0 outside, averaged
//!    over each pixel ([`limb_edge`]): exact for an anti-aliased step edge (`B = 0`) and for the
//!    limb of a Lambertian sphere, whose brightness falls or rises as the square root of depth.
//! 3. Keep the usable limb ([`usable_limb`]): the points where the outline found is within a
//!    pixel of the limb. For a sphere of apparent radius `R` at phase `α`, the terminator
//!    projects to a half-ellipse of semi-axes `R` (across the Sun) and `R·|cos α|` (along it)
//!    that meets the limb where the limb's normal is perpendicular to the Sun's image
//!    direction. Along the normal at angle `θ` from the Sun's image direction (`c = cos θ`) it
//!    lies inside the limb by
//!
//!    `g(θ) = R·(1 − |cos α| / sqrt(c² + cos²α·(1 − c²)))`,
//!
//!    on the anti-Sun side (`c < 0`) for `α < 90°`, on the Sun side for `α > 90°`; at most
//!    `R·(1 − cos α)`, at the anti-Sun point. So
//!    * when `α < 90°` and `R·(1 − cos α) ≤ 1 px` (a small phase, or a small body) the
//!      terminator lies within a pixel of the limb all round: every outline point is kept;
//!    * otherwise only the lit limb is: the points whose normal faces the Sun (`c ≥ cos 80°`),
//!      and beyond 90° only where the lit crescent behind them is at least a pixel wide
//!      (`g(θ) ≥ 1 px`; where it is thinner the edge is the terminator's as much as the limb's).
//!
//!    (Keeping the anti-Sun cusps too, where `g(θ) ≤ 1 px` at any phase, lets terminator points
//!    with noisy normals in at the ends of the arc, where they have the most leverage.)
//!    `R` is half the outline's extent across the Sun's image direction (the lit part of a body
//!    always spans it), and `θ` the angle of the point's edge normal. In a noisy image a point
//!    is used only where the edge gradient (Sobel) exceeds [`MIN_GRADIENT_SIGMA`] times its
//!    noise (`sqrt(12)·σ`): on the soft terminator the gradient is below the noise and its
//!    normals point anywhere. Without the lighting every point is kept.
//! 4. Fit ([`Fit`]): the Halíř–Flusser direct least-squares (algebraic) fit, then, by default,
//!    its geometric refinement (orthogonal point-to-ellipse distances by Levenberg–Marquardt,
//!    [`refine_geometric`]) to all the limb points: the paper's eq. 5. Each point is then re-placed
//!    along the fitted ellipse's normal (the shading gradient tilts the first normals) and the
//!    fit repeated; the centre is the estimate, the mean of the semi-axes the radius.
//!
//!    This project's variants: [`Fit::Algebraic`] (`ef-algebraic`) stops at the algebraic fit;
//!    [`Fit::Trimmed`] (`ef-trim`) repeats the algebraic fit without the points farther than 3
//!    robust standard deviations from it, up to 6 rounds. Trimming is not in the paper: on real
//!    shapes it discards 15–26 % of the boundary and gives EF's worst errors.

use super::shared::{Facts, MemoKey};
use super::{Context, Estimate, Method};
use crate::ellipse::{Ellipse, fit_ellipse, refine_geometric};
use crate::error::Refusal;
use crate::image_io::Image;
use crate::segment::{BBox, grow, label_components, otsu_threshold};

/// Cosine of the widest angle between a kept limb point's outward normal and the Sun direction.
const MIN_SUN_COS: f64 = 0.17; // 80°
/// Least Sobel gradient of a usable edge, in standard deviations of the gradient's noise
/// (`sqrt(12)·σ` for pixel noise `σ`).
pub const MIN_GRADIENT_SIGMA: f64 = 3.0;
/// Fewest limb points a fit is attempted with.
const MIN_POINTS: usize = 12;

/// Most a usable outline point may lie from the limb (px): see the module doc, step 3.
const TERMINATOR_TOLERANCE_PX: f64 = 1.0;

/// How the ellipse is fitted to the limb points.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Fit {
    /// Algebraic start, then orthogonal-distance (geometric) least squares, all points: the
    /// paper's form (`ef`).
    #[default]
    Geometric,
    /// Halíř–Flusser algebraic least squares only, all points (`ef-algebraic`, a variant).
    Algebraic,
    /// Algebraic least squares refitted without the points beyond 3 robust σ, up to 6 rounds
    /// (`ef-trim`, a variant).
    Trimmed,
}

/// Ellipse fitting to the usable limb.
#[derive(Debug, Clone, Copy, Default)]
pub struct Ef {
    /// Binarisation threshold; Otsu's over the body's bounding box when `None`.
    pub threshold: Option<f32>,
    /// The fit.
    pub fit: Fit,
}

/// A sub-pixel edge point and its outward unit normal.
#[derive(Debug, Clone, Copy)]
pub struct EdgePoint {
    pub x: f64,
    pub y: f64,
    pub nx: f64,
    pub ny: f64,
    scan: Scan,
}

/// The scan that placed an edge point: the centre of its first pixel, the scan direction, and the
/// pixel values of its profile (background removed).
#[derive(Debug, Clone, Copy)]
struct Scan {
    x: f64,
    y: f64,
    dx: f64,
    dy: f64,
    profile: [f64; PROFILE],
}

impl EdgePoint {
    /// Places the edge along its scan for an edge normal `(nx, ny)`.
    fn locate(scan: Scan, nx: f64, ny: f64) -> Option<Self> {
        let along = nx * scan.dx + ny * scan.dy;
        let across = nx * scan.dy - ny * scan.dx;
        if along <= 0.0 {
            return None;
        }
        // Centre of the profile's first pixel, then `e − ½` pixels outward.
        let e = limb_edge(&scan.profile, across.abs() / along)? - 0.5;
        Some(Self {
            x: scan.x + e * scan.dx,
            y: scan.y + e * scan.dy,
            nx,
            ny,
            scan,
        })
    }
}

impl Method for Ef {
    fn name(&self) -> &'static str {
        match self.fit {
            Fit::Geometric => "ef",
            Fit::Algebraic => "ef-algebraic",
            Fit::Trimmed => "ef-trim",
        }
    }

    fn estimate(&self, image: &Image, ctx: &Context) -> Result<Estimate, Refusal> {
        let ellipse = self.fit(image, ctx)?.0;
        Ok(Estimate {
            u: ellipse.cx,
            v: ellipse.cy,
            radius_px: Some(0.5 * (ellipse.a + ellipse.b)),
            background: None,
            range: None,
        })
    }
}

impl Ef {
    /// EF with the given fit and Otsu's threshold.
    pub fn new(fit: Fit) -> Self {
        Self {
            threshold: None,
            fit,
        }
    }

    /// The fitted ellipse and the limb points it was fitted to.
    ///
    /// The points are placed twice: first with edge normals from the image gradient, then with
    /// the normals of the first fit (the shading gradient tilts the first ones), and refitted.
    pub fn fit(&self, image: &Image, ctx: &Context) -> Result<(Ellipse, Vec<EdgePoint>), Refusal> {
        let points = self.limb_points(image, ctx)?;
        let sun = ctx.lighting.map_or([0.0, -1.0], |l| l.image_direction());
        let (mut ellipse, mut points) = self.fit_points(points, sun)?;
        let relocated: Vec<EdgePoint> = points
            .iter()
            .filter_map(|p| {
                let (nx, ny) = ellipse_normal(&ellipse, p.x, p.y);
                EdgePoint::locate(p.scan, nx, ny)
            })
            .collect();
        if relocated.len() >= MIN_POINTS {
            (ellipse, points) = self.fit_points(relocated, sun)?;
        }
        let size = (image.width.max(image.height)) as f64;
        if !(ellipse.a < 4.0 * size && ellipse.cx.is_finite() && ellipse.cy.is_finite()) {
            return Err(Refusal::ImplausibleFit);
        }
        Ok((ellipse, points))
    }

    /// The ellipse of [`Ef::fit`]'s kind through `points`, and the points it kept.
    fn fit_points(
        &self,
        points: Vec<EdgePoint>,
        sun: [f64; 2],
    ) -> Result<(Ellipse, Vec<EdgePoint>), Refusal> {
        match self.fit {
            Fit::Trimmed => fit_trimmed(points, sun),
            Fit::Algebraic => Ok((fit_sun_up(&points, sun)?, points)),
            Fit::Geometric => {
                let start = fit_sun_up(&points, sun)?;
                let xy: Vec<(f64, f64)> = points.iter().map(|p| (p.x, p.y)).collect();
                Ok((refine_geometric(&xy, &start)?, points))
            }
        }
    }

    /// The sub-pixel outline points of the body, lit limb only when the lighting is known.
    ///
    /// They depend only on the image, the threshold and the lighting, so they are found once
    /// per image for every EF form ([`super::shared`]).
    pub fn limb_points(&self, image: &Image, ctx: &Context) -> Result<Vec<EdgePoint>, Refusal> {
        let facts = super::shared::facts(image);
        let lighting = ctx.lighting.map_or([u64::MAX; 2], |l| {
            [l.phase_deg.to_bits(), l.azimuth_deg.to_bits()]
        });
        let key = MemoKey {
            what: "ef limb points",
            params: vec![
                self.threshold.map_or(u64::MAX, |t| t.to_bits() as u64),
                lighting[0],
                lighting[1],
            ],
        };
        facts
            .memo(key, || self.find_limb_points(&facts, ctx))
            .as_ref()
            .clone()
    }

    /// [`Ef::limb_points`], computed.
    fn find_limb_points(&self, facts: &Facts, ctx: &Context) -> Result<Vec<EdgePoint>, Refusal> {
        let image = facts.image();
        let det = facts.detection()?;
        let bg = det.stats.background;
        let region = det.bbox.grown(3, image.width, image.height);
        let t = self
            .threshold
            .unwrap_or_else(|| otsu_threshold(image, region));
        let faint = if det.faint_threshold < t {
            det.faint_threshold
        } else {
            bg + 0.5 * (t - bg)
        };
        let min_gradient = MIN_GRADIENT_SIGMA * 12f64.sqrt() * det.stats.noise_sigma as f64;
        let (rw, rh) = (region.width(), region.height());
        let at = |x: usize, y: usize| image.get(region.x0 + x, region.y0 + y);

        // The largest bright component, and the pixels outside it reachable from the region's rim.
        let mask: Vec<bool> = (0..rw * rh).map(|k| at(k % rw, k / rw) > t).collect();
        let (labels, comps) = label_components(&mask, rw, rh);
        let body = comps
            .iter()
            .max_by_key(|c| c.area)
            .ok_or(Refusal::Blank)?
            .label;
        let mut inside: Vec<bool> = labels.iter().map(|&l| l == body).collect();
        grow(&mut inside, rw, rh, |k| at(k % rw, k / rw) > faint);
        let outside = flood_outside(&inside, rw, rh);

        let mut points = Vec::new();
        for y in 1..rh - 1 {
            for x in 1..rw - 1 {
                if !inside[y * rw + x] {
                    continue;
                }
                for (dx, dy) in [(1isize, 0isize), (-1, 0), (0, 1), (0, -1)] {
                    let (qx, qy) = ((x as isize + dx) as usize, (y as isize + dy) as usize);
                    if !outside[qy * rw + qx] {
                        continue;
                    }
                    if let Some(p) = edge_point(
                        image,
                        &region,
                        (x, y),
                        (dx, dy),
                        (t, faint, bg),
                        min_gradient,
                    ) {
                        points.push(p);
                    }
                }
            }
        }
        if let Some(l) = ctx.lighting {
            let [sx, sy] = l.image_direction();
            // Half the outline's extent across the Sun's image direction.
            let (lo, hi) = points
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                    let d = -p.x * sy + p.y * sx;
                    (lo.min(d), hi.max(d))
                });
            let radius = 0.5 * (hi - lo).max(0.0);
            points.retain(|p| usable_limb(p.nx * sx + p.ny * sy, l.phase_deg, radius));
        }
        if points.len() < MIN_POINTS {
            return Err(Refusal::NoLimb);
        }
        Ok(points)
    }
}

/// How far inside the limb of a sphere of apparent radius `radius_px` its terminator lies at
/// phase `phase_deg`, along the limb normal whose cosine with the Sun's image direction is
/// `cos_sun` (`g(θ)` of the module doc; the terminator is on the anti-Sun side below 90°, on
/// the Sun side above).
pub fn terminator_gap(cos_sun: f64, phase_deg: f64, radius_px: f64) -> f64 {
    let ca = phase_deg.to_radians().cos();
    let c2 = cos_sun.clamp(-1.0, 1.0).powi(2);
    let denom = (c2 + ca * ca * (1.0 - c2)).sqrt();
    if denom <= 0.0 {
        return 0.0; // α = 90° at the cusps: the terminator is the line across the disc
    }
    radius_px * (1.0 - ca.abs() / denom)
}

/// Whether an outline point whose outward normal has cosine `cos_sun` with the Sun's image
/// direction is usable for a body of apparent radius `radius_px` at phase `phase_deg`: within a
/// pixel of the limb by the rule of the module doc, step 3.
pub fn usable_limb(cos_sun: f64, phase_deg: f64, radius_px: f64) -> bool {
    let phase = phase_deg.abs();
    if phase < 90.0 && radius_px * (1.0 - phase.to_radians().cos()) <= TERMINATOR_TOLERANCE_PX {
        return true; // the terminator is within a pixel of the limb all round
    }
    cos_sun >= MIN_SUN_COS
        && (phase <= 90.0 || terminator_gap(cos_sun, phase, radius_px) >= TERMINATOR_TOLERANCE_PX)
}

/// Fits an ellipse, then drops points farther from it than 3 robust standard deviations of the
/// distances (at least 0.5 px) and refits, until no point is dropped (at most 6 rounds).
fn fit_trimmed(
    mut points: Vec<EdgePoint>,
    sun: [f64; 2],
) -> Result<(Ellipse, Vec<EdgePoint>), Refusal> {
    let mut ellipse = fit_sun_up(&points, sun)?;
    for _ in 0..6 {
        let dist: Vec<f64> = points
            .iter()
            .map(|p| ellipse_distance(&ellipse, p.x, p.y))
            .collect();
        let mut sorted = dist.clone();
        sorted.sort_by(f64::total_cmp);
        let cut = (3.0 * 1.4826 * sorted[sorted.len() / 2]).max(0.5);
        let kept: Vec<EdgePoint> = points
            .iter()
            .zip(&dist)
            .filter(|&(_, &d)| d <= cut)
            .map(|(p, _)| *p)
            .collect();
        if kept.len() == points.len() || kept.len() < MIN_POINTS {
            break;
        }
        points = kept;
        ellipse = fit_sun_up(&points, sun)?;
    }
    Ok((ellipse, points))
}

/// Approximate distance from `(x, y)` to the ellipse (Sampson: `|F| / |∇F|`).
fn ellipse_distance(e: &Ellipse, x: f64, y: f64) -> f64 {
    let (s, c) = e.angle.sin_cos();
    let (dx, dy) = (x - e.cx, y - e.cy);
    let (p, q) = ((c * dx + s * dy) / e.a, (-s * dx + c * dy) / e.b);
    let f = p * p + q * q - 1.0;
    let g = 2.0 * ((p / e.a).powi(2) + (q / e.b).powi(2)).sqrt();
    if g > 0.0 { f.abs() / g } else { f64::INFINITY }
}

/// Fits an ellipse to the points rotated so that the light vector `sun` points to image up
/// (`−v`), and rotates the result back.
fn fit_sun_up(points: &[EdgePoint], sun: [f64; 2]) -> Result<Ellipse, Refusal> {
    // Rotation taking (sx, sy) to (0, −1): cos θ = −sy, sin θ = −sx.
    let (c, s) = (-sun[1], -sun[0]);
    let rotated: Vec<(f64, f64)> = points
        .iter()
        .map(|p| (c * p.x - s * p.y, s * p.x + c * p.y))
        .collect();
    let e = fit_ellipse(&rotated)?;
    Ok(Ellipse {
        cx: c * e.cx + s * e.cy,
        cy: -s * e.cx + c * e.cy,
        a: e.a,
        b: e.b,
        angle: e.angle - s.atan2(c),
    })
}

/// The outward unit normal of the ellipse's level set through `(x, y)`.
fn ellipse_normal(e: &Ellipse, x: f64, y: f64) -> (f64, f64) {
    let (s, c) = e.angle.sin_cos();
    let (dx, dy) = (x - e.cx, y - e.cy);
    // In the ellipse's own axes the gradient is (p / a², q / b²); rotate it back.
    let (p, q) = (c * dx + s * dy, -s * dx + c * dy);
    let (gp, gq) = (p / (e.a * e.a), q / (e.b * e.b));
    let (gx, gy) = (c * gp - s * gq, s * gp + c * gq);
    let n = gx.hypot(gy);
    if n > 0.0 {
        (gx / n, gy / n)
    } else {
        (0.0, 0.0)
    }
}

/// Pixels not in `inside` that connect (4-neighbours) to the rim of the grid.
fn flood_outside(inside: &[bool], w: usize, h: usize) -> Vec<bool> {
    let mut out = vec![false; w * h];
    let mut stack: Vec<usize> = Vec::new();
    for x in 0..w {
        stack.push(x);
        stack.push((h - 1) * w + x);
    }
    for y in 0..h {
        stack.push(y * w);
        stack.push(y * w + w - 1);
    }
    while let Some(k) = stack.pop() {
        if inside[k] || out[k] {
            continue;
        }
        out[k] = true;
        let (x, y) = (k % w, k / w);
        if x > 0 {
            stack.push(k - 1);
        }
        if x + 1 < w {
            stack.push(k + 1);
        }
        if y > 0 {
            stack.push(k - w);
        }
        if y + 1 < h {
            stack.push(k + w);
        }
    }
    out
}

/// The edge met stepping from body pixel `(x, y)` (region coordinates) along `(dx, dy)`, given
/// the bright, faint and background levels; none where the edge's Sobel gradient is below
/// `min_gradient`.
fn edge_point(
    image: &Image,
    region: &BBox,
    (x, y): (usize, usize),
    (dx, dy): (isize, isize),
    (bright, faint, bg): (f32, f32, f32),
    min_gradient: f64,
) -> Option<EdgePoint> {
    let (ax, ay) = ((region.x0 + x) as isize, (region.y0 + y) as isize);
    let value = |k: isize| -> Option<f32> {
        let (px, py) = (ax + k * dx, ay + k * dy);
        (px >= 0 && py >= 0 && (px as usize) < image.width && (py as usize) < image.height)
            .then(|| image.get(px as usize, py as usize))
    };
    // Step outward to the first pixel at the background; give up on re-entering the bright body.
    let mut k = 1;
    let stop = loop {
        let v = value(k)?;
        if v <= faint {
            break k;
        }
        if v > bright || k > 64 {
            return None;
        }
        k += 1;
    };
    let last = stop - 1;
    // Outward normal from the Sobel gradient at the last pixel above the background.
    let (lx, ly) = (ax + last * dx, ay + last * dy);
    if lx < 1 || ly < 1 || lx as usize + 1 >= image.width || ly as usize + 1 >= image.height {
        return None;
    }
    let g = |i: isize, j: isize| image.get((lx + i) as usize, (ly + j) as usize) as f64;
    let gx = g(1, -1) + 2.0 * g(1, 0) + g(1, 1) - g(-1, -1) - 2.0 * g(-1, 0) - g(-1, 1);
    let gy = g(-1, 1) + 2.0 * g(0, 1) + g(1, 1) - g(-1, -1) - 2.0 * g(0, -1) - g(1, -1);
    let norm = gx.hypot(gy);
    if norm <= 0.0 || norm < min_gradient {
        return None;
    }
    let (nx, ny) = (-gx / norm, -gy / norm);
    // Only the axis closest to the normal places this edge.
    if nx * (dx as f64) + ny * (dy as f64) < 0.7 {
        return None;
    }
    // The last pixels up to the background, fitted with the profile of a smooth limb.
    let first = last + 2 - PROFILE as isize;
    let mut profile = [0.0f64; PROFILE];
    for (j, p) in profile.iter_mut().enumerate() {
        *p = (value(first + j as isize)? - bg) as f64;
    }
    let scan = Scan {
        x: (ax + first * dx) as f64 + 0.5,
        y: (ay + first * dy) as f64 + 0.5,
        dx: dx as f64,
        dy: dy as f64,
        profile,
    };
    EdgePoint::locate(scan, nx, ny)
}

/// Pixels in an edge profile: the last [`PROFILE`] pixels up to and including the first one at
/// the background.
pub const PROFILE: usize = 7;

/// Sub-pixel edge of a profile of pixel means `m[j]` (pixel `j` covers `[j, j+1)`, the body on the
/// low side, `m[PROFILE − 1]` at the background): the `e` in `[PROFILE − 3, PROFILE]` minimising
/// the least-squares misfit of the pixel means of the smooth-limb profile
/// `f(x) = A + B·sqrt(e − x) + C·(e − x)` for `x < e`, 0 beyond, with `A`, `B`, `C` solved
/// linearly for each `e`. (Near a smooth limb, Lambertian shading is a constant, a linear term
/// from the Sun-facing slope and a square root from the normal turning away from the camera.)
///
/// `slant` is the tangent of the angle between the edge normal and the scan line: each pixel then
/// averages the profile over edge positions `e ± slant/2` across its height.
///
/// Each misfit evaluation computes the half powers at the pixel boundaries once, for the two
/// pixels that share each boundary (was twice, and four times for the unslanted profile). The
/// arguments are rounded in another order (`e − (j+1)` for `(e − j) − 1`): over 27 images of
/// nine cube models (spp 4) `ef` moved by at most 1.3·10⁻⁶ px, `ef-trim` by 7·10⁻⁸ px.
pub fn limb_edge(m: &[f64; PROFILE], slant: f64) -> Option<f64> {
    // Pixel means over [s−1, s] of the step, the root and the ramp (arguments are the distance
    // from the pixel's inner side to the edge), and their antiderivatives for the slanted case.
    // Powers s^{k/2} of the positive part, by one square root.
    let half_powers = |s: f64| -> [f64; 6] {
        if s <= 0.0 {
            return [0.0; 6];
        }
        let r = s.sqrt();
        [r, s, s * r, s * s, s * s * r, s * s * s]
    };
    let t = slant.abs().min(1.5);
    // The basis functions of pixel `j` at edge `e`, from the half powers at `e − k` (`k` from 0
    // to PROFILE; pixel `j` spans the distances `e − j − 1 … e − j`), each computed once.
    let basis_all = |e: f64| -> [[f64; 3]; PROFILE] {
        let mut out = [[0.0; 3]; PROFILE];
        if t < 1e-6 {
            let hp: [[f64; 6]; PROFILE + 1] = std::array::from_fn(|k| half_powers(e - k as f64));
            for (j, g) in out.iter_mut().enumerate() {
                let s = e - j as f64;
                *g = [
                    s.clamp(0.0, 1.0),
                    (2.0 / 3.0) * (hp[j][2] - hp[j + 1][2]),
                    0.5 * (hp[j][3] - hp[j + 1][3]),
                ];
            }
        } else {
            let lo: [[f64; 6]; PROFILE + 1] =
                std::array::from_fn(|k| half_powers(e - k as f64 - 0.5 * t));
            let hi: [[f64; 6]; PROFILE + 1] =
                std::array::from_fn(|k| half_powers(e - k as f64 + 0.5 * t));
            let integrals = |a: &[f64; 6], b: &[f64; 6]| -> [f64; 3] {
                [
                    0.5 * (a[3] - b[3]),
                    (4.0 / 15.0) * (a[4] - b[4]),
                    (a[5] - b[5]) / 6.0,
                ]
            };
            for (j, g) in out.iter_mut().enumerate() {
                let (l, h) = (integrals(&lo[j], &lo[j + 1]), integrals(&hi[j], &hi[j + 1]));
                *g = [(h[0] - l[0]) / t, (h[1] - l[1]) / t, (h[2] - l[2]) / t];
            }
        }
        out
    };
    let misfit = |e: f64| -> f64 {
        let mut ata = [[0.0; 3]; 3];
        let mut atm = [0.0; 3];
        let mut mm = 0.0;
        for (&v, g) in m.iter().zip(basis_all(e)) {
            // The upper triangle only: `g[c]·g[r]` is `g[r]·g[c]`, bit for bit, so the lower
            // one, copied below, holds the sums it would have summed itself.
            for r in 0..3 {
                for c in r..3 {
                    ata[r][c] += g[r] * g[c];
                }
                atm[r] += g[r] * v;
            }
            mm += v * v;
        }
        (ata[1][0], ata[2][0], ata[2][1]) = (ata[0][1], ata[0][2], ata[1][2]);
        let coef = solve_spd(ata, atm);
        mm - (0..3).map(|r| coef[r] * atm[r]).sum::<f64>()
    };
    let steps = 24;
    let (lo, hi) = ((PROFILE - 3) as f64, PROFILE as f64);
    let grid: Vec<f64> = (0..=steps)
        .map(|k| misfit(lo + (hi - lo) * k as f64 / steps as f64))
        .collect();
    let k = (0..=steps).min_by(|&a, &b| grid[a].total_cmp(&grid[b]))?;
    let dx = (hi - lo) / steps as f64;
    // Golden-section refinement inside the neighbouring grid cells.
    let (mut a, mut b) = (
        lo + dx * (k.max(1) - 1) as f64,
        lo + dx * (k + 1).min(steps) as f64,
    );
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut x1, mut x2) = (b - g * (b - a), a + g * (b - a));
    let (mut f1, mut f2) = (misfit(x1), misfit(x2));
    for _ in 0..24 {
        if f1 <= f2 {
            (b, x2, f2) = (x2, x1, f1);
            x1 = b - g * (b - a);
            f1 = misfit(x1);
        } else {
            (a, x1, f1) = (x1, x2, f2);
            x2 = a + g * (b - a);
            f2 = misfit(x2);
        }
    }
    let e = 0.5 * (a + b);
    e.is_finite().then_some(e)
}

/// Least-squares coefficients from the normal equations `A x = b` (`A` symmetric positive
/// semi-definite), dropping directions that the data do not determine.
#[allow(clippy::needless_range_loop)]
fn solve_spd(mut a: [[f64; 3]; 3], mut b: [f64; 3]) -> [f64; 3] {
    let scale = a[0][0].max(a[1][1]).max(a[2][2]);
    let mut x = [0.0; 3];
    let mut active = [true; 3];
    // Gaussian elimination with diagonal pivoting; a vanishing pivot drops that basis function.
    for k in 0..3 {
        if a[k][k] <= 1e-10 * scale {
            active[k] = false;
            continue;
        }
        for r in k + 1..3 {
            let f = a[r][k] / a[k][k];
            for c in k..3 {
                a[r][c] -= f * a[k][c];
            }
            b[r] -= f * b[k];
        }
    }
    for k in (0..3).rev() {
        if !active[k] {
            continue;
        }
        let s: f64 = (k + 1..3).map(|c| a[k][c] * x[c]).sum();
        x[k] = (b[k] - s) / a[k][k];
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lighting::Lighting;
    use crate::sphere::lambert_sphere;

    #[test]
    fn terminator_gap_of_a_sphere() {
        let r = 150.0;
        // At the anti-Sun point the gap is R (1 − cos α); at the cusps 0.
        for phase in [3.0f64, 30.0, 60.0] {
            let want = r * (1.0 - phase.to_radians().cos());
            assert!((terminator_gap(-1.0, phase, r) - want).abs() < 1e-9);
            assert!(terminator_gap(0.0, phase, r).abs() < 1e-9);
        }
        // Beyond 90° the crescent is R (1 − |cos α|) wide at the sub-solar limb point.
        assert!((terminator_gap(1.0, 150.0, r) - r * (1.0 - 0.75f64.sqrt())).abs() < 1e-9);
    }

    #[test]
    fn usable_limb_at_0_3_30_and_90_degrees() {
        let r = 150.0; // 3°: R (1 − cos α) = 0.21 px; 30°: 20 px
        let cosines: Vec<f64> = (0..=40).map(|k| -1.0 + k as f64 / 20.0).collect();
        let kept = |phase: f64, r: f64| -> Vec<f64> {
            cosines
                .iter()
                .copied()
                .filter(|&c| usable_limb(c, phase, r))
                .collect()
        };
        let lit: Vec<f64> = cosines
            .iter()
            .copied()
            .filter(|&c| c >= MIN_SUN_COS)
            .collect();
        // 0° and 3°: the whole outline (the terminator is within a pixel of the limb) ...
        assert_eq!(kept(0.0, r), cosines);
        assert_eq!(kept(3.0, r), cosines);
        // ... unless the body is large enough for the gap to exceed a pixel (R > 730 px).
        assert_eq!(kept(3.0, 1000.0), lit);
        // 30°: the terminator lies up to 20 px inside: the lit limb only; a 7-px body keeps all.
        assert_eq!(kept(30.0, r), lit);
        assert_eq!(kept(30.0, 7.0), cosines);
        // 90°: the lit limb within 80° of the Sun, whatever the size.
        assert_eq!(kept(90.0, r), lit);
        assert_eq!(kept(90.0, 1.0), lit);
        // 150°, R = 100: the crescent near the cusps is thinner than a pixel.
        assert!(usable_limb(1.0, 150.0, 100.0) && !usable_limb(0.2, 150.0, 100.0));
        assert!(!usable_limb(-1.0, 150.0, 100.0));
    }

    #[test]
    fn limb_points_cover_the_outline_the_phase_allows() {
        // A sphere of radius 100 px with the Sun toward +u: the fraction of points on the
        // anti-Sun half (normal toward −u).
        let (cu, cv, r) = (128.3, 127.6, 100.0);
        let anti_sun = |phase: f64| {
            let lighting = Lighting::new(phase, 0.0);
            let img = lambert_sphere(256, 256, cu, cv, r, &lighting, 4);
            let ctx = Context {
                lighting: Some(lighting),
                ..Context::default()
            };
            let pts = Ef::default().limb_points(&img, &ctx).unwrap();
            pts.iter().filter(|p| p.x < cu - 1.0).count() as f64 / pts.len() as f64
        };
        let (p0, p3, p30, p90) = (anti_sun(0.0), anti_sun(3.0), anti_sun(30.0), anti_sun(90.0));
        println!(
            "anti-Sun share of limb points: 0° {p0:.2}, 3° {p3:.2}, 30° {p30:.2}, 90° {p90:.2}"
        );
        assert!(p0 > 0.4 && p3 > 0.4, "{p0} {p3}");
        assert!(p30 < 0.02 && p90 < 0.02, "{p30} {p90}");
    }

    /// Pixel means of the limb profile `a + b·sqrt(e − x)` by fine sampling.
    fn profile(a: f64, b: f64, e: f64) -> [f64; PROFILE] {
        let mut m = [0.0; PROFILE];
        let n = 4000;
        for (j, v) in m.iter_mut().enumerate() {
            for s in 0..n {
                let x = j as f64 + (s as f64 + 0.5) / n as f64;
                if x < e {
                    *v += (a + b * (e - x).sqrt()) / n as f64;
                }
            }
        }
        m
    }

    #[test]
    fn limb_edge_of_steps_and_root_profiles() {
        for (a, b, e) in [
            (1.0, 0.0, 5.3),
            (1.0, 0.0, 6.9),
            (0.0, 1.0, 5.7),
            (0.5, 0.3, 6.2),
            (0.5, -0.2, 5.55),
        ] {
            let got = limb_edge(&profile(a, b, e), 0.0).unwrap();
            assert!((got - e).abs() < 2e-3, "{a} {b} {e}: {got}");
        }
    }

    /// The edges of 3000 seeded profiles (smooth limbs with noise and random ones, slanted or
    /// not), hashed bit for bit: the value the fit gave before its normal equations were summed
    /// over the upper triangle, so that a change to the fit that moves any edge by one bit shows.
    #[test]
    fn limb_edges_keep_their_bits() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut uniform = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut cases, mut hash) = (0, 0u64);
        for n in 0..3000 {
            let m: [f64; PROFILE] = if n % 3 == 0 {
                std::array::from_fn(|_| 200.0 * uniform() - 20.0)
            } else {
                let e = 4.0 + 3.0 * uniform();
                let p = profile(0.2 + uniform(), uniform() - 0.3, e);
                std::array::from_fn(|j| 180.0 * p[j] + 2.0 * (uniform() - 0.5))
            };
            let slant = match n % 4 {
                0 => 0.0,
                1 => 1e-7,
                2 => 3.0 * uniform() - 1.5,
                _ => 2.5 * uniform(),
            };
            let got = limb_edge(&m, slant);
            hash = renderer::sampling::splitmix64_step(hash ^ got.map_or(u64::MAX, f64::to_bits));
            cases += usize::from(got.is_some());
        }
        assert!(cases > 2900, "{cases}");
        assert_eq!(hash, 0xa6ef_802b_682c_25b1, "{hash:#018x}");
    }
}
