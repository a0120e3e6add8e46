//! shapecube's renderer: a physically based Monte Carlo path tracer for small-body
//! optical-navigation images.
//!
//! A scene file ([`scene`]) describes a camera, a directional Sun and one body (a mesh or an
//! analytic shape, [`geometry`]) with a reflectance model ([`brdf`]). The [`integrator`] turns
//! it into a radiance image, the [`sensor`] model into digital numbers, and [`render`] writes
//! both ([`format`](mod@format)) with the ground-truth [`sidecar`]. Conventions are those of the project's
//! `docs/conventions.md`; [`closed_form`] gives exact sphere images to test against.

pub mod adaptive;
pub mod brdf;
pub mod camera;
pub mod check;
pub mod closed_form;
pub mod error;
pub mod format;
pub mod geometry;
pub mod indirect_filter;
pub mod integrator;
pub mod output;
pub mod render;
pub mod sampling;
pub mod scene;
pub mod sensor;
pub mod sidecar;
pub mod threads;
pub mod world;

pub use error::{RenderError, Result};
