//! The camera of docs/conventions.md §1 (OpenCV frame: z forward, x right, y down): a pinhole,
//! or a pinhole with the intrinsics and lens distortion of a [`Lens`] ([`distortion`]).

pub mod distortion;

use glam::DVec3;

pub use distortion::{Distortion, Lens};

/// A resolved camera: a pinhole, with a [`Lens`] when the scene gives a distortion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Full horizontal field of view, degrees.
    pub fov_deg: f64,
    /// Focal length in pixels: `(W/2) / tan(fov/2)`, or the lens's `f_x`.
    pub f_px: f64,
    /// Principal point `(W/2, H/2)`, or the lens's.
    pub principal_point: [f64; 2],
    /// The intrinsics and distortion of a non-pinhole camera; `None` for the pinhole.
    pub lens: Option<Lens>,
    /// Position, world frame.
    pub position: DVec3,
    /// The point looked at.
    pub look_at: DVec3,
    /// The up hint given.
    pub up: DVec3,
    /// Camera x axis (image right), world frame.
    pub x: DVec3,
    /// Camera y axis (image down), world frame.
    pub y: DVec3,
    /// Camera z axis (boresight), world frame.
    pub z: DVec3,
}

impl Camera {
    /// Builds the camera; fails (with a message) when `up` is parallel to the view or the
    /// target coincides with the position.
    pub fn new(
        resolution: [u32; 2],
        fov_deg: f64,
        position: DVec3,
        look_at: DVec3,
        up: DVec3,
    ) -> Result<Camera, String> {
        let forward = look_at - position;
        if forward.length() < 1e-12 * position.length().max(1.0) {
            return Err("the camera looks at its own position".into());
        }
        let z = forward.normalize();
        let x = z.cross(up);
        if x.length() < 1e-6 * up.length() {
            return Err("`up` is parallel to the viewing direction".into());
        }
        let x = x.normalize();
        let y = z.cross(x);
        let [w, h] = resolution;
        let f_px = (w as f64 / 2.0) / (fov_deg.to_radians() / 2.0).tan();
        Ok(Camera {
            width: w,
            height: h,
            fov_deg,
            f_px,
            principal_point: [w as f64 / 2.0, h as f64 / 2.0],
            lens: None,
            position,
            look_at,
            up,
            x,
            y,
            z,
        })
    }

    /// World point → camera frame.
    #[inline]
    pub fn to_camera(&self, p: DVec3) -> DVec3 {
        let d = p - self.position;
        DVec3::new(d.dot(self.x), d.dot(self.y), d.dot(self.z))
    }

    /// The camera with `lens`: its focal length `f_x` and principal point replace the
    /// pinhole's.
    pub fn with_lens(self, lens: Lens) -> Camera {
        Camera {
            f_px: lens.fx,
            principal_point: lens.principal_point,
            lens: Some(lens),
            ..self
        }
    }

    /// Projection `(u, v)` of a world point in front of the camera, through the lens's
    /// distortion when there is one.
    pub fn project(&self, p: DVec3) -> Option<[f64; 2]> {
        let c = self.to_camera(p);
        (c.z > 0.0).then(|| match &self.lens {
            None => [
                self.principal_point[0] + self.f_px * c.x / c.z,
                self.principal_point[1] + self.f_px * c.y / c.z,
            ],
            Some(lens) => lens.project_normalised([c.x / c.z, c.y / c.z]),
        })
    }

    /// Projection `(u, v)` of a world point in front of the camera by the pinhole with the
    /// camera's intrinsics, distortion left out: where the point would be imaged without it.
    /// For a pinhole camera the same as [`Camera::project`].
    pub fn project_pinhole(&self, p: DVec3) -> Option<[f64; 2]> {
        match &self.lens {
            None => self.project(p),
            Some(lens) => {
                let c = self.to_camera(p);
                (c.z > 0.0).then(|| lens.pinhole_pixel([c.x / c.z, c.y / c.z]))
            }
        }
    }

    /// The undistorted normalised point `(X/Z, Y/Z)` seen at image point `(u, v)`; through a
    /// lens, the inverse model's solution (its best iterate where it fails to converge, which
    /// [`Lens::check_invertible`] rules out over the frame when the world is built).
    #[inline]
    pub fn normalised_point(&self, u: f64, v: f64) -> [f64; 2] {
        match &self.lens {
            None => [
                (u - self.principal_point[0]) / self.f_px,
                (v - self.principal_point[1]) / self.f_px,
            ],
            Some(lens) => lens.distortion.newton(lens.pixel_to_distorted([u, v])).0,
        }
    }

    /// Unit world direction of the ray through image point `(u, v)` (through the lens's
    /// inverse distortion when there is one).
    #[inline]
    pub fn ray_direction(&self, u: f64, v: f64) -> DVec3 {
        let [dx, dy] = self.normalised_point(u, v);
        self.direction_of_normalised(dx, dy)
    }

    /// Unit world direction of the undistorted normalised point `(x, y)`.
    #[inline]
    pub fn direction_of_normalised(&self, x: f64, y: f64) -> DVec3 {
        (self.x * x + self.y * y + self.z).normalize()
    }

    /// Apparent radius in pixels of a sphere of `radius` at `center`: the radius of the circle
    /// of the sphere's limb as it would be seen on the boresight, `f·r/sqrt(d² − r²)`.
    pub fn apparent_radius_px(&self, center: DVec3, radius: f64) -> f64 {
        let d = center.distance(self.position);
        if d <= radius {
            return f64::INFINITY;
        }
        self.f_px * radius / (d * d - radius * radius).sqrt()
    }
}

impl Camera {
    /// The frame of the line of sight to `com` (docs/conventions.md §2 measures phase and azimuth at
    /// the centre of mass): `z'` = the unit vector from the camera to `com`, and `x'`, `y'` the
    /// camera's `x`, `y` carried to `z'` by the minimal rotation (about `z × z'`), so that on
    /// the image near `com` they still point along +u and +v. On the boresight this is the
    /// camera frame. A `com` exactly behind the camera takes the half turn about `y`.
    pub fn line_of_sight_frame(&self, com: DVec3) -> [DVec3; 3] {
        let d = com - self.position;
        if d.length() < 1e-300 {
            return [self.x, self.y, self.z];
        }
        let zp = d.normalize();
        let c = self.z.dot(zp);
        if c <= -1.0 + 1e-12 {
            return [-self.x, self.y, zp];
        }
        // Rodrigues for the rotation taking z to z': R a = a c + v × a + v (v·a)/(1 + c).
        let v = self.z.cross(zp);
        let rot = |a: DVec3| a * c + v.cross(a) + v * (v.dot(a) / (1.0 + c));
        [rot(self.x).normalize(), rot(self.y).normalize(), zp]
    }
}

/// Sun direction from phase and azimuth at the centre of mass (docs/conventions.md §2):
/// `s = cos α·(−z') + sin α·(cos az·x' − sin az·y')` in the line-of-sight frame of
/// [`Camera::line_of_sight_frame`]. So `α` is exactly the angle at `com` between the Sun and
/// the camera, and `az` is measured from image +u toward image up at `com`'s image, wherever
/// `com` lies in the field (on the boresight, `x'`, `y'`, `z'` are the camera's axes).
pub fn sun_from_phase_azimuth(
    camera: &Camera,
    com: DVec3,
    phase_deg: f64,
    azimuth_deg: f64,
) -> DVec3 {
    sun_in_frame(camera.line_of_sight_frame(com), phase_deg, azimuth_deg)
}

/// The unit Sun vector of phase `α` and azimuth `az` in the frame `[x, y, z]` (`z` the line of
/// sight, `x`, `y` along image +u, +v): `s = cos α·(−z) + sin α·(cos az·x − sin az·y)`. With
/// the camera's own axes (`[X, Y, Z]`) this is the Sun in the camera frame, as the analysis's
/// `Lighting` gives it; [`sun_from_phase_azimuth`] uses the line-of-sight frame.
pub fn sun_in_frame([x, y, z]: [DVec3; 3], phase_deg: f64, azimuth_deg: f64) -> DVec3 {
    let (a, az) = (phase_deg.to_radians(), azimuth_deg.to_radians());
    (a.cos() * -z + a.sin() * (az.cos() * x - az.sin() * y)).normalize()
}

/// Phase angle (degrees, the angle at `com` between the directions to the Sun and to the
/// camera) and image azimuth (degrees in [0, 360), from +u toward image up) of the unit Sun
/// direction `sun`, both in the line-of-sight frame of [`Camera::line_of_sight_frame`]: the
/// inverse of [`sun_from_phase_azimuth`]. At phase 0 or 180° the azimuth is undefined and is
/// returned as 0.
pub fn phase_azimuth_of(camera: &Camera, sun: DVec3, com: DVec3) -> (f64, f64) {
    let [x, y, z] = camera.line_of_sight_frame(com);
    let phase = sun.dot(-z).clamp(-1.0, 1.0).acos().to_degrees();
    let (a, b) = (sun.dot(x), sun.dot(y));
    let az = if a.hypot(b) < 1e-12 {
        0.0
    } else {
        (-b).atan2(a).to_degrees().rem_euclid(360.0)
    };
    (phase, az)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam() -> Camera {
        Camera::new(
            [1024, 768],
            10.0,
            DVec3::new(0.0, -20.0, 0.0),
            DVec3::ZERO,
            DVec3::Z,
        )
        .unwrap()
    }

    #[test]
    fn frame_and_projection_follow_the_conventions() {
        let c = cam();
        assert!((c.z - DVec3::Y).length() < 1e-12);
        assert!((c.x - DVec3::new(1.0, 0.0, 0.0)).length() < 1e-12);
        assert!((c.y - DVec3::new(0.0, 0.0, -1.0)).length() < 1e-12);
        assert_eq!(c.project(DVec3::ZERO), Some([512.0, 384.0]));
        let f = 512.0 / 5f64.to_radians().tan();
        let p = c.project(DVec3::new(1.0, 0.0, 1.0)).unwrap();
        assert!(
            (p[0] - (512.0 + f / 20.0)).abs() < 1e-9 && (p[1] - (384.0 - f / 20.0)).abs() < 1e-9
        );
        let d = c.ray_direction(p[0], p[1]);
        assert!((d - (DVec3::new(1.0, 20.0, 1.0)).normalize()).length() < 1e-12);
    }

    /// Camera (0, −20, 0) looking at the origin, and the world point at depth 20 that
    /// projects to `(u, v)`.
    fn point_at(c: &Camera, u: f64, v: f64) -> DVec3 {
        c.position + c.ray_direction(u, v) * (20.0 / c.ray_direction(u, v).dot(c.z))
    }

    #[test]
    fn phase_and_azimuth_round_trip_on_and_off_the_boresight() {
        let c = cam();
        let coms = [
            DVec3::ZERO,
            point_at(&c, 50.0, 384.0),
            point_at(&c, 3.0, 2.0),
            point_at(&c, 1020.0, 700.0),
        ];
        for com in coms {
            for &(a, z) in &[
                (0.0, 0.0),
                (30.0, 0.0),
                (60.0, 90.0),
                (120.0, 200.0),
                (150.0, 359.0),
                (179.0, 10.0),
            ] {
                let s = sun_from_phase_azimuth(&c, com, a, z);
                let (a2, z2) = phase_azimuth_of(&c, s, com);
                assert!((a - a2).abs() < 1e-9, "{a} {a2} at {com}");
                // The phase is the angle at the centre of mass, whatever the pointing.
                let to_camera = (c.position - com).normalize();
                let angle = s.cross(to_camera).length().atan2(s.dot(to_camera));
                assert!((angle.to_degrees() - a).abs() < 1e-9, "{angle} at {com}");
                if a > 0.0 {
                    assert!((z - z2).abs() < 1e-9, "{z} {z2} at {com}");
                }
            }
        }
        // Azimuth 90° puts the Sun toward image up, i.e. world +z here.
        assert!(sun_from_phase_azimuth(&c, DVec3::ZERO, 90.0, 90.0).z > 0.999);
    }

    #[test]
    fn phase_zero_points_from_the_centre_of_mass_at_the_camera() {
        let c = cam();
        for com in [point_at(&c, 50.0, 384.0), point_at(&c, 0.5, 767.5)] {
            let s = sun_from_phase_azimuth(&c, com, 0.0, 0.0);
            let to_camera = (c.position - com).normalize();
            assert!((s - to_camera).length() < 1e-12, "{s} vs {to_camera}");
            // Read back, it is phase 0 (not the ~2.3° off-axis angle of the boresight frame).
            let (a, _) = phase_azimuth_of(&c, to_camera, com);
            assert!(a < 1e-6, "{a}");
        }
    }

    #[test]
    fn azimuth_keeps_its_image_meaning_off_axis() {
        // A body at u = 50 on the middle row: the Sun at azimuth 0 lies along +u and at 90°
        // toward image up, as seen at the body's image.
        let c = cam();
        let com = point_at(&c, 50.0, 384.0);
        let step = |az: f64| {
            let s = sun_from_phase_azimuth(&c, com, 90.0, az);
            let p = c.project(com + 0.01 * s).unwrap();
            let q = c.project(com).unwrap();
            let (du, dv) = (p[0] - q[0], p[1] - q[1]);
            let n = du.hypot(dv);
            (du / n, dv / n)
        };
        let (du, dv) = step(0.0);
        assert!((du - 1.0).abs() < 1e-9 && dv.abs() < 1e-9, "{du} {dv}");
        let (du, dv) = step(90.0);
        assert!(du.abs() < 1e-9 && (dv + 1.0).abs() < 1e-9, "{du} {dv}");
        // In a corner the image directions stay within a fraction of a degree.
        let com = point_at(&c, 1020.0, 5.0);
        for az in [0.0f64, 45.0, 90.0, 200.0] {
            let s = sun_from_phase_azimuth(&c, com, 90.0, az);
            let p = c.project(com + 0.001 * s).unwrap();
            let q = c.project(com).unwrap();
            let got = (-(p[1] - q[1])).atan2(p[0] - q[0]).to_degrees();
            let err = (got - az + 180.0).rem_euclid(360.0) - 180.0;
            assert!(err.abs() < 0.5, "azimuth {az}: image direction {got}");
        }
    }

    #[test]
    fn parallel_up_is_rejected() {
        assert!(Camera::new([8, 8], 10.0, DVec3::ZERO, DVec3::Z, DVec3::Z).is_err());
    }
}
