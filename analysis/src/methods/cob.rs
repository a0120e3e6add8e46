//! CoB, centre of brightness: `u = Σ I·x / Σ I`, `v = Σ I·y / Σ I` over pixel centres.

use super::{Context, Estimate, Method};
use crate::error::{AnalysisError, Result};
use crate::image_io::Image;
use crate::segment::detect;

/// Centre of brightness, optionally above a background threshold.
#[derive(Debug, Clone, Copy, Default)]
pub struct Cob {
    background: Option<f32>,
}

impl Cob {
    /// `background`: subtracted from every pixel (negative results count as 0); none by default.
    pub fn new(background: Option<f32>) -> Self {
        Self { background }
    }
}

impl Method for Cob {
    fn name(&self) -> &'static str {
        "cob"
    }

    fn estimate(&self, image: &Image, _ctx: &Context) -> Result<Estimate> {
        weighted_centroid(image, self.background, 1)
    }
}

/// The centroid of `image` with weights `max(0, I − background)^power` over pixel centres, after
/// the checks every method makes (blank, saturated, touching the border).
pub(crate) fn weighted_centroid(
    image: &Image,
    background: Option<f32>,
    power: i32,
) -> Result<Estimate> {
    detect(image)?;
    let bg = background.unwrap_or(0.0) as f64;
    let (mut sw, mut sx, mut sy) = (0.0f64, 0.0f64, 0.0f64);
    for j in 0..image.height {
        let (mut rw, mut rx) = (0.0f64, 0.0f64);
        for (i, &x) in image.row(j).iter().enumerate() {
            let w = (x as f64 - bg).max(0.0).powi(power);
            rw += w;
            rx += w * (i as f64 + 0.5);
        }
        sw += rw;
        sx += rx;
        sy += rw * (j as f64 + 0.5);
    }
    if sw.is_nan() || sw <= 0.0 {
        return Err(AnalysisError::Blank);
    }
    Ok(Estimate {
        u: sx / sw,
        v: sy / sw,
        radius_px: None,
    })
}
