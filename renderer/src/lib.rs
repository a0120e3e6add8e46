//! shapecube's renderer: a physically based Monte Carlo path tracer for small-body
//! optical-navigation images.
//!
//! A scene file ([`scene`]) describes a camera, a directional Sun and one body (a mesh or an
//! analytic shape, [`geometry`]) with a reflectance model ([`brdf`]). The [`integrator`] turns it
//! into a radiance image, the [`sensor`] model into digital numbers, and [`image_out`] writes
//! both with the ground-truth sidecar. Conventions are those of the project's `CONVENTIONS.md`.

pub mod cube;
pub mod error;
pub mod geometry;
pub mod output;

pub use error::{RenderError, Result};
