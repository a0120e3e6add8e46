//! Exact images of analytic spheres, the reference the renderer is tested against.
//!
//! A sphere under a directional Sun, seen by a pinhole camera, has a closed-form radiance at
//! every image point (docs/conventions.md §3, single scattering): the ray through the point meets the
//! sphere at a known normal, and `L = E·f_r·μ0`. Each pixel's value is the mean over its area,
//! integrated here on a fine midpoint grid (much finer where the limb crosses the pixel), a
//! sampling scheme unrelated to the renderer's.
//!
//! This stays separate from `analysis::sphere` on purpose: this module is the renderer's test
//! oracle (any BRDF, a pinhole camera, area-integrated pixels), that one makes CLS's Lambertian
//! templates, and neither should change to suit the other.

use glam::DVec3;
use rayon::prelude::*;

use crate::brdf::BrdfSpec;
use crate::camera::Camera;

/// Single-scattering radiance `L = E·f_r·μ0` of a surface point, from the closed forms of
/// docs/conventions.md §3 (the principled and Hapke models are evaluated through their BRDFs).
pub fn single_scatter_radiance(
    brdf: &BrdfSpec,
    n: DVec3,
    to_sun: DVec3,
    to_viewer: DVec3,
    irradiance: f64,
) -> f64 {
    let mu0 = n.dot(to_sun).max(0.0);
    let mu = n.dot(to_viewer).max(0.0);
    if mu0 <= 0.0 || mu <= 0.0 {
        return 0.0;
    }
    let pi = std::f64::consts::PI;
    match *brdf {
        BrdfSpec::Lambert { albedo } => albedo / pi * irradiance * mu0,
        BrdfSpec::LommelSeeliger { albedo } => albedo * irradiance / (4.0 * pi) * mu0 / (mu0 + mu),
        BrdfSpec::Mcewen { albedo } => {
            let alpha = to_sun.dot(to_viewer).clamp(-1.0, 1.0).acos().to_degrees();
            let beta = (-alpha / 60.0).exp();
            albedo / pi * irradiance * ((1.0 - beta) * mu0 + 2.0 * beta * mu0 / (mu0 + mu))
        }
        BrdfSpec::Principled { .. } | BrdfSpec::Hapke(_) => {
            let frame = crate::sampling::Frame::new(crate::geometry::bvh::to_f32(n));
            let wo = frame.to_local(crate::geometry::bvh::to_f32(to_viewer));
            let wi = frame.to_local(crate::geometry::bvh::to_f32(to_sun));
            brdf.build().eval(wo, wi) as f64 * irradiance * mu0
        }
    }
}

/// The exact image of a sphere and which pixels it covers entirely.
#[derive(Clone, Debug)]
pub struct SphereImage {
    /// Mean radiance over each pixel, row-major.
    pub radiance: Vec<f64>,
    /// True for pixels wholly inside the sphere's silhouette.
    pub fully_covered: Vec<bool>,
    /// True for pixels the terminator (the shadow line `μ0 = 0`) crosses.
    pub on_terminator: Vec<bool>,
}

/// Renders the exact image of a sphere (`center`, `radius`) lit from `to_sun`.
/// `grid` sub-samples per pixel side are used inside the silhouette, `8·grid` on the limb and
/// the terminator.
pub fn sphere_image(
    camera: &Camera,
    center: DVec3,
    radius: f64,
    to_sun: DVec3,
    irradiance: f64,
    brdf: &BrdfSpec,
    grid: usize,
) -> SphereImage {
    let (w, h) = (camera.width as usize, camera.height as usize);
    let hit = |u: f64, v: f64| -> Option<(DVec3, DVec3)> {
        let d = camera.ray_direction(u, v);
        let oc = camera.position - center;
        let b = oc.dot(d);
        let c = oc.length_squared() - radius * radius;
        let disc = b * b - c;
        if disc < 0.0 {
            return None;
        }
        let t = -b - disc.sqrt();
        let p = camera.position + t * d;
        Some(((p - center) / radius, -d))
    };
    let pixels: Vec<(f64, bool, bool)> = (0..w * h)
        .into_par_iter()
        .map(|k| {
            let (i, j) = ((k % w) as f64, (k / w) as f64);
            let corners = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)];
            let corner_hits: Vec<_> = corners
                .iter()
                .filter_map(|(a, b)| hit(i + a, j + b))
                .collect();
            let inside = corner_hits.len();
            // The terminator is a kink in the integrand: integrate finely where it crosses.
            let lit = corner_hits
                .iter()
                .filter(|(n, _)| n.dot(to_sun) > 0.0)
                .count();
            let terminator = lit > 0 && lit < 4;
            // A pixel whose corners all miss may still be clipped by a small sphere's limb:
            // treat it as partial when it is near the projected disc.
            let near = {
                let c = camera.project(center).unwrap_or([f64::NAN; 2]);
                let r = camera.apparent_radius_px(center, radius) * 1.2 + 2.0;
                (i + 0.5 - c[0]).hypot(j + 0.5 - c[1]) < r
            };
            if inside == 0 && !near {
                return (0.0, false, false);
            }
            let full = inside == 4;
            let n = if full && !terminator { grid } else { grid * 8 };
            let mut sum = 0.0;
            for sj in 0..n {
                for si in 0..n {
                    let u = i + (si as f64 + 0.5) / n as f64;
                    let v = j + (sj as f64 + 0.5) / n as f64;
                    if let Some((normal, to_viewer)) = hit(u, v) {
                        sum += single_scatter_radiance(brdf, normal, to_sun, to_viewer, irradiance);
                    }
                }
            }
            (sum / (n * n) as f64, full, terminator)
        })
        .collect();
    SphereImage {
        radiance: pixels.iter().map(|p| p.0).collect(),
        fully_covered: pixels.iter().map(|p| p.1).collect(),
        on_terminator: pixels.iter().map(|p| p.2).collect(),
    }
}

/// Centre of brightness `(Σ I·x / Σ I, Σ I·y / Σ I)` over pixel centres: the format layer's
/// [`centre_of_brightness`](crate::format::image::centre_of_brightness) over `image`.
pub fn centre_of_brightness<T: Copy + Into<f64>>(image: &[T], width: usize) -> [f64; 2] {
    crate::format::image::centre_of_brightness(width, image.iter().map(|&v| v.into())).centre
}
