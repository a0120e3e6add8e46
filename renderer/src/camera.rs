//! The pinhole camera of CONVENTIONS §1 (OpenCV frame: z forward, x right, y down).

use glam::DVec3;

/// A resolved pinhole camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Full horizontal field of view, degrees.
    pub fov_deg: f64,
    /// Focal length in pixels: `(W/2) / tan(fov/2)`.
    pub f_px: f64,
    /// Principal point `(W/2, H/2)`.
    pub principal_point: [f64; 2],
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

    /// Pinhole projection `(u, v)` of a world point in front of the camera.
    pub fn project(&self, p: DVec3) -> Option<[f64; 2]> {
        let c = self.to_camera(p);
        (c.z > 0.0).then(|| {
            [
                self.principal_point[0] + self.f_px * c.x / c.z,
                self.principal_point[1] + self.f_px * c.y / c.z,
            ]
        })
    }

    /// Unit world direction of the ray through image point `(u, v)`.
    #[inline]
    pub fn ray_direction(&self, u: f64, v: f64) -> DVec3 {
        let dx = (u - self.principal_point[0]) / self.f_px;
        let dy = (v - self.principal_point[1]) / self.f_px;
        (self.x * dx + self.y * dy + self.z).normalize()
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

/// Sun direction from phase and azimuth (CONVENTIONS §2):
/// `s = cos α·(−z) + sin α·(cos az·x − sin az·y)`.
pub fn sun_from_phase_azimuth(camera: &Camera, phase_deg: f64, azimuth_deg: f64) -> DVec3 {
    let (a, az) = (phase_deg.to_radians(), azimuth_deg.to_radians());
    (a.cos() * -camera.z + a.sin() * (az.cos() * camera.x - az.sin() * camera.y)).normalize()
}

/// Phase angle (degrees) between the directions from `com` to the Sun and to the camera, and
/// the Sun's image azimuth (degrees in [0, 360), from +u toward image up).
pub fn phase_azimuth_of(camera: &Camera, sun: DVec3, com: DVec3) -> (f64, f64) {
    let to_camera = (camera.position - com).normalize();
    let phase = sun.dot(to_camera).clamp(-1.0, 1.0).acos().to_degrees();
    let (a, b) = (sun.dot(camera.x), sun.dot(camera.y));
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

    #[test]
    fn phase_and_azimuth_round_trip() {
        let c = cam();
        for &(a, z) in &[
            (0.0, 0.0),
            (30.0, 0.0),
            (60.0, 90.0),
            (120.0, 200.0),
            (150.0, 359.0),
        ] {
            let s = sun_from_phase_azimuth(&c, a, z);
            let (a2, z2) = phase_azimuth_of(&c, s, DVec3::ZERO);
            assert!((a - a2).abs() < 1e-9, "{a} {a2}");
            if a > 0.0 {
                assert!((z - z2).abs() < 1e-9, "{z} {z2}");
            }
        }
        // Azimuth 90° puts the Sun toward image up, i.e. world +z here.
        assert!(sun_from_phase_azimuth(&c, 90.0, 90.0).z > 0.999);
    }

    #[test]
    fn parallel_up_is_rejected() {
        assert!(Camera::new([8, 8], 10.0, DVec3::ZERO, DVec3::Z, DVec3::Z).is_err());
    }
}
