//! The lighting a method may know: phase angle and Sun azimuth (docs/conventions.md §2).

use renderer::camera::sun_in_frame;

/// Sun position as seen from the camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lighting {
    /// Angle between the directions from the body to the Sun and to the camera (0 = full disc).
    pub phase_deg: f64,
    /// Where the Sun lies in the image, from image `+u` toward image up (`−v`).
    pub azimuth_deg: f64,
}

impl Lighting {
    /// The lighting of phase angle `phase_deg` and Sun azimuth `azimuth_deg`, degrees.
    pub fn new(phase_deg: f64, azimuth_deg: f64) -> Self {
        Self {
            phase_deg,
            azimuth_deg,
        }
    }

    /// The phase angle in radians.
    pub fn phase_rad(&self) -> f64 {
        self.phase_deg.to_radians()
    }

    /// Unit vector toward the Sun in the camera frame (`x` right, `y` down, `z` forward):
    /// `s = cos α · (−z) + sin α · (cos az · x − sin az · y)`, the renderer's
    /// [`sun_in_frame`] with the camera's axes.
    pub fn sun_camera(&self) -> [f64; 3] {
        use glam::DVec3;
        sun_in_frame(
            [DVec3::X, DVec3::Y, DVec3::Z],
            self.phase_deg,
            self.azimuth_deg,
        )
        .to_array()
    }

    /// The projected light vector in image coordinates `(u, v)`: `(cos az, −sin az)`.
    pub fn image_direction(&self) -> [f64; 2] {
        let (sz, cz) = self.azimuth_deg.to_radians().sin_cos();
        [cz, -sz]
    }

    /// Fraction of a sphere's disc that is lit at this phase: `δ = (1 + cos α) / 2`.
    pub fn lit_fraction(&self) -> f64 {
        0.5 * (1.0 + self.phase_rad().cos())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sun_in_the_camera_frame() {
        // Phase 0: the Sun behind the camera (−z); phase 90°, azimuth 90°: image up (−y).
        let s = Lighting::new(0.0, 30.0).sun_camera();
        assert!(s[0].abs() < 1e-15 && s[1].abs() < 1e-15 && (s[2] + 1.0).abs() < 1e-15);
        let s = Lighting::new(90.0, 90.0).sun_camera();
        assert!(s[0].abs() < 1e-15 && (s[1] + 1.0).abs() < 1e-15 && s[2].abs() < 1e-15);
        let s = Lighting::new(40.0, 120.0).sun_camera();
        let (a, z) = (40f64.to_radians(), 120f64.to_radians());
        let want = [a.sin() * z.cos(), -a.sin() * z.sin(), -a.cos()];
        assert!(
            s.iter().zip(want).all(|(p, q)| (p - q).abs() < 1e-15),
            "{s:?}"
        );
    }
}
