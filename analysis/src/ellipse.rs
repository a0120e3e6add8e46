//! Least-squares ellipse fitting.
//!
//! * Algebraic ([`fit_ellipse`]): the numerically stable direct method of Halíř & Flusser (1998),
//!   "Numerically stable direct least squares fitting of ellipses", on centred and scaled points:
//!   minimises `Σ F(xᵢ)²` for the conic `F = A x² + B xy + C y² + D x + E y + F` under
//!   `4AC − B² = 1`. Closed form, but the algebraic distance weights points unevenly around the
//!   ellipse (it is biased toward smaller ellipses on partial arcs).
//! * Geometric ([`refine_geometric`]): minimises the sum of squared orthogonal distances
//!   `Σ dᵢ²`, `dᵢ = n(tᵢ)·(xᵢ − X(tᵢ))`, over `p = (cx, cy, a, b, φ)`, where
//!   `X(t) = c + R(φ)·(a cos t, b sin t)` and `X(tᵢ)` is the point of the ellipse closest to
//!   `xᵢ` (its foot point, found by Eberly's robust bisection, "Distance from a point to an
//!   ellipse", 2011) with outward unit normal `n(tᵢ)`. Since `xᵢ − X(tᵢ)` is along `n(tᵢ)` and
//!   `∂X/∂t ⟂ n`, `∂dᵢ/∂p = −n(tᵢ)·∂X/∂p` at fixed `tᵢ` (Ahn, Rauh & Warnecke 2001).
//!   Levenberg–Marquardt steps `(JᵀJ + λ·diag JᵀJ) δ = −Jᵀd`, accepted only when the sum of
//!   squares falls, from the algebraic fit: the result is never worse than its start.

use crate::error::Refusal;

/// An ellipse: centre, semi-axes (`a ≥ b`) and the angle of the major axis from `+x` (radians).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipse {
    pub cx: f64,
    pub cy: f64,
    pub a: f64,
    pub b: f64,
    pub angle: f64,
}

impl Ellipse {
    /// Points on the ellipse at parameter `t`.
    pub fn point(&self, t: f64) -> (f64, f64) {
        let (s, c) = self.angle.sin_cos();
        let (x, y) = (self.a * t.cos(), self.b * t.sin());
        (self.cx + c * x - s * y, self.cy + s * x + c * y)
    }
}

/// Fits the conic `A x² + B xy + C y² + D x + E y + F = 0` under the ellipse constraint
/// `4AC − B² = 1` to at least 6 points, and returns it in geometric form.
pub fn fit_ellipse(points: &[(f64, f64)]) -> Result<Ellipse, Refusal> {
    if points.len() < 6 {
        return Err(Refusal::NotAnEllipse);
    }
    // Centre and scale the points: the scatter matrices are then well conditioned.
    let n = points.len() as f64;
    let (mx, my) = points
        .iter()
        .fold((0.0, 0.0), |(sx, sy), &(x, y)| (sx + x / n, sy + y / n));
    let scale = (points
        .iter()
        .map(|&(x, y)| (x - mx).powi(2) + (y - my).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    if !(scale > 0.0 && scale.is_finite()) {
        return Err(Refusal::NotAnEllipse);
    }
    // S1 = D1ᵀD1, S2 = D1ᵀD2, S3 = D2ᵀD2 with D1 = [x², xy, y²], D2 = [x, y, 1].
    let (mut s1, mut s2, mut s3) = ([[0.0; 3]; 3], [[0.0; 3]; 3], [[0.0; 3]; 3]);
    for &(x, y) in points {
        let (x, y) = ((x - mx) / scale, (y - my) / scale);
        let d1 = [x * x, x * y, y * y];
        let d2 = [x, y, 1.0];
        for r in 0..3 {
            for c in 0..3 {
                s1[r][c] += d1[r] * d1[c];
                s2[r][c] += d1[r] * d2[c];
                s3[r][c] += d2[r] * d2[c];
            }
        }
    }
    let s3_inv = invert3(&s3).ok_or(Refusal::NotAnEllipse)?;
    // T = −S3⁻¹ S2ᵀ; M = S1 + S2 T; M ← C1⁻¹ M with C1⁻¹ = [[0, 0, ½], [0, −1, 0], [½, 0, 0]].
    let t = neg(&mul(&s3_inv, &transpose(&s2)));
    let m = add(&s1, &mul(&s2, &t));
    let m = [
        [m[2][0] / 2.0, m[2][1] / 2.0, m[2][2] / 2.0],
        [-m[1][0], -m[1][1], -m[1][2]],
        [m[0][0] / 2.0, m[0][1] / 2.0, m[0][2] / 2.0],
    ];
    // The eigenvector with 4 a0 a2 − a1² > 0 (there is exactly one for an ellipse-like set).
    let mut best: Option<([f64; 3], f64)> = None;
    for lambda in real_eigenvalues(&m) {
        let Some(v) = eigenvector(&m, lambda) else {
            continue;
        };
        let cond = 4.0 * v[0] * v[2] - v[1] * v[1];
        if cond > 0.0 && best.is_none_or(|(_, c)| cond > c) {
            best = Some((v, cond));
        }
    }
    let (a1, _) = best.ok_or(Refusal::NotAnEllipse)?;
    let a2 = [
        t[0][0] * a1[0] + t[0][1] * a1[1] + t[0][2] * a1[2],
        t[1][0] * a1[0] + t[1][1] * a1[1] + t[1][2] * a1[2],
        t[2][0] * a1[0] + t[2][1] * a1[1] + t[2][2] * a1[2],
    ];
    let mut e = conic_to_ellipse([a1[0], a1[1], a1[2], a2[0], a2[1], a2[2]])?;
    e.cx = mx + scale * e.cx;
    e.cy = my + scale * e.cy;
    e.a *= scale;
    e.b *= scale;
    Ok(e)
}

/// Geometric parameters of the conic `[A, B, C, D, E, F]`.
pub fn conic_to_ellipse(p: [f64; 6]) -> Result<Ellipse, Refusal> {
    let [a, b, c, d, e, f] = p;
    let disc = b * b - 4.0 * a * c;
    if disc >= 0.0 {
        return Err(Refusal::NotAnEllipse);
    }
    let cx = (2.0 * c * d - b * e) / disc;
    let cy = (2.0 * a * e - b * d) / disc;
    // Value at the centre: the conic is (p − c)ᵀ Q (p − c) = −f0 with Q = [[a, b/2], [b/2, c]].
    let f0 = f + (d * cx + e * cy) / 2.0;
    let mean = (a + c) / 2.0;
    let half = (((a - c) / 2.0).powi(2) + (b / 2.0).powi(2)).sqrt();
    let (l1, l2) = (mean - half, mean + half); // l1 ≤ l2: l1 belongs to the major axis
    let (sa, sb) = (-f0 / l1, -f0 / l2);
    if !(sa > 0.0 && sb > 0.0) {
        return Err(Refusal::NotAnEllipse);
    }
    // Eigenvector of Q for l1: (b/2, l1 − a) or (l1 − c, b/2).
    let (vx, vy) = if (l1 - a).abs() > (l1 - c).abs() {
        (b / 2.0, l1 - a)
    } else {
        (l1 - c, b / 2.0)
    };
    let angle = if vx == 0.0 && vy == 0.0 {
        0.0
    } else {
        vy.atan2(vx)
    };
    Ok(Ellipse {
        cx,
        cy,
        a: sa.sqrt(),
        b: sb.sqrt(),
        angle,
    })
}

/// The point of the ellipse closest to `(x, y)`: its parameter `t` (`X(t)` as in
/// [`Ellipse::point`]), and the signed orthogonal distance (positive outside).
pub fn foot_point(e: &Ellipse, x: f64, y: f64) -> (f64, f64) {
    let (s, c) = e.angle.sin_cos();
    let (dx, dy) = (x - e.cx, y - e.cy);
    // The point in the ellipse's own axes.
    let (p, q) = (c * dx + s * dy, -s * dx + c * dy);
    // Eberly's method wants the first quadrant and the larger semi-axis first.
    let (fp, fq) = if e.a >= e.b {
        closest_first_quadrant(e.a, e.b, p.abs(), q.abs())
    } else {
        let (fq, fp) = closest_first_quadrant(e.b, e.a, q.abs(), p.abs());
        (fp, fq)
    };
    let (fp, fq) = (fp.copysign(p), fq.copysign(q));
    let t = (fq / e.b).atan2(fp / e.a);
    let outside = (p / e.a).powi(2) + (q / e.b).powi(2) > 1.0;
    let d = (p - fp).hypot(q - fq);
    (t, if outside { d } else { -d })
}

/// Closest point to `(y0, y1)` (both ≥ 0) on the ellipse with semi-axes `e0 ≥ e1 > 0` along the
/// axes (Eberly 2011, robust bisection for the root of the normal-line condition).
fn closest_first_quadrant(e0: f64, e1: f64, y0: f64, y1: f64) -> (f64, f64) {
    if y1 > 0.0 {
        if y0 > 0.0 {
            let (z0, z1) = (y0 / e0, y1 / e1);
            let g = z0 * z0 + z1 * z1 - 1.0;
            if g == 0.0 {
                return (y0, y1);
            }
            let r0 = (e0 / e1).powi(2);
            let n0 = r0 * z0;
            let (mut s0, mut s1) = (z1 - 1.0, if g < 0.0 { 0.0 } else { n0.hypot(z1) - 1.0 });
            let mut sm = 0.0;
            for _ in 0..160 {
                sm = 0.5 * (s0 + s1);
                if sm == s0 || sm == s1 {
                    break;
                }
                let (r_0, r_1) = (n0 / (sm + r0), z1 / (sm + 1.0));
                let g = r_0 * r_0 + r_1 * r_1 - 1.0;
                if g > 0.0 {
                    s0 = sm;
                } else if g < 0.0 {
                    s1 = sm;
                } else {
                    break;
                }
            }
            (r0 * y0 / (sm + r0), y1 / (sm + 1.0))
        } else {
            (0.0, e1)
        }
    } else {
        let (numer, denom) = (e0 * y0, e0 * e0 - e1 * e1);
        if numer < denom {
            let x = numer / denom;
            (e0 * x, e1 * (1.0 - x * x).max(0.0).sqrt())
        } else {
            (e0, 0.0)
        }
    }
}

/// Sum of squared orthogonal distances of `points` to `e`.
pub fn geometric_cost(e: &Ellipse, points: &[(f64, f64)]) -> f64 {
    points
        .iter()
        .map(|&(x, y)| foot_point(e, x, y).1.powi(2))
        .sum()
}

/// Iterations of the Levenberg–Marquardt refinement, at most.
const LM_ITERATIONS: usize = 100;

/// The geometric (orthogonal-distance) least-squares ellipse through `points`, refined by
/// Levenberg–Marquardt from `start` (usually [`fit_ellipse`]'s answer); see the module doc.
/// Steps are taken only when they lower [`geometric_cost`], so the result is never worse than
/// `start`. The result has `a ≥ b` and `angle` in `(−π/2, π/2]`.
pub fn refine_geometric(points: &[(f64, f64)], start: &Ellipse) -> Result<Ellipse, Refusal> {
    if points.len() < 6 {
        return Err(Refusal::NotAnEllipse);
    }
    let valid = |e: &Ellipse| {
        e.a > 0.0
            && e.b > 0.0
            && [e.cx, e.cy, e.a, e.b, e.angle]
                .iter()
                .all(|x| x.is_finite())
    };
    if !valid(start) {
        return Err(Refusal::NotAnEllipse);
    }
    let mut e = *start;
    let mut cost = geometric_cost(&e, points);
    let mut lambda = 1e-3;
    for _ in 0..LM_ITERATIONS {
        // Normal equations of the linearised residuals.
        let (mut jtj, mut jtr) = ([[0.0f64; 5]; 5], [0.0f64; 5]);
        let (sf, cf) = e.angle.sin_cos();
        for &(x, y) in points {
            let (t, d) = foot_point(&e, x, y);
            let (st, ct) = t.sin_cos();
            // Outward unit normal at the foot point: the gradient (cos t / a, sin t / b), rotated.
            let (gp, gq) = (ct / e.a, st / e.b);
            let gn = gp.hypot(gq);
            let (gp, gq) = (gp / gn, gq / gn);
            let (nx, ny) = (cf * gp - sf * gq, sf * gp + cf * gq);
            let j = [
                -nx,
                -ny,
                -(nx * cf + ny * sf) * ct,
                -(-nx * sf + ny * cf) * st,
                -(nx * (-sf * e.a * ct - cf * e.b * st) + ny * (cf * e.a * ct - sf * e.b * st)),
            ];
            for r in 0..5 {
                for c in 0..5 {
                    jtj[r][c] += j[r] * j[c];
                }
                jtr[r] += j[r] * d;
            }
        }
        let max_diag = (0..5).map(|k| jtj[k][k]).fold(0.0, f64::max);
        let mut accepted = None;
        for _ in 0..12 {
            let mut a = jtj;
            for (k, row) in a.iter_mut().enumerate() {
                row[k] += lambda * (row[k] + 1e-9 * max_diag);
            }
            let step = solve_spd5(a, jtr.map(|g| -g));
            let trial = Ellipse {
                cx: e.cx + step[0],
                cy: e.cy + step[1],
                a: e.a + step[2],
                b: e.b + step[3],
                angle: e.angle + step[4],
            };
            let trial_cost = if valid(&trial) {
                geometric_cost(&trial, points)
            } else {
                f64::INFINITY
            };
            if trial_cost < cost {
                accepted = Some((trial, trial_cost));
                lambda = (lambda * 0.1).max(1e-12);
                break;
            }
            lambda *= 10.0;
        }
        let Some((trial, trial_cost)) = accepted else {
            break; // no step lowers the cost: a minimum
        };
        let gain = cost - trial_cost;
        e = trial;
        cost = trial_cost;
        if gain <= 1e-13 * cost.max(1e-300) || cost == 0.0 {
            break;
        }
    }
    Ok(normalised(e))
}

/// The same ellipse with `a ≥ b` and `angle` in `(−π/2, π/2]`.
fn normalised(mut e: Ellipse) -> Ellipse {
    use std::f64::consts::{FRAC_PI_2, PI};
    if e.a < e.b {
        std::mem::swap(&mut e.a, &mut e.b);
        e.angle += FRAC_PI_2;
    }
    e.angle = e.angle.rem_euclid(PI);
    if e.angle > FRAC_PI_2 {
        e.angle -= PI;
    }
    e
}

/// Solves `A x = b` for symmetric positive semi-definite `A` by elimination, dropping the
/// directions whose pivot vanishes (a circle's orientation, say).
#[allow(clippy::needless_range_loop)]
fn solve_spd5(mut a: [[f64; 5]; 5], mut b: [f64; 5]) -> [f64; 5] {
    let scale = (0..5).map(|k| a[k][k]).fold(0.0, f64::max);
    let mut active = [true; 5];
    for k in 0..5 {
        if a[k][k].is_nan() || a[k][k] <= 1e-13 * scale {
            active[k] = false;
            continue;
        }
        for r in k + 1..5 {
            let f = a[r][k] / a[k][k];
            for c in k..5 {
                a[r][c] -= f * a[k][c];
            }
            b[r] -= f * b[k];
        }
    }
    let mut x = [0.0; 5];
    for k in (0..5).rev() {
        if active[k] {
            let s: f64 = (k + 1..5).map(|c| a[k][c] * x[c]).sum();
            x[k] = (b[k] - s) / a[k][k];
        }
    }
    x
}

type M3 = [[f64; 3]; 3];

fn mul(a: &M3, b: &M3) -> M3 {
    let mut out = [[0.0; 3]; 3];
    for r in 0..3 {
        for c in 0..3 {
            out[r][c] = (0..3).map(|k| a[r][k] * b[k][c]).sum();
        }
    }
    out
}

fn add(a: &M3, b: &M3) -> M3 {
    let mut out = *a;
    for r in 0..3 {
        for c in 0..3 {
            out[r][c] += b[r][c];
        }
    }
    out
}

fn neg(a: &M3) -> M3 {
    a.map(|row| row.map(|x| -x))
}

fn transpose(a: &M3) -> M3 {
    let mut out = [[0.0; 3]; 3];
    for r in 0..3 {
        for c in 0..3 {
            out[c][r] = a[r][c];
        }
    }
    out
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn det3(m: &M3) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

fn invert3(m: &M3) -> Option<M3> {
    let det = det3(m);
    let norm: f64 = m.iter().flatten().map(|x| x.abs()).sum();
    if det.abs() <= 1e-14 * norm.powi(3) {
        return None;
    }
    // Inverse = adjugate / det; the adjugate's columns are cross products of rows.
    let (c0, c1, c2) = (cross(m[1], m[2]), cross(m[2], m[0]), cross(m[0], m[1]));
    let mut inv = [[0.0; 3]; 3];
    for r in 0..3 {
        inv[r] = [c0[r] / det, c1[r] / det, c2[r] / det];
    }
    Some(inv)
}

/// Real roots of the characteristic polynomial `λ³ − tr λ² + c₁ λ − det = 0`.
fn real_eigenvalues(m: &M3) -> Vec<f64> {
    let tr = m[0][0] + m[1][1] + m[2][2];
    let c1 = m[0][0] * m[1][1] - m[0][1] * m[1][0] + m[0][0] * m[2][2] - m[0][2] * m[2][0]
        + m[1][1] * m[2][2]
        - m[1][2] * m[2][1];
    let det = det3(m);
    // Depressed cubic t³ + p t + q with λ = t + tr/3.
    let shift = tr / 3.0;
    let p = c1 - tr * tr / 3.0;
    let q = -2.0 * tr.powi(3) / 27.0 + tr * c1 / 3.0 - det;
    let disc = (q / 2.0).powi(2) + (p / 3.0).powi(3);
    let mut roots = if disc > 0.0 {
        let s = disc.sqrt();
        vec![(-q / 2.0 + s).cbrt() + (-q / 2.0 - s).cbrt() + shift]
    } else if p == 0.0 {
        vec![shift]
    } else {
        let r = (-p / 3.0).sqrt();
        let phi = (-q / (2.0 * r * r * r)).clamp(-1.0, 1.0).acos();
        (0..3)
            .map(|k| 2.0 * r * ((phi - 2.0 * std::f64::consts::PI * k as f64) / 3.0).cos() + shift)
            .collect()
    };
    // One Newton step on the full polynomial polishes each root.
    for l in &mut roots {
        let f = ((*l - tr) * *l + c1) * *l - det;
        let df = (3.0 * *l - 2.0 * tr) * *l + c1;
        if df != 0.0 {
            *l -= f / df;
        }
    }
    roots
}

/// A unit eigenvector of `m` for eigenvalue `lambda`: the largest cross product of two rows of
/// `m − λI`.
fn eigenvector(m: &M3, lambda: f64) -> Option<[f64; 3]> {
    let mut a = *m;
    for (k, row) in a.iter_mut().enumerate() {
        row[k] -= lambda;
    }
    let best = [cross(a[0], a[1]), cross(a[0], a[2]), cross(a[1], a[2])]
        .into_iter()
        .max_by(|x, y| norm2(x).total_cmp(&norm2(y)))?;
    let n = norm2(&best).sqrt();
    (n > 0.0 && n.is_finite()).then(|| best.map(|x| x / n))
}

fn norm2(v: &[f64; 3]) -> f64 {
    v.iter().map(|x| x * x).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::{gaussian, uniform};

    const TRUE: Ellipse = Ellipse {
        cx: 312.7,
        cy: -41.3,
        a: 80.0,
        b: 35.0,
        angle: 0.6,
    };

    fn close(e: &Ellipse, tol_c: f64, tol_ax: f64, tol_angle: f64) {
        assert!(
            (e.cx - TRUE.cx).abs() < tol_c && (e.cy - TRUE.cy).abs() < tol_c,
            "{e:?}"
        );
        assert!(
            (e.a - TRUE.a).abs() < tol_ax && (e.b - TRUE.b).abs() < tol_ax,
            "{e:?}"
        );
        let d = (e.angle - TRUE.angle).rem_euclid(std::f64::consts::PI);
        assert!(d.min(std::f64::consts::PI - d) < tol_angle, "{e:?}");
    }

    #[test]
    fn exact_points() {
        let pts: Vec<_> = (0..50).map(|k| TRUE.point(k as f64 * 0.1257)).collect();
        close(&fit_ellipse(&pts).unwrap(), 1e-6, 1e-6, 1e-8);
    }

    #[test]
    fn noisy_points_and_partial_arcs() {
        // Deterministic Gaussian noise (Box–Muller on a LCG), σ = 0.5 px.
        let mut uniform = uniform(7);
        for (arc, tol_c) in [
            (2.0 * std::f64::consts::PI, 0.15),
            (std::f64::consts::PI, 0.6),
        ] {
            let pts: Vec<_> = (0..400)
                .map(|k| {
                    let (x, y) = TRUE.point(arc * k as f64 / 400.0);
                    let (u1, u2) = (uniform(), uniform());
                    let r = (-2.0 * u1.ln()).sqrt() * 0.5;
                    let t = 2.0 * std::f64::consts::PI * u2;
                    (x + r * t.cos(), y + r * t.sin())
                })
                .collect();
            close(&fit_ellipse(&pts).unwrap(), tol_c, 2.0 * tol_c, 0.02);
        }
    }

    /// Points on `arc` radians of `e` displaced along the normal by `sigma`-Gaussian noise.
    fn noisy_arc(e: &Ellipse, arc: f64, n: usize, sigma: f64, seed: u64) -> Vec<(f64, f64)> {
        let mut g = gaussian(seed);
        (0..n)
            .map(|k| {
                let t = arc * (k as f64 + 0.5) / n as f64 - 0.5 * arc;
                let (x, y) = e.point(t);
                let (s, c) = e.angle.sin_cos();
                let (gp, gq) = (t.cos() / e.a, t.sin() / e.b);
                let n = gp.hypot(gq);
                let (nx, ny) = ((c * gp - s * gq) / n, (s * gp + c * gq) / n);
                let d = sigma * g();
                (x + d * nx, y + d * ny)
            })
            .collect()
    }

    /// Distance to the ellipse by dense sampling (independent of the foot-point solver).
    fn sampled_distance(e: &Ellipse, x: f64, y: f64) -> f64 {
        let n = 20000;
        let coarse = (0..n)
            .map(|k| {
                let t = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
                let (px, py) = e.point(t);
                ((px - x).hypot(py - y), t)
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap();
        // Refine around the best sample.
        let h = 2.0 * std::f64::consts::PI / n as f64;
        (0..2001)
            .map(|k| {
                let (px, py) = e.point(coarse.1 + h * (k as f64 / 1000.0 - 1.0));
                (px - x).hypot(py - y)
            })
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn foot_points_match_dense_sampling() {
        let mut g = gaussian(3);
        for e in [
            TRUE,
            Ellipse {
                a: 30.0,
                b: 30.0,
                ..TRUE
            },
            Ellipse {
                a: 20.0,
                b: 60.0,
                ..TRUE
            },
        ] {
            for _ in 0..200 {
                let (x, y) = (e.cx + 90.0 * g(), e.cy + 90.0 * g());
                let (t, d) = foot_point(&e, x, y);
                let (fx, fy) = e.point(t);
                let want = sampled_distance(&e, x, y);
                assert!(
                    (d.abs() - want).abs() < 1e-6,
                    "{e:?} ({x}, {y}): {d} vs {want}"
                );
                assert!(((fx - x).hypot(fy - y) - want).abs() < 1e-6);
                let p = ((x - e.cx) * e.angle.cos() + (y - e.cy) * e.angle.sin()) / e.a;
                let q = (-(x - e.cx) * e.angle.sin() + (y - e.cy) * e.angle.cos()) / e.b;
                assert_eq!(d > 0.0, p * p + q * q > 1.0);
            }
        }
        // Points on the axes and at the centre.
        for (x, y) in [
            (TRUE.cx, TRUE.cy),
            TRUE.point(0.0),
            TRUE.point(std::f64::consts::FRAC_PI_2),
        ] {
            let (_, d) = foot_point(&TRUE, x, y);
            assert!(
                (d.abs() - sampled_distance(&TRUE, x, y)).abs() < 1e-4,
                "{x} {y} {d}"
            );
        }
    }

    #[test]
    fn geometric_fit_of_exact_points_from_a_poor_start() {
        // A half arc, as EF sees at high phase, and a start 3 px and 10 % off.
        let pts: Vec<_> = (0..120)
            .map(|k| TRUE.point(-1.2 + k as f64 * 0.026))
            .collect();
        let start = Ellipse {
            cx: TRUE.cx + 3.0,
            cy: TRUE.cy - 2.0,
            a: TRUE.a * 1.1,
            b: TRUE.b * 0.9,
            angle: TRUE.angle + 0.15,
        };
        let e = refine_geometric(&pts, &start).unwrap();
        close(&e, 0.01, 0.01, 1e-4);
        assert!(geometric_cost(&e, &pts) < 1e-8);
        // From the algebraic fit, and for a circle (whose orientation is free).
        close(
            &refine_geometric(&pts, &fit_ellipse(&pts).unwrap()).unwrap(),
            1e-6,
            1e-6,
            1e-8,
        );
        let circle = Ellipse {
            a: 50.0,
            b: 50.0,
            angle: 0.0,
            ..TRUE
        };
        let pts: Vec<_> = (0..60).map(|k| circle.point(k as f64 * 0.05)).collect();
        let start = Ellipse {
            cx: circle.cx + 1.0,
            a: 48.0,
            b: 47.0,
            ..circle
        };
        let e = refine_geometric(&pts, &start).unwrap();
        assert!(
            (e.cx - circle.cx).abs() < 0.01 && (e.cy - circle.cy).abs() < 0.01,
            "{e:?}"
        );
        assert!(
            (e.a - 50.0).abs() < 0.01 && (e.b - 50.0).abs() < 0.01,
            "{e:?}"
        );
    }

    #[test]
    fn geometric_fit_of_noisy_points_is_unbiased() {
        // σ = 0.5 px normal noise, 50 trials of 300 points, on the whole of the eccentric
        // ellipse and on half of a near-circle (EF's limb at high phase). The geometric fit's
        // mean centre and mean radius are within 0.15 px of the truth (on the half arc a single
        // trial's centre scatters by ≈ 0.46 px rms, so the 50-trial mean by ≈ 0.065 px); the
        // algebraic fit is pulled toward a smaller ellipse there (≈ 0.34 px off centre).
        let round = Ellipse {
            a: 100.0,
            b: 90.0,
            angle: 0.3,
            ..TRUE
        };
        for (truth, arc) in [(TRUE, std::f64::consts::TAU), (round, std::f64::consts::PI)] {
            let trials = 50;
            let (mut geo, mut alg) = ([0.0f64; 3], [0.0f64; 3]);
            let mut spread = 0.0f64;
            for seed in 0..trials {
                let pts = noisy_arc(&truth, arc, 300, 0.5, 100 + seed);
                let a = fit_ellipse(&pts).unwrap();
                let g = refine_geometric(&pts, &a).unwrap();
                spread += ((g.cx - truth.cx).powi(2) + (g.cy - truth.cy).powi(2)) / trials as f64;
                for (acc, e) in [(&mut geo, g), (&mut alg, a)] {
                    acc[0] += (e.cx - truth.cx) / trials as f64;
                    acc[1] += (e.cy - truth.cy) / trials as f64;
                    acc[2] += (0.5 * (e.a + e.b - truth.a - truth.b)) / trials as f64;
                }
            }
            println!(
                "arc {arc:.2}: mean centre/radius error geometric {geo:.4?}, algebraic \
                 {alg:.4?}; rms centre error a trial {:.3}",
                spread.sqrt()
            );
            assert!(geo[0].hypot(geo[1]) < 0.15, "{geo:?}");
            assert!(geo[2].abs() < 0.15, "{geo:?}");
            if arc < 6.0 {
                assert!(alg[2] < -0.15 && alg[0].hypot(alg[1]) > 0.15, "{alg:?}");
            }
        }
    }

    #[test]
    fn geometric_fit_is_never_worse_than_its_algebraic_start() {
        let mut wins = 0;
        for seed in 0..20 {
            let arc = [
                std::f64::consts::PI,
                1.5 * std::f64::consts::PI,
                std::f64::consts::TAU,
            ][seed as usize % 3];
            let pts = noisy_arc(&TRUE, arc, 150, 1.0, seed);
            let a = fit_ellipse(&pts).unwrap();
            let g = refine_geometric(&pts, &a).unwrap();
            // The sum of squared orthogonal distances, measured independently of the solver.
            let cost = |e: &Ellipse| -> f64 {
                pts.iter()
                    .map(|&(x, y)| sampled_distance(e, x, y).powi(2))
                    .sum()
            };
            let (ca, cg) = (cost(&a), cost(&g));
            assert!(cg <= ca * (1.0 + 1e-9), "seed {seed}: {cg} > {ca}");
            let err = |e: &Ellipse| (e.cx - TRUE.cx).hypot(e.cy - TRUE.cy);
            wins += (err(&g) <= err(&a)) as usize;
        }
        println!("geometric centre at least as close as algebraic in {wins}/20");
        assert!(wins >= 12, "{wins}");
    }

    #[test]
    fn circle_and_degenerate_input() {
        let pts: Vec<_> = (0..12)
            .map(|k| {
                let t = k as f64 * std::f64::consts::PI / 6.0;
                (10.0 + 5.0 * t.cos(), 20.0 + 5.0 * t.sin())
            })
            .collect();
        let e = fit_ellipse(&pts).unwrap();
        assert!((e.cx - 10.0).abs() < 1e-9 && (e.cy - 20.0).abs() < 1e-9);
        assert!((e.a - 5.0).abs() < 1e-9 && (e.b - 5.0).abs() < 1e-9);
        let line: Vec<_> = (0..10).map(|k| (k as f64, 2.0 * k as f64)).collect();
        assert!(fit_ellipse(&line).is_err());
        assert!(fit_ellipse(&pts[..5]).is_err());
    }
}
