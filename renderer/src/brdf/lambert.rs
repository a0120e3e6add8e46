//! Lambert: `f_r = ρ/π`, the ideal diffuse reflector.

use std::f32::consts::FRAC_1_PI;

use glam::Vec3A;

use super::Brdf;

/// Lambertian reflector of albedo ρ.
#[derive(Clone, Copy, Debug)]
pub struct Lambert {
    albedo: f32,
}

impl Lambert {
    /// A Lambertian surface of albedo `albedo` (in [0, 1]).
    pub fn new(albedo: f32) -> Self {
        Lambert { albedo }
    }
}

impl Brdf for Lambert {
    #[inline]
    fn eval(&self, wo: Vec3A, wi: Vec3A) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        self.albedo * FRAC_1_PI
    }
}
