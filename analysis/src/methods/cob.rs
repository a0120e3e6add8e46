//! CoB, centre of brightness: `u = Σ w·x / Σ w`, `v = Σ w·y / Σ w` over pixel centres, with
//! weights `w = max(0, I − b)`.
//!
//! The background `b` ([`Background`]):
//!
//! * measured (the default, `cob`): `b` is the frame's background level (median of its rim,
//!   [`crate::segment::stats`]) and only the body's pixels count ([`body_mask`](crate::segment::body_mask): the detected
//!   body grown through the pixels above `b + 3σ`). Noise clipped at zero (dark current, read
//!   noise) has a positive mean: weighting the whole frame pulls the centroid toward the frame
//!   centre (a phase-90° sphere of radius 46 px: 27.1 px from the centre of mass without noise,
//!   8.6 px with it). With a noise-free background (σ = 0) the mask is every pixel above `b`,
//!   so on a noiseless frame with a black background this is exactly the raw form.
//! * fixed (`Options::background`): a given level subtracted over the whole frame;
//! * raw (`cob-raw`, this project's variant): `b = 0` over the whole frame.

use super::{Context, Estimate, Method};
use crate::error::Refusal;
use crate::image_io::{Image, centre_of_brightness};

/// What CoB and IWC subtract before weighting.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub enum Background {
    /// The frame's measured background level, over the body's pixels only.
    #[default]
    Measured,
    /// A given level, over the whole frame.
    Fixed(f32),
    /// Nothing: the raw frame.
    Raw,
}

impl From<Option<f32>> for Background {
    /// A given level, or the measured one when `None`.
    fn from(level: Option<f32>) -> Self {
        level.map_or(Self::Measured, Self::Fixed)
    }
}

/// Centre of brightness.
#[derive(Debug, Clone, Copy, Default)]
pub struct Cob {
    background: Background,
}

impl Cob {
    /// `background`: a fixed level subtracted from every pixel (negative results count as 0),
    /// `None` to measure it from the image and weight the body's pixels only (the default,
    /// `cob`), or [`Background::Raw`] to weight `I` over the whole frame (`cob-raw`).
    pub fn new(background: impl Into<Background>) -> Self {
        Self {
            background: background.into(),
        }
    }
}

impl Method for Cob {
    fn name(&self) -> &'static str {
        match self.background {
            Background::Raw => "cob-raw",
            _ => "cob",
        }
    }

    fn estimate(&self, image: &Image, _ctx: &Context) -> Result<Estimate, Refusal> {
        weighted_centroid(image, self.background, 1)
    }
}

/// The centroid of `image` with weights `max(0, I − b)^power` over pixel centres, after the
/// checks every method makes (blank, saturated, touching the border); `b` and the pixels that
/// count as [`Background`] says.
pub(crate) fn weighted_centroid(
    image: &Image,
    background: Background,
    power: i32,
) -> Result<Estimate, Refusal> {
    let facts = super::shared::facts(image);
    let det = facts.detection()?;
    let (bg, mask) = match background {
        Background::Measured => (Some(det.stats.background as f64), Some(facts.body_mask()?)),
        Background::Fixed(t) => (Some(t as f64), None),
        Background::Raw => (None, None),
    };
    let b = bg.unwrap_or(0.0);
    let weights = image.data.iter().enumerate().map(|(k, &x)| {
        if mask.as_ref().is_some_and(|m| !m[k]) {
            0.0
        } else {
            (x as f64 - b).max(0.0).powi(power)
        }
    });
    let c = centre_of_brightness(image.width, weights);
    let (sw, [u, v]) = (c.total, c.centre);
    if sw.is_nan() || sw <= 0.0 {
        return Err(Refusal::Blank);
    }
    Ok(Estimate {
        u,
        v,
        radius_px: None,
        background: bg,
        range: None,
    })
}
