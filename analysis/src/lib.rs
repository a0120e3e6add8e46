//! Image analysis for small-body optical navigation: reading rendered images and their
//! ground-truth sidecars, the centroiding methods (CoB, IWC, CLS, EF), the centre-of-mass
//! error (CEE), image-versus-reference comparison, and the study harness.
//!
//! Positions follow `docs/conventions.md` §1 (pixel centres at `i + 0.5`); results follow §6.

pub mod atomic_write;
pub mod compare;
pub mod contact_sheet;
pub mod csv;
pub mod ellipse;
pub mod error;
pub mod fft;
pub mod figure;
pub mod image_io;
pub mod lighting;
pub mod methods;
pub mod ncc;
pub mod overlay;
pub mod result;
pub mod segment;
pub mod selection;
pub mod sidecar;
pub mod simd;
pub mod sphere;
pub mod stats;
pub mod study;
pub mod synthetic;

pub use error::{AnalysisError, Refusal, Result};
pub use image_io::{Image, read_image};
pub use lighting::Lighting;
pub use methods::{Context, Estimate, Method};
