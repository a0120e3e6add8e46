//! Image analysis for small-body optical navigation: reading rendered images and their
//! ground-truth sidecars, the centroiding methods (CoB, IWC, CLS, EF), the centre-of-mass
//! error (CEE), image-versus-reference comparison, and the study harness.
//!
//! Positions follow `CONVENTIONS.md` §1 (pixel centres at `i + 0.5`); results follow §6.

pub mod compare;
pub mod error;
pub mod image_io;

pub use error::{AnalysisError, Result};
pub use image_io::{Image, read_image};
