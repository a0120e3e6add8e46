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

/// Lambert reflectance at the image-plane offset `(x, y)` px from the centre's projection of a
/// sphere whose limb has radius `radius` px, or `None` off the disc.
#[inline]
fn lambert_at(x: f64, y: f64, radius: f64, projection: Projection, sun: &[f64; 3]) -> Option<f64> {
    match projection {
        Projection::Orthographic => lambert_unit(x / radius, y / radius, sun),
        Projection::Perspective { f_px } => {
            // Unit sphere at distance D on the axis, with angular radius asin(1/D) = atan(r/f).
            let dist = (radius * radius + f_px * f_px).sqrt() / radius;
            let norm = (x * x + y * y + f_px * f_px).sqrt();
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
    }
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
    lambert_sphere_seen(
        width,
        height,
        cu,
        cv,
        radius,
        Projection::Orthographic,
        lighting,
        supersample,
    )
}

/// Like [`lambert_sphere`], under the given projection (`radius` is the limb's radius in pixels).
#[allow(clippy::too_many_arguments)]
pub fn lambert_sphere_seen(
    width: usize,
    height: usize,
    cu: f64,
    cv: f64,
    radius: f64,
    projection: Projection,
    lighting: &Lighting,
    supersample: usize,
) -> Image {
    let mut img = Image::zeros(width, height);
    render_into(&mut img, cu, cv, radius, projection, lighting, supersample);
    img
}

/// Like [`lambert_sphere_seen`], drawing into an existing image (overwriting only the disc's
/// pixels).
pub fn render_into(
    img: &mut Image,
    cu: f64,
    cv: f64,
    radius: f64,
    projection: Projection,
    lighting: &Lighting,
    supersample: usize,
) {
    let sun = lighting.sun_camera();
    let n = supersample.max(1);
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
                        acc += lambert_at(xx, yy, radius, projection, &sun).unwrap_or(0.0);
                    }
                }
                acc / (n * n) as f64
            } else {
                lambert_at(x, y, radius, projection, &sun).unwrap_or(0.0)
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

    #[test]
    fn perspective_tends_to_orthographic_far_away() {
        let l = Lighting::new(50.0, 200.0);
        let ortho = lambert_sphere(64, 64, 32.0, 32.0, 20.0, &l, 4);
        let far = lambert_sphere_seen(
            64,
            64,
            32.0,
            32.0,
            20.0,
            Projection::Perspective { f_px: 1e7 },
            &l,
            4,
        );
        let near = lambert_sphere_seen(
            64,
            64,
            32.0,
            32.0,
            20.0,
            Projection::Perspective { f_px: 200.0 },
            &l,
            4,
        );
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
            let img = lambert_sphere_seen(64, 64, 32.0, 32.0, 20.0, p, &full, 4);
            img.data.iter().filter(|&&x| x > 0.0).count() as f64
        };
        let (a, b) = (
            area(Projection::Orthographic),
            area(Projection::Perspective { f_px: 200.0 }),
        );
        assert!((a - b).abs() < 0.01 * a, "{a} vs {b}");
    }
}
