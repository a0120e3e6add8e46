//! The lighting a method may know: phase angle and Sun azimuth (CONVENTIONS §2).

/// Sun position as seen from the camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lighting {
    /// Angle between the directions from the body to the Sun and to the camera (0 = full disc).
    pub phase_deg: f64,
    /// Where the Sun lies in the image, from image `+u` toward image up (`−v`).
    pub azimuth_deg: f64,
}

impl Lighting {
    pub fn new(phase_deg: f64, azimuth_deg: f64) -> Self {
        Self {
            phase_deg,
            azimuth_deg,
        }
    }

    pub fn phase_rad(&self) -> f64 {
        self.phase_deg.to_radians()
    }

    /// Unit vector toward the Sun in the camera frame (`x` right, `y` down, `z` forward):
    /// `s = cos α · (−z) + sin α · (cos az · x − sin az · y)`.
    pub fn sun_camera(&self) -> [f64; 3] {
        let (sa, ca) = self.phase_rad().sin_cos();
        let (sz, cz) = self.azimuth_deg.to_radians().sin_cos();
        [sa * cz, -sa * sz, -ca]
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
