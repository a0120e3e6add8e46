//! The Owen (JPL) distortion model, as GIANT's `OwenModel` states it, on normalised image
//! coordinates (GIANT applies it to image-plane coordinates in units of the focal length's
//! distance; here the focal length is 1) and without its temperature terms.
//!
//! With `r = √(x² + y²)`, `A = e2 r² + e4 r⁴ + e5 y + e6 x` (radial and tip/tilt/prism) and
//! `B = e1 r + e3 r³` (pinwheel):
//!
//! ```text
//! x_d = x + A x − B y
//! y_d = y + A y + B x
//! ```

use serde::{Deserialize, Serialize};

/// The coefficients of the Owen model.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Owen {
    /// Pinwheel coefficient of `r`.
    pub e1: f64,
    /// Radial coefficient of `r²`.
    pub e2: f64,
    /// Pinwheel coefficient of `r³`.
    pub e3: f64,
    /// Radial coefficient of `r⁴`.
    pub e4: f64,
    /// Tip/tilt/prism coefficient of `y`.
    pub e5: f64,
    /// Tip/tilt/prism coefficient of `x`.
    pub e6: f64,
}

impl Owen {
    /// The coefficients' names, in the order the docs list them (the scene file's keys).
    pub const NAMES: [&'static str; 6] = ["e1", "e2", "e3", "e4", "e5", "e6"];

    /// The coefficients in the order of [`Self::NAMES`].
    pub fn values(&self) -> [f64; 6] {
        [self.e1, self.e2, self.e3, self.e4, self.e5, self.e6]
    }

    /// The model with the coefficients `v`, in the order of [`Self::NAMES`].
    pub fn from_values(v: [f64; 6]) -> Self {
        let [e1, e2, e3, e4, e5, e6] = v;
        Owen {
            e1,
            e2,
            e3,
            e4,
            e5,
            e6,
        }
    }

    /// The coefficients with their names, in the order the docs list them.
    pub fn coefficients(&self) -> Vec<(&'static str, f64)> {
        Self::NAMES.into_iter().zip(self.values()).collect()
    }

    /// The distorted point of the undistorted normalised point `[x, y]`.
    pub fn distort(&self, [x, y]: [f64; 2]) -> [f64; 2] {
        let r2 = x * x + y * y;
        let r = r2.sqrt();
        let a = r2 * (self.e2 + r2 * self.e4) + self.e5 * y + self.e6 * x;
        let b = r * (self.e1 + r2 * self.e3);
        [x + a * x - b * y, y + a * y + b * x]
    }

    /// `∂(x_d, y_d)/∂(x, y)` at `[x, y]`, rows `[∂x_d/∂x, ∂x_d/∂y]`, `[∂y_d/∂x, ∂y_d/∂y]`.
    /// At `r = 0` the pinwheel term's derivative is its limit, 0.
    pub fn jacobian(&self, [x, y]: [f64; 2]) -> [[f64; 2]; 2] {
        let r2 = x * x + y * y;
        let r = r2.sqrt();
        let a = r2 * (self.e2 + r2 * self.e4) + self.e5 * y + self.e6 * x;
        let b = r * (self.e1 + r2 * self.e3);
        // ∂A/∂x, ∂A/∂y.
        let radial = 2.0 * self.e2 + 4.0 * self.e4 * r2;
        let (ax, ay) = (radial * x + self.e6, radial * y + self.e5);
        // ∂B/∂x, ∂B/∂y: (e1 + 3 e3 r²)·(x, y)/r.
        let db = if r > 0.0 {
            (self.e1 + 3.0 * self.e3 * r2) / r
        } else {
            0.0
        };
        let (bx, by) = (db * x, db * y);
        [
            [1.0 + a + x * ax - y * bx, x * ay - b - y * by],
            [y * ax + b + x * bx, 1.0 + a + y * ay + x * by],
        ]
    }
}
