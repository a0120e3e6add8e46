//! The f32 image and its files, from the renderer's format layer ([`renderer::format::image`]):
//! re-exported so the analysis reads images through the same code the renderer writes them with.

pub use renderer::format::image::{Centroid, Image, centre_of_brightness, read_exr, read_image};
