//! McEwen's lunar-Lambert law in the form NASA's GIANT uses:
//! `f_r = (ρ/π)·[(1−β) + 2β/(μ0+μ)]`, `β = exp(−α/60°)` with α the local phase angle.
//!
//! It blends Lambert (at large phase) with Lommel–Seeliger-like limb behaviour (at small
//! phase). Unlike the other models it is not energy-conserving at grazing view for ρ near 1.

use std::f32::consts::FRAC_1_PI;

use glam::Vec3A;

use super::Brdf;

/// Lunar-Lambert surface of albedo ρ.
#[derive(Clone, Copy, Debug)]
pub struct McEwen {
    albedo: f32,
}

impl McEwen {
    /// A lunar-Lambert surface of albedo `albedo` (in [0, 1]).
    pub fn new(albedo: f32) -> Self {
        McEwen { albedo }
    }
}

impl Brdf for McEwen {
    #[inline]
    fn eval(&self, wo: Vec3A, wi: Vec3A) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        let s = wo.z + wi.z;
        let phase_deg = wo.dot(wi).clamp(-1.0, 1.0).acos().to_degrees();
        let beta = (-phase_deg / 60.0).exp();
        self.albedo * FRAC_1_PI * ((1.0 - beta) + 2.0 * beta / s)
    }
}
