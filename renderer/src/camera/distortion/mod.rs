//! Lens distortion on normalised image coordinates (docs/conventions.md §1): a camera with a
//! [`Lens`] maps the camera-frame direction `(X, Y, Z)` to the undistorted normalised point
//! `(x, y) = (X/Z, Y/Z)`, distorts it to `(x_d, y_d)` by one of the models here, and takes it to
//! pixels by the intrinsic matrix:
//!
//! ```text
//! u = f_x x_d + skew y_d + c_x
//! v = f_y y_d + c_y
//! ```
//!
//! One model per file: [`brown`], [`opencv`], [`owen`]. The renderer needs the inverse (the ray
//! of a distorted image point), which has no closed form: [`Distortion::undistort`] solves it by
//! Newton's method with the models' analytic Jacobians.

pub mod brown;
pub mod opencv;
pub mod owen;

use serde::{Deserialize, Serialize};

pub use brown::Brown;
pub use opencv::OpenCv;
pub use owen::Owen;

/// Newton's iteration stops once the distorted point is matched this closely (normalised
/// units); a solve that cannot get within [`INVERSE_TOLERANCE`] fails.
const NEWTON_STOP: f64 = 1e-15;

/// The largest residual `|distort(x) − x_d|` (normalised units) an inverse is accepted with:
/// at a focal length of 10⁵ px, a thousandth of a micro-pixel.
pub const INVERSE_TOLERANCE: f64 = 1e-11;

/// Newton steps tried before a solve is declared failed.
const MAX_NEWTON_STEPS: usize = 60;

/// A distortion model and its coefficients.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "lowercase")]
pub enum Distortion {
    /// Brown–Conrady: radial `k1 … k3`, decentring `p1, p2`.
    Brown(Brown),
    /// OpenCV's rational radial `k1 … k6`, tangential `p1, p2`, thin prism `s1 … s4`.
    #[serde(rename = "opencv")]
    OpenCv(OpenCv),
    /// Owen (JPL): pinwheel `e1, e3`, radial `e2, e4`, tip/tilt/prism `e5, e6`.
    Owen(Owen),
}

impl Distortion {
    /// The names of the models, as the scene file's `model` key spells them.
    pub const MODELS: [&'static str; 3] = ["brown", "opencv", "owen"];

    /// The model's name, as the scene file spells it.
    pub fn name(&self) -> &'static str {
        match self {
            Distortion::Brown(_) => "brown",
            Distortion::OpenCv(_) => "opencv",
            Distortion::Owen(_) => "owen",
        }
    }

    /// The coefficients' names of the model called `model` (as the scene file spells it), or
    /// `None` for an unknown model.
    pub fn coefficient_names(model: &str) -> Option<&'static [&'static str]> {
        match model {
            "brown" => Some(&Brown::NAMES),
            "opencv" => Some(&OpenCv::NAMES),
            "owen" => Some(&Owen::NAMES),
            _ => None,
        }
    }

    /// The model called `model` with each coefficient `get(name)` gives, or `None` for an
    /// unknown model; the first error of `get` is returned as it is.
    pub fn from_coefficients<E>(
        model: &str,
        mut get: impl FnMut(&str) -> Result<f64, E>,
    ) -> Option<Result<Distortion, E>> {
        fn values<const N: usize, E>(
            names: [&str; N],
            get: &mut impl FnMut(&str) -> Result<f64, E>,
        ) -> Result<[f64; N], E> {
            let mut v = [0.0; N];
            for (slot, name) in v.iter_mut().zip(names) {
                *slot = get(name)?;
            }
            Ok(v)
        }
        Some(match model {
            "brown" => {
                values(Brown::NAMES, &mut get).map(|v| Distortion::Brown(Brown::from_values(v)))
            }
            "opencv" => {
                values(OpenCv::NAMES, &mut get).map(|v| Distortion::OpenCv(OpenCv::from_values(v)))
            }
            "owen" => values(Owen::NAMES, &mut get).map(|v| Distortion::Owen(Owen::from_values(v))),
            _ => return None,
        })
    }

    /// The coefficients with their names.
    pub fn coefficients(&self) -> Vec<(&'static str, f64)> {
        match self {
            Distortion::Brown(m) => m.coefficients(),
            Distortion::OpenCv(m) => m.coefficients(),
            Distortion::Owen(m) => m.coefficients(),
        }
    }

    /// The distorted normalised point of the undistorted normalised point `p`.
    pub fn distort(&self, p: [f64; 2]) -> [f64; 2] {
        match self {
            Distortion::Brown(m) => m.distort(p),
            Distortion::OpenCv(m) => m.distort(p),
            Distortion::Owen(m) => m.distort(p),
        }
    }

    /// The Jacobian `∂(x_d, y_d)/∂(x, y)` at `p`, rows `[∂x_d/∂x, ∂x_d/∂y]`, `[∂y_d/∂x, ∂y_d/∂y]`.
    pub fn jacobian(&self, p: [f64; 2]) -> [[f64; 2]; 2] {
        match self {
            Distortion::Brown(m) => m.jacobian(p),
            Distortion::OpenCv(m) => m.jacobian(p),
            Distortion::Owen(m) => m.jacobian(p),
        }
    }

    /// The undistorted normalised point whose distortion is `target`, by Newton's method from
    /// `target` itself (step halved while it does not reduce the residual); `None` when no
    /// point within [`INVERSE_TOLERANCE`] is found (the map folds or the solve diverges).
    pub fn undistort(&self, target: [f64; 2]) -> Option<[f64; 2]> {
        let (p, residual) = self.newton(target);
        (residual <= INVERSE_TOLERANCE).then_some(p)
    }

    /// Newton's iterate for `target` and its residual `|distort(p) − target|` (the best found
    /// even when it fails to converge).
    pub fn newton(&self, target: [f64; 2]) -> ([f64; 2], f64) {
        let residual_at = |p: [f64; 2]| {
            let d = self.distort(p);
            [d[0] - target[0], d[1] - target[1]]
        };
        let norm = |r: [f64; 2]| r[0].hypot(r[1]);
        let mut p = target;
        let mut r = residual_at(p);
        let mut size = norm(r);
        for _ in 0..MAX_NEWTON_STEPS {
            if size <= NEWTON_STOP || !size.is_finite() {
                break;
            }
            let [[a, b], [c, d]] = self.jacobian(p);
            let det = a * d - b * c;
            if !(det.is_finite() && det != 0.0) {
                break;
            }
            let step = [(d * r[0] - b * r[1]) / det, (a * r[1] - c * r[0]) / det];
            let mut scale = 1.0;
            let mut improved = false;
            for _ in 0..30 {
                let q = [p[0] - scale * step[0], p[1] - scale * step[1]];
                let rq = residual_at(q);
                let sq = norm(rq);
                if sq < size {
                    (p, r, size) = (q, rq, sq);
                    improved = true;
                    break;
                }
                scale *= 0.5;
            }
            if !improved {
                break;
            }
        }
        (
            p,
            if size.is_finite() {
                size
            } else {
                f64::INFINITY
            },
        )
    }
}

/// A camera's intrinsics and distortion: what takes an undistorted normalised point to pixels.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Lens {
    /// Focal length along `u`, pixels.
    pub fx: f64,
    /// Focal length along `v`, pixels.
    pub fy: f64,
    /// The skew term of the intrinsic matrix (pixels of `u` per unit of `y_d`).
    pub skew: f64,
    /// The principal point `(c_x, c_y)`, pixels (docs/conventions.md §2 coordinates).
    pub principal_point: [f64; 2],
    /// The distortion model.
    pub distortion: Distortion,
}

/// Why a lens cannot image a frame: the pixel where it fails and how.
#[derive(Clone, Debug, PartialEq)]
pub struct NotInvertible {
    /// The image point `(u, v)`.
    pub pixel: [f64; 2],
    /// What went wrong there.
    pub problem: String,
}

impl Lens {
    /// The distorted normalised point of pixel `(u, v)` (the intrinsic matrix inverted).
    pub fn pixel_to_distorted(&self, [u, v]: [f64; 2]) -> [f64; 2] {
        let yd = (v - self.principal_point[1]) / self.fy;
        let xd = (u - self.principal_point[0] - self.skew * yd) / self.fx;
        [xd, yd]
    }

    /// The pixel of the distorted normalised point `[x_d, y_d]`.
    pub fn distorted_to_pixel(&self, [xd, yd]: [f64; 2]) -> [f64; 2] {
        [
            self.fx * xd + self.skew * yd + self.principal_point[0],
            self.fy * yd + self.principal_point[1],
        ]
    }

    /// The pixel of the undistorted normalised point `p`: the full forward model.
    pub fn project_normalised(&self, p: [f64; 2]) -> [f64; 2] {
        self.distorted_to_pixel(self.distortion.distort(p))
    }

    /// The pixel a pinhole with the same intrinsics (no distortion) images `p` at.
    pub fn pinhole_pixel(&self, p: [f64; 2]) -> [f64; 2] {
        self.distorted_to_pixel(p)
    }

    /// The undistorted normalised point imaged at pixel `(u, v)`, if the inverse converges.
    pub fn undistort_pixel(&self, pixel: [f64; 2]) -> Option<[f64; 2]> {
        self.distortion.undistort(self.pixel_to_distorted(pixel))
    }

    /// The pixel where a pinhole with the same intrinsics would image what this lens images
    /// at `pixel`: an estimate moved from the distorted image to the pinhole one.
    pub fn undistorted_pixel(&self, pixel: [f64; 2]) -> Option<[f64; 2]> {
        self.undistort_pixel(pixel).map(|p| self.pinhole_pixel(p))
    }

    /// Checks that the lens images a `width`×`height` frame one-to-one: at every pixel corner
    /// (every `step`-th on frames wider than 2048 px, and the last row and column) the inverse
    /// converges and the forward map's Jacobian determinant is positive (it does not fold).
    pub fn check_invertible(&self, width: u32, height: u32) -> Result<(), NotInvertible> {
        let axis = |n: u32| -> Vec<f64> {
            let step = n.div_ceil(2048).max(1);
            let mut v: Vec<f64> = (0..=n).step_by(step as usize).map(f64::from).collect();
            if v.last() != Some(&f64::from(n)) {
                v.push(f64::from(n));
            }
            v
        };
        let (us, vs) = (axis(width), axis(height));
        for &v in &vs {
            for &u in &us {
                let pixel = [u, v];
                let target = self.pixel_to_distorted(pixel);
                let (p, residual) = self.distortion.newton(target);
                if residual > INVERSE_TOLERANCE {
                    return Err(NotInvertible {
                        pixel,
                        problem: format!(
                            "the inverse model does not converge (residual {residual:.3e} in normalised coordinates)"
                        ),
                    });
                }
                let [[a, b], [c, d]] = self.distortion.jacobian(p);
                let det = a * d - b * c;
                if det.is_nan() || det <= 0.0 {
                    return Err(NotInvertible {
                        pixel,
                        problem: format!(
                            "the distortion folds the image (Jacobian determinant {det:.3e} ≤ 0)"
                        ),
                    });
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
