//! Phase-corrected CoB and IWC (`cob-pc`, `iwc-pc`, `cob-pc-ls`, `iwc-pc-ls`): this project's
//! variants of the paper's centroids that subtract the photocentre offset of a sphere seen in
//! perspective at the image's phase angle.
//!
//! At phase `α` the centre of brightness of a sphere lies toward the Sun by `Δ = k(α, ρ)·R`,
//! `R` the apparent radius (pixels) and `ρ` the sphere's angular radius (`tan ρ = R / f`). For a
//! distant observer (`ρ → 0`) and Lambert's law the offsets are closed forms
//! (`docs/design.md`): CoB `k = (3π/16)·sin α(1 + cos α)/(sin α + (π − α)cos α)`, IWC
//! `k = 16[(π − α)sin 2α + 1 − cos 2α]/[15π(1 + cos α)²]`. From 14.3 radii (the paper study's
//! framing) the visible cap is smaller than a hemisphere and the view direction changes across
//! the disc, which changes `k` by a few per cent: pixels at high phase. So `k` is computed here
//! for the sphere in perspective, by quadrature over the visible sphere:
//!
//! Unit sphere centred at distance `d = 1/sin ρ` on the boresight, Sun at azimuth 0 (image `+u`;
//! the offset of any other azimuth is the same, turned). A surface point at colatitude `θ` from
//! the sub-camera point and azimuth `φ` from the Sun's side has normal
//! `n = (sin θ cos φ, sin θ sin φ, −cos θ)`, position `P = (0, 0, d) + n`, incidence
//! `μ0 = sin α sin θ cos φ + cos α cos θ`, emission `μ = (d cos θ − 1)/|P|` (visible where
//! `cos θ > 1/d`) and image coordinate `x = P_x / P_z` (tangent-plane units). The surface element
//! `dA = sin θ dθ dφ` covers the image area `μ dA |P| / P_z³`, so with radiance `I` (Lambert
//! `μ0`, Lommel–Seeliger `μ0/(μ0 + μ)`, any constant factor cancels)
//!
//! `k = ∫ Iᵖ x w / (tan ρ · ∫ Iᵖ w)`, `w = (d cos θ − 1) sin θ / P_z³`, `p = 1` (CoB), `2` (IWC),
//!
//! over the lit visible part. For each `θ` the lit `φ` are `|φ| ≤ acos(−cot θ cot α)`, so the
//! integral is taken exactly over the lit region by Gauss–Legendre in `φ` on `[0, φ_max(θ)]` and
//! in `θ` on `[0, acos(1/d)]`, split where the lit arc closes (`θ = |90° − α|`): converged to
//! better than 1e-7 of `R` (tested against the closed forms as `ρ → 0`).
//!
//! The estimate: the paper's CoB or IWC (measured background, body pixels), the apparent radius
//! `R` from a geometric circle fit to EF's lit-limb points (those EF's own fit uses; where that
//! fit fails or runs away, half the body's extent across the Sun direction), `f` from
//! the camera (sidecar); without `f` a distant observer is assumed. The centroid moved by `k·R`
//! away from the Sun's image direction places the model sphere, whose pixel image
//! ([`pixel_offset`]: each pixel the mean radiance over its area, as rendered) gives the offset
//! subtracted. The pixel image matters for IWC: squaring a pixel's mean is not averaging the
//! square, which at the lit limb (pixels partly covered, steep shading) shifts the IWC of the
//! pixels from the continuous `k` by ≈ 0.1 px at any resolution; for CoB the two agree within
//! 1e-3 px. The sphere is taken on the boresight (the study's pointing); off it, by up to half a
//! 10° field, its outline is stretched by under 0.4 %. Which photometric law is
//! assumed is part of the method's name: `cob-pc` / `iwc-pc` assume Lambert (the law the CLS
//! templates assume too, and the closer of the two to the paper's Principled diffuse); `-ls`
//! assumes Lommel–Seeliger. They need the lighting (refused as `no_lighting` without it).

use super::cob::{Background, weighted_centroid};
use super::ef::{Ef, Fit};
use super::{Context, Estimate, Method};
use crate::error::Refusal;
use crate::image_io::Image;

/// The photometric law a phase correction assumes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Photometry {
    /// `I ∝ μ0`.
    Lambert,
    /// `I ∝ μ0 / (μ0 + μ)`.
    LommelSeeliger,
}

impl Photometry {
    fn radiance(self, mu0: f64, mu: f64) -> f64 {
        match self {
            Photometry::Lambert => mu0,
            Photometry::LommelSeeliger => {
                if mu0 + mu > 0.0 {
                    mu0 / (mu0 + mu)
                } else {
                    0.0
                }
            }
        }
    }
}

/// Gauss–Legendre nodes and weights on `[-1, 1]` (Newton on the Legendre recurrence).
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let k = k as f64;
                    (p0, p1) = (p1, ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k);
                }
                dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-15 {
                    break;
                }
            }
            (x, 2.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// Gauss–Legendre nodes per sub-interval (θ) and per lit arc (φ).
const NODES: usize = 64;

fn nodes() -> &'static [(f64, f64)] {
    static GL: std::sync::OnceLock<Vec<(f64, f64)>> = std::sync::OnceLock::new();
    GL.get_or_init(|| gauss_legendre(NODES))
}

/// The photocentre offset toward the Sun of a sphere of angular radius `rho_rad` (0: a distant
/// observer) at phase `phase_rad`, with weights `Iᵖ` (`power` 1: CoB, 2: IWC), as a fraction of
/// its apparent radius (see the module docs). `None` where no part of the visible disc is lit.
pub fn sphere_offset(
    photometry: Photometry,
    power: i32,
    phase_rad: f64,
    rho_rad: f64,
) -> Option<f64> {
    // A distant observer is the limit ρ → 0; the offset changes by O(ρ), so 1e-10 rad is it.
    let rho = rho_rad.max(1e-10);
    let d = 1.0 / rho.sin();
    let horizon = (1.0 / d).acos();
    let (sa, ca) = phase_rad.sin_cos();
    // Where the lit arc at colatitude θ closes (full circle below it for α < 90°; nothing below
    // it for α > 90°).
    let split = (std::f64::consts::FRAC_PI_2 - phase_rad).abs();
    let mut bounds = vec![0.0];
    if split > 0.0 && split < horizon {
        bounds.push(split);
    }
    bounds.push(horizon);
    let gl = nodes();
    let (mut num, mut den) = (0.0, 0.0);
    for seg in bounds.windows(2) {
        let (t0, t1) = (seg[0], seg[1]);
        // Beyond the split the lit arc opens as sqrt(θ − split): θ = t0 + (t1 − t0)·s² makes
        // the integrand smooth in s.
        let opens = seg[0] > 0.0;
        for &(xs, ws) in gl {
            let s01 = 0.5 * (xs + 1.0);
            let (t, wt, th) = if opens {
                (t0 + (t1 - t0) * s01 * s01, ws, (t1 - t0) * s01)
            } else {
                (t0 + (t1 - t0) * s01, ws, 0.5 * (t1 - t0))
            };
            let (st, ct) = t.sin_cos();
            // Lit where sin α sin θ cos φ > −cos α cos θ.
            let phi_max = if sa * st <= 1e-300 {
                if ca * ct > 0.0 {
                    std::f64::consts::PI
                } else {
                    0.0
                }
            } else {
                (-ca * ct / (sa * st)).clamp(-1.0, 1.0).acos()
            };
            if phi_max <= 0.0 {
                continue;
            }
            let pz = d - ct;
            let w_theta = (d * ct - 1.0) * st / pz.powi(3);
            let (pm, ph) = (0.5 * phi_max, 0.5 * phi_max);
            for &(xp, wp) in gl {
                let phi = pm + ph * xp;
                let cp = phi.cos();
                let (px, py) = (st * cp, st * phi.sin());
                let mu0 = (sa * st * cp + ca * ct).max(0.0);
                let len = (px * px + py * py + pz * pz).sqrt();
                let mu = ((d * ct - 1.0) / len).max(0.0);
                let i = photometry.radiance(mu0, mu).powi(power);
                let w = wt * th * wp * ph * w_theta * i;
                num += w * px / pz;
                den += w;
            }
        }
    }
    (den > 0.0).then(|| num / den / rho.tan())
}

/// Supersampling of a pixel the limb or the terminator crosses: `SUPER × SUPER` samples.
const SUPER: usize = 16;

/// The offset `[du, dv]` (pixels) from the centre to the weighted centroid (weights `Iᵖ` of
/// each pixel's mean radiance) of the model sphere's pixel image: apparent radius `radius` px,
/// centre at `centre` in image coordinates, on the boresight of a camera of focal length `f`
/// px (`None`: a distant observer), lit as `lighting` says, in a frame of `frame` = `[width,
/// height]` pixels (pixels beyond it do not count). Each pixel is its mean radiance, as
/// the renderer's box filter gives it: the centre sample where the pixel's corners agree (all
/// lit, all dark or all off the disc), `SUPER²` samples where the limb or the terminator
/// crosses it. `None` if nothing is lit.
pub fn pixel_offset(
    photometry: Photometry,
    power: i32,
    lighting: &crate::lighting::Lighting,
    radius: f64,
    f: Option<f64>,
    centre: [f64; 2],
    frame: [usize; 2],
) -> Option<[f64; 2]> {
    // A distant observer: the sphere from 1e6 radii.
    let f = f.unwrap_or(radius * 1e6);
    let d = 1.0 / (radius / f).atan().sin();
    let sun = lighting.sun_camera();
    // Radiance at image point (x, y) relative to the centre (px); NaN off the sphere.
    let sample = |x: f64, y: f64| -> f64 {
        let (rx, ry, rz) = (x, y, f);
        let len = (rx * rx + ry * ry + rz * rz).sqrt();
        let (rx, ry, rz) = (rx / len, ry / len, rz / len);
        let b = rz * d;
        let disc = b * b - (d * d - 1.0);
        if disc < 0.0 {
            return f64::NAN;
        }
        let t = b - disc.sqrt();
        let n = [t * rx, t * ry, t * rz - d];
        let mu0 = n[0] * sun[0] + n[1] * sun[1] + n[2] * sun[2];
        let mu = -(n[0] * rx + n[1] * ry + n[2] * rz);
        if mu0 <= 0.0 {
            0.0
        } else {
            photometry.radiance(mu0, mu.max(0.0))
        }
    };
    // The disc and a margin, within the frame (the image has no pixels beyond it).
    let margin = radius + 3.0;
    let (w, h) = (frame[0] as f64, frame[1] as f64);
    let (i0, i1) = (
        (centre[0] - margin).floor().clamp(0.0, w),
        (centre[0] + margin).ceil().clamp(0.0, w),
    );
    let (j0, j1) = (
        (centre[1] - margin).floor().clamp(0.0, h),
        (centre[1] + margin).ceil().clamp(0.0, h),
    );
    let (nw, nh) = ((i1 - i0) as usize, (j1 - j0) as usize);
    if nw == 0 || nh == 0 {
        return None;
    }
    // Radiance at the pixel corners, row by row.
    let corners: Vec<f64> = (0..=nh)
        .flat_map(|j| (0..=nw).map(move |i| (i0 + i as f64 - centre[0], j0 + j as f64 - centre[1])))
        .map(|(x, y)| sample(x, y))
        .collect();
    let class = |v: f64| {
        if v.is_nan() {
            0
        } else if v > 0.0 {
            1
        } else {
            2
        }
    };
    let (mut sw, mut su, mut sv) = (0.0, 0.0, 0.0);
    for j in 0..nh {
        for i in 0..nw {
            let c = [
                corners[j * (nw + 1) + i],
                corners[j * (nw + 1) + i + 1],
                corners[(j + 1) * (nw + 1) + i],
                corners[(j + 1) * (nw + 1) + i + 1],
            ];
            let (x0, y0) = (i0 + i as f64 - centre[0], j0 + j as f64 - centre[1]);
            let mean = if c.iter().all(|&v| class(v) == class(c[0])) {
                if class(c[0]) == 0 {
                    continue;
                }
                sample(x0 + 0.5, y0 + 0.5)
            } else {
                let mut sum = 0.0;
                for a in 0..SUPER {
                    for b in 0..SUPER {
                        let v = sample(
                            x0 + (a as f64 + 0.5) / SUPER as f64,
                            y0 + (b as f64 + 0.5) / SUPER as f64,
                        );
                        if v.is_finite() {
                            sum += v;
                        }
                    }
                }
                sum / (SUPER * SUPER) as f64
            };
            let mean = if mean.is_finite() { mean } else { 0.0 };
            let w = mean.powi(power);
            sw += w;
            su += w * (x0 + 0.5);
            sv += w * (y0 + 0.5);
        }
    }
    (sw > 0.0).then(|| [su / sw, sv / sw])
}

/// A phase-corrected CoB or IWC (see the module docs).
#[derive(Debug, Clone, Copy)]
pub struct PhaseCorrected {
    /// 1: CoB, 2: IWC.
    power: i32,
    /// The law assumed.
    photometry: Photometry,
}

impl PhaseCorrected {
    /// The corrected centroid with weights `Iᵖ` (`power` 1: CoB, 2: IWC) assuming `photometry`.
    pub fn new(power: i32, photometry: Photometry) -> Self {
        Self { power, photometry }
    }
}

/// Geometric least-squares circle through `points` (Gauss–Newton from `start = (cx, cy, r)`).
fn fit_circle(points: &[(f64, f64)], start: [f64; 3]) -> Option<[f64; 3]> {
    let [mut cx, mut cy, mut r] = start;
    for _ in 0..50 {
        // Normal equations of the residuals |p − c| − r.
        let mut a = [[0.0; 3]; 3];
        let mut b = [0.0; 3];
        for &(x, y) in points {
            let (dx, dy) = (x - cx, y - cy);
            let dist = dx.hypot(dy);
            if dist <= 0.0 {
                continue;
            }
            let j = [-dx / dist, -dy / dist, -1.0];
            let res = dist - r;
            for p in 0..3 {
                b[p] -= j[p] * res;
                for q in 0..3 {
                    a[p][q] += j[p] * j[q];
                }
            }
        }
        let step = solve3(a, b)?;
        cx += step[0];
        cy += step[1];
        r += step[2];
        if step.iter().all(|s| s.abs() < 1e-10) {
            break;
        }
    }
    (cx.is_finite() && cy.is_finite() && r.is_finite() && r > 0.0).then_some([cx, cy, r])
}

/// Solves the 3×3 system `a·x = b` by Cramer's rule; `None` when singular.
fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let det = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(&a);
    if d.abs() < 1e-300 || !d.is_finite() {
        return None;
    }
    let mut x = [0.0; 3];
    for (k, xk) in x.iter_mut().enumerate() {
        let mut m = a;
        for row in 0..3 {
            m[row][k] = b[row];
        }
        *xk = det(&m) / d;
    }
    Some(x)
}

/// Half the extent of the body's pixels across the Sun's image direction: the apparent radius
/// of a sphere whose lit part spans it (exact below 90° phase, short of it beyond).
fn extent_radius(image: &Image, sun: [f64; 2]) -> Result<f64, Refusal> {
    let facts = super::shared::facts(image);
    let mask = facts.body_mask()?;
    let (ax, ay) = (-sun[1], sun[0]);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (k, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
        let (x, y) = (
            (k % image.width) as f64 + 0.5,
            (k / image.width) as f64 + 0.5,
        );
        let t = x * ax + y * ay;
        lo = lo.min(t);
        hi = hi.max(t);
    }
    if hi < lo {
        return Err(Refusal::Blank);
    }
    Ok(0.5 * (hi - lo + 1.0))
}

/// The apparent radius of a sphere-like body: a geometric circle fit to EF's lit-limb points;
/// where that fit fails or runs away (a short, irregular arc: larger than 1.5 times half the
/// body's extent across the Sun direction), that half extent instead.
pub fn limb_radius(image: &Image, ctx: &Context) -> Result<f64, Refusal> {
    let sun = ctx.lighting.map_or([1.0, 0.0], |l| l.image_direction());
    let extent = extent_radius(image, sun)?;
    let fitted = Ef::new(Fit::Geometric)
        .fit(image, ctx)
        .ok()
        .and_then(|(ellipse, points)| {
            let xy: Vec<(f64, f64)> = points.iter().map(|p| (p.x, p.y)).collect();
            let start = [ellipse.cx, ellipse.cy, 0.5 * (ellipse.a + ellipse.b)];
            fit_circle(&xy, start)
        })
        .map(|c| c[2])
        .filter(|&r| r <= 1.5 * extent);
    Ok(fitted.unwrap_or(extent))
}

impl Method for PhaseCorrected {
    fn name(&self) -> &'static str {
        match (self.power, self.photometry) {
            (1, Photometry::Lambert) => "cob-pc",
            (1, Photometry::LommelSeeliger) => "cob-pc-ls",
            (_, Photometry::Lambert) => "iwc-pc",
            (_, Photometry::LommelSeeliger) => "iwc-pc-ls",
        }
    }

    fn estimate(&self, image: &Image, ctx: &Context) -> Result<Estimate, Refusal> {
        let lighting = ctx.lighting.ok_or(Refusal::MissingLighting)?;
        let centroid = weighted_centroid(image, Background::Measured, self.power)?;
        let radius = limb_radius(image, ctx)?;
        let rho = ctx
            .f_px
            .filter(|f| *f > 0.0)
            .map_or(0.0, |f| (radius / f).atan());
        let k = sphere_offset(self.photometry, self.power, lighting.phase_rad(), rho)
            .ok_or(Refusal::Unlit)?;
        let [du, dv] = lighting.image_direction();
        // The continuous offset places the model sphere; its pixel image gives the offset the
        // pixel grid sees.
        let start = [centroid.u - k * radius * du, centroid.v - k * radius * dv];
        let f = ctx.f_px.filter(|f| *f > 0.0);
        let frame = [image.width, image.height];
        let [ou, ov] = pixel_offset(
            self.photometry,
            self.power,
            &lighting,
            radius,
            f,
            start,
            frame,
        )
        .ok_or(Refusal::Unlit)?;
        Ok(Estimate {
            u: centroid.u - ou,
            v: centroid.v - ov,
            radius_px: Some(radius),
            background: centroid.background,
            range: None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn cob_closed(a: f64) -> f64 {
        (3.0 * PI / 16.0) * a.sin() * (1.0 + a.cos()) / (a.sin() + (PI - a) * a.cos())
    }
    fn iwc_closed(a: f64) -> f64 {
        16.0 * ((PI - a) * (2.0 * a).sin() + 1.0 - (2.0 * a).cos())
            / (15.0 * PI * (1.0 + a.cos()).powi(2))
    }

    #[test]
    fn distant_observer_matches_the_closed_forms() {
        for deg in (0..=150).step_by(5) {
            let a = (deg as f64).to_radians();
            let cob = sphere_offset(Photometry::Lambert, 1, a, 0.0).unwrap();
            let iwc = sphere_offset(Photometry::Lambert, 2, a, 0.0).unwrap();
            assert!(
                (cob - cob_closed(a)).abs() < 1e-7,
                "{deg}: {cob} vs {}",
                cob_closed(a)
            );
            assert!(
                (iwc - iwc_closed(a)).abs() < 1e-7,
                "{deg}: {iwc} vs {}",
                iwc_closed(a)
            );
        }
    }

    #[test]
    fn perspective_changes_the_offset_by_a_few_per_cent() {
        // The paper study's framing: 14.32 radii.
        let rho = (1.0f64 / 14.32).asin();
        let change = |deg: f64| {
            let a = deg.to_radians();
            sphere_offset(Photometry::Lambert, 1, a, rho).unwrap()
                / sphere_offset(Photometry::Lambert, 1, a, 0.0).unwrap()
                - 1.0
        };
        // Measured: −5.6 % at 30°, +2.6 % at 150°.
        assert!(
            change(30.0) < -0.03 && change(30.0) > -0.1,
            "{}",
            change(30.0)
        );
        assert!(
            change(150.0) > 0.02 && change(150.0) < 0.05,
            "{}",
            change(150.0)
        );
        let a = 90f64.to_radians();
        let near = sphere_offset(Photometry::Lambert, 1, a, rho).unwrap();
        // Lommel–Seeliger is brighter at the limb: a smaller offset than Lambert's.
        let ls = sphere_offset(Photometry::LommelSeeliger, 1, a, rho).unwrap();
        assert!(ls > 0.0 && ls < near, "{ls} vs {near}");
        assert!(
            sphere_offset(Photometry::Lambert, 1, 0.0, rho)
                .unwrap()
                .abs()
                < 1e-12
        );
    }

    #[test]
    fn the_pixel_image_gives_the_continuous_cob_offset() {
        use crate::lighting::Lighting;
        let (r, f) = (150.0f64, 150.0 * 14.28);
        for (phase, az) in [(30.0, 0.0), (90.0, 120.0), (120.0, 250.0)] {
            let l = Lighting::new(phase, az);
            let k = sphere_offset(Photometry::Lambert, 1, l.phase_rad(), (r / f).atan()).unwrap();
            let [du, dv] = pixel_offset(
                Photometry::Lambert,
                1,
                &l,
                r,
                Some(f),
                [200.3, 190.7],
                [400, 400],
            )
            .unwrap();
            let [eu, ev] = l.image_direction();
            let miss = (du - k * r * eu).hypot(dv - k * r * ev);
            assert!(miss < 2e-3, "{phase}: {miss} px");
        }
    }

    #[test]
    fn circle_fit_recovers_a_circle() {
        let pts: Vec<(f64, f64)> = (0..40)
            .map(|k| {
                let t = k as f64 * 0.07;
                (10.5 + 30.25 * t.cos(), -3.0 + 30.25 * t.sin())
            })
            .collect();
        let c = fit_circle(&pts, [12.0, -1.0, 28.0]).unwrap();
        assert!((c[0] - 10.5).abs() < 1e-9 && (c[1] + 3.0).abs() < 1e-9);
        assert!((c[2] - 30.25).abs() < 1e-9);
    }
}
