//! Closed-form test scenes: an irregular, lumpy body made of overlapping Lambertian ellipsoids,
//! seen orthographically (no shadows between lobes). For benchmarks and tests that need an
//! asteroid-like image without the renderer.

use crate::image_io::Image;
use crate::lighting::Lighting;

/// One lobe: centre and semi-axes in pixels (image-plane `x` right, `y` down, `z` away from the
/// camera), rotated by `yaw` about the view axis then `pitch` about `x`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lobe {
    pub centre: [f64; 3],
    pub axes: [f64; 3],
    pub yaw: f64,
    pub pitch: f64,
}

impl Lobe {
    /// Rows of the rotation from the lobe's frame to the view frame.
    fn rotation(&self) -> [[f64; 3]; 3] {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        // R = Rz(yaw) · Rx(pitch)
        [
            [cy, -sy * cp, sy * sp],
            [sy, cy * cp, -cy * sp],
            [0.0, sp, cp],
        ]
    }
}

/// A lumpy asteroid-like body of overall size `radius` px centred near `(cu, cv)`: a large
/// elongated lobe, a second lobe (a "head"), and two bumps.
pub fn asteroid_lobes(cu: f64, cv: f64, radius: f64) -> Vec<Lobe> {
    let r = radius;
    vec![
        Lobe {
            centre: [cu, cv, 0.0],
            axes: [0.85 * r, 0.55 * r, 0.6 * r],
            yaw: 0.35,
            pitch: 0.2,
        },
        Lobe {
            centre: [cu + 0.55 * r, cv - 0.25 * r, 0.05 * r],
            axes: [0.45 * r, 0.4 * r, 0.42 * r],
            yaw: -0.4,
            pitch: 0.0,
        },
        Lobe {
            centre: [cu - 0.5 * r, cv + 0.2 * r, -0.1 * r],
            axes: [0.35 * r, 0.3 * r, 0.3 * r],
            yaw: 0.9,
            pitch: 0.5,
        },
        Lobe {
            centre: [cu + 0.1 * r, cv + 0.42 * r, -0.15 * r],
            axes: [0.25 * r, 0.18 * r, 0.22 * r],
            yaw: 0.1,
            pitch: -0.3,
        },
    ]
}

/// Renders the union of `lobes` with Lambert shading `max(0, n·s)` (peak ≤ 1), each pixel the mean
/// of `supersample²` orthographic rays.
pub fn render_lobes(
    width: usize,
    height: usize,
    lobes: &[Lobe],
    lighting: &Lighting,
    supersample: usize,
) -> Image {
    let sun = lighting.sun_camera();
    let rots: Vec<[[f64; 3]; 3]> = lobes.iter().map(Lobe::rotation).collect();
    let n = supersample.max(1);
    Image::from_fn(width, height, |i, j| {
        let mut acc = 0.0;
        for sj in 0..n {
            for si in 0..n {
                let x = i as f64 + (si as f64 + 0.5) / n as f64;
                let y = j as f64 + (sj as f64 + 0.5) / n as f64;
                acc += shade(x, y, lobes, &rots, &sun);
            }
        }
        (acc / (n * n) as f64) as f32
    })
}

/// Lambert shading of the nearest lobe surface on the ray through `(x, y)` along `+z`.
fn shade(x: f64, y: f64, lobes: &[Lobe], rots: &[[[f64; 3]; 3]], sun: &[f64; 3]) -> f64 {
    let mut best: Option<(f64, [f64; 3])> = None;
    for (lobe, r) in lobes.iter().zip(rots) {
        // Ray o + t·d in the lobe's frame (Rᵀ), scaled to the unit sphere.
        let o = [x - lobe.centre[0], y - lobe.centre[1], -lobe.centre[2]];
        let mut po = [0.0; 3];
        let mut pd = [0.0; 3];
        for k in 0..3 {
            po[k] = (r[0][k] * o[0] + r[1][k] * o[1] + r[2][k] * o[2]) / lobe.axes[k];
            pd[k] = r[2][k] / lobe.axes[k];
        }
        let a = pd.iter().map(|v| v * v).sum::<f64>();
        let b = 2.0 * (0..3).map(|k| po[k] * pd[k]).sum::<f64>();
        let c = po.iter().map(|v| v * v).sum::<f64>() - 1.0;
        let disc = b * b - 4.0 * a * c;
        if disc < 0.0 {
            continue;
        }
        let t = (-b - disc.sqrt()) / (2.0 * a);
        if best.is_some_and(|(bt, _)| bt <= t) {
            continue;
        }
        // Normal: gradient of the implicit function, q / axes², rotated back (R).
        let q: Vec<f64> = (0..3).map(|k| (po[k] + t * pd[k]) / lobe.axes[k]).collect();
        let mut nrm = [0.0; 3];
        for (row, out) in r.iter().zip(nrm.iter_mut()) {
            *out = (0..3).map(|k| row[k] * q[k]).sum();
        }
        let len = nrm.iter().map(|v| v * v).sum::<f64>().sqrt();
        best = Some((t, nrm.map(|v| v / len)));
    }
    best.map_or(0.0, |(_, nrm)| {
        (nrm[0] * sun[0] + nrm[1] * sun[1] + nrm[2] * sun[2]).max(0.0)
    })
}

/// `img` as an 8-bit (or other) sensor would give it: scaled so that its brightest pixel is
/// `full_scale` DN, and every pixel rounded to a whole DN.
pub fn quantise(img: &Image, full_scale: f32) -> Image {
    let (_, max) = img.min_max();
    img.map(|x| (x / max * full_scale).round())
}

/// Deterministic uniform samples in (0, 1) from `seed`: a 64-bit linear congruential generator
/// (Knuth's MMIX constants), its top 53 bits centred in their interval, so that the same seed
/// gives a test the same noise on every machine.
pub fn uniform(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
}

/// Deterministic standard normal samples from `seed`: Box–Muller on two [`uniform`] samples
/// for each.
pub fn gaussian(seed: u64) -> impl FnMut() -> f64 {
    let mut uniform = uniform(seed);
    move || {
        let (u1, u2) = (uniform(), uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_single_lobe_sphere_matches_the_closed_form_sphere() {
        let lobe = Lobe {
            centre: [32.0, 30.0, 0.0],
            axes: [20.0; 3],
            yaw: 0.3,
            pitch: 0.7,
        };
        let l = Lighting::new(50.0, 120.0);
        let a = render_lobes(64, 64, &[lobe], &l, 1);
        for (j, i) in [(30, 32), (20, 25), (40, 38), (30, 48)] {
            let (x, y) = (
                (i as f64 + 0.5 - 32.0) / 20.0,
                (j as f64 + 0.5 - 30.0) / 20.0,
            );
            let expect = crate::sphere::lambert_unit(x, y, &l.sun_camera()).unwrap_or(0.0);
            assert!(
                (a.get(i, j) as f64 - expect).abs() < 1e-6,
                "({i},{j}) {} vs {expect}",
                a.get(i, j)
            );
        }
    }
}
