//! Closed-form images of a Lambertian sphere (orthographic view), as CLS uses for templates.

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
    let mut img = Image::zeros(width, height);
    render_into(&mut img, cu, cv, radius, lighting, supersample);
    img
}

/// Like [`lambert_sphere`], drawing into an existing image (overwriting only the disc's pixels).
pub fn render_into(
    img: &mut Image,
    cu: f64,
    cv: f64,
    radius: f64,
    lighting: &Lighting,
    supersample: usize,
) {
    let sun = lighting.sun_camera();
    let n = supersample.max(1);
    let inv_r = 1.0 / radius;
    let band = 1.5;
    let j0 = (cv - radius - 1.0).floor().max(0.0) as usize;
    let j1 = ((cv + radius + 1.0).ceil().max(0.0) as usize).min(img.height);
    let i0 = (cu - radius - 1.0).floor().max(0.0) as usize;
    let i1 = ((cu + radius + 1.0).ceil().max(0.0) as usize).min(img.width);
    let width = img.width;
    for j in j0..j1 {
        for i in i0..i1 {
            let (x, y) = (i as f64 + 0.5 - cu, j as f64 + 0.5 - cv);
            let d = (x * x + y * y).sqrt();
            let value = if (d - radius).abs() <= band {
                let mut acc = 0.0;
                for sj in 0..n {
                    let yy = y - 0.5 + (sj as f64 + 0.5) / n as f64;
                    for si in 0..n {
                        let xx = x - 0.5 + (si as f64 + 0.5) / n as f64;
                        acc += lambert_unit(xx * inv_r, yy * inv_r, &sun).unwrap_or(0.0);
                    }
                }
                acc / (n * n) as f64
            } else {
                lambert_unit(x * inv_r, y * inv_r, &sun).unwrap_or(0.0)
            };
            img.data[j * width + i] = value as f32;
        }
    }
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
}
