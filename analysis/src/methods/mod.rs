//! The centroiding methods. Each is one file behind the [`Method`] trait, plus one line in
//! [`REGISTRY`].
//!
//! Every method is cheap to construct, `Send + Sync`, and may be called from many threads at once
//! (CLS keeps its template spectra in a shared cache).

use crate::error::{AnalysisError, Result};
use crate::image_io::Image;
use crate::lighting::Lighting;

pub mod cls;
pub mod cob;
pub mod ef;
pub mod iwc;

/// What a method may know besides the image.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Context {
    /// Phase angle and Sun azimuth (needed by CLS; EF uses it to keep the lit limb only).
    pub lighting: Option<Lighting>,
    /// Focal length in pixels (for the range estimate).
    pub f_px: Option<f64>,
    /// The body's radius, in the scene's length unit (for the range estimate).
    pub body_radius: Option<f64>,
}

/// A method's answer for one image, in image coordinates (CONVENTIONS §1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    pub u: f64,
    pub v: f64,
    /// Apparent radius of the body in pixels (CLS, EF).
    pub radius_px: Option<f64>,
}

impl Estimate {
    /// Range from the apparent radius of a sphere of the body's radius `R` seen with focal length
    /// `f`: `R / sin(atan(R_px / f))`, which is `R · f / R_px` to first order.
    pub fn range(&self, ctx: &Context) -> Option<f64> {
        let (r_px, f, r) = (self.radius_px?, ctx.f_px?, ctx.body_radius?);
        (r_px > 0.0 && f > 0.0 && r > 0.0).then(|| r / (r_px / f).atan().sin())
    }

    /// Centre-of-mass error against the true centre `com = [u, v]`.
    pub fn cee(&self, com: [f64; 2]) -> f64 {
        (self.u - com[0]).hypot(self.v - com[1])
    }
}

/// A centroiding method.
pub trait Method: Send + Sync {
    /// The short name used on the command line and in results (`cob`, `iwc`, ...).
    fn name(&self) -> &'static str;
    /// The body's centre (and radius, where the method measures one), or the reason there is none.
    fn estimate(&self, image: &Image, ctx: &Context) -> Result<Estimate>;
}

/// Options shared by the constructors in the registry.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Options {
    /// Background threshold subtracted before CoB/IWC weighting (none by default).
    pub background: Option<f32>,
}

type Constructor = fn(&Options) -> Box<dyn Method>;

/// Every method, by name, with a one-line description.
pub const REGISTRY: &[(&str, &str, Constructor)] = &[
    ("cob", "centre of brightness (weights I)", |o| {
        Box::new(cob::Cob::new(o.background))
    }),
    ("iwc", "intensity-weighted centroid (weights I²)", |o| {
        Box::new(iwc::Iwc::new(o.background))
    }),
    (
        "cls",
        "correlation with Lambertian spheres, grey level",
        |_| Box::new(cls::Cls::new(cls::Mode::Grey)),
    ),
    (
        "cls-bin",
        "correlation with Lambertian spheres, binarised",
        |_| Box::new(cls::Cls::new(cls::Mode::Binary)),
    ),
    ("ef", "least-squares ellipse fit to the lit limb", |_| {
        Box::new(ef::Ef::default())
    }),
];

/// The methods `analyze` runs when none are named.
pub const DEFAULT_METHODS: &[&str] = &["cob", "iwc", "cls", "ef"];

/// Builds the method called `name`.
pub fn by_name(name: &str, options: &Options) -> Result<Box<dyn Method>> {
    REGISTRY
        .iter()
        .find(|(n, _, _)| *n == name)
        .map(|(_, _, make)| make(options))
        .ok_or_else(|| {
            let known: Vec<&str> = REGISTRY.iter().map(|(n, _, _)| *n).collect();
            AnalysisError::Invalid(format!(
                "unknown method {name:?} (known: {})",
                known.join(", ")
            ))
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn registry_names_match() {
        for (name, _, make) in REGISTRY {
            assert_eq!(make(&Options::default()).name(), *name);
        }
        for name in DEFAULT_METHODS {
            assert!(by_name(name, &Options::default()).is_ok());
        }
        assert!(by_name("nope", &Options::default()).is_err());
    }

    #[test]
    fn range_from_radius() {
        let e = Estimate {
            u: 0.0,
            v: 0.0,
            radius_px: Some(100.0),
        };
        let ctx = Context {
            lighting: None,
            f_px: Some(5000.0),
            body_radius: Some(2.0),
        };
        let r = e.range(&ctx).unwrap();
        assert!(
            (r - 100.0 * (1.0f64 + 0.02 * 0.02).sqrt()).abs() < 1e-9,
            "{r}"
        );
        assert!(e.range(&Context::default()).is_none());
    }
}
