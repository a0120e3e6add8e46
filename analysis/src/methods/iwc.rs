//! IWC, intensity-weighted centroiding: the centre of brightness with weights `I²`.

use super::cob::weighted_centroid;
use super::{Context, Estimate, Method};
use crate::error::Result;
use crate::image_io::Image;

/// Intensity-weighted centroid, optionally above a background threshold.
#[derive(Debug, Clone, Copy, Default)]
pub struct Iwc {
    background: Option<f32>,
}

impl Iwc {
    /// `background`: subtracted from every pixel (negative results count as 0); none by default.
    pub fn new(background: Option<f32>) -> Self {
        Self { background }
    }
}

impl Method for Iwc {
    fn name(&self) -> &'static str {
        "iwc"
    }

    fn estimate(&self, image: &Image, _ctx: &Context) -> Result<Estimate> {
        weighted_centroid(image, self.background, 2)
    }
}
