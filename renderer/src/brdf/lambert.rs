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
    fn eval(&self, _wo: Vec3A, _wi: Vec3A) -> f32 {
        self.albedo * FRAC_1_PI
    }
}
