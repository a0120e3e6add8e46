//! Least-squares ellipse fitting: the numerically stable direct method of Halíř & Flusser (1998),
//! "Numerically stable direct least squares fitting of ellipses", on centred and scaled points.

use crate::error::{AnalysisError, Result};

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
pub fn fit_ellipse(points: &[(f64, f64)]) -> Result<Ellipse> {
    if points.len() < 6 {
        return Err(AnalysisError::FitFailed(format!(
            "an ellipse needs at least 6 points, got {}",
            points.len()
        )));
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
        return Err(AnalysisError::FitFailed("the points coincide".into()));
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
    let s3_inv =
        invert3(&s3).ok_or_else(|| AnalysisError::FitFailed("points are collinear".into()))?;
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
    let (a1, _) = best.ok_or_else(|| AnalysisError::FitFailed("no elliptical solution".into()))?;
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
pub fn conic_to_ellipse(p: [f64; 6]) -> Result<Ellipse> {
    let [a, b, c, d, e, f] = p;
    let disc = b * b - 4.0 * a * c;
    if disc >= 0.0 {
        return Err(AnalysisError::FitFailed(
            "the conic is not an ellipse".into(),
        ));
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
        return Err(AnalysisError::FitFailed("imaginary ellipse".into()));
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
        let mut s = 7u64;
        let mut uniform = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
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
