//! IWC, intensity-weighted centroiding: the centre of brightness with weights
//! `max(0, I − b)²`; the background `b` as for CoB ([`super::cob::Background`]: measured over
//! the body by default, `iwc-raw` for the raw frame).

use super::cob::{Background, weighted_centroid};
use super::{Context, Estimate, Method};
use crate::error::Refusal;
use crate::image_io::Image;

/// Intensity-weighted centroid.
#[derive(Debug, Clone, Copy, Default)]
pub struct Iwc {
    background: Background,
}

impl Iwc {
    /// `background`: a fixed level subtracted from every pixel (negative results count as 0),
    /// `None` to measure it from the image and weight the body's pixels only (the default,
    /// `iwc`), or [`Background::Raw`] to weight `I²` over the whole frame (`iwc-raw`).
    pub fn new(background: impl Into<Background>) -> Self {
        Self {
            background: background.into(),
        }
    }
}

impl Method for Iwc {
    fn name(&self) -> &'static str {
        match self.background {
            Background::Raw => "iwc-raw",
            _ => "iwc",
        }
    }

    fn estimate(&self, image: &Image, _ctx: &Context) -> Result<Estimate, Refusal> {
        weighted_centroid(image, self.background, 2)
    }
}
