//! Lommel–Seeliger: `f_r = ϖ / (4π (μ0 + μ))`, single scattering in a sparse particulate
//! medium, the classic law for dark regolith surfaces.

use std::f32::consts::PI;

use glam::Vec3A;

use super::Brdf;

/// Lommel–Seeliger surface of single-scattering albedo ϖ.
#[derive(Clone, Copy, Debug)]
pub struct LommelSeeliger {
    albedo: f32,
}

impl LommelSeeliger {
    /// A Lommel–Seeliger surface of single-scattering albedo `albedo` (in [0, 1]).
    pub fn new(albedo: f32) -> Self {
        LommelSeeliger { albedo }
    }
}

impl Brdf for LommelSeeliger {
    #[inline]
    fn eval(&self, wo: Vec3A, wi: Vec3A) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        let s = wo.z + wi.z;
        self.albedo / (4.0 * PI * s)
    }
}
