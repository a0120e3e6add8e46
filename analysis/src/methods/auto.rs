//! `auto` and `auto-all`: the method a [`Selector`] chooses for the image from its shape
//! features ([`ShapeFeatures`]), run on it. The estimate is that method's, unchanged: `auto`'s
//! CEE on an image is the CEE of the method it chose there.
//!
//! The two names differ only in a study, which trains `auto` over the paper's four methods and
//! `auto-all` over every method it runs (docs/guide/study.md, "Method selection"); given a
//! selector file (`analyze --selector FILE`), both choose among the file's candidates.

use super::{Context, Estimate, Method, by_name};
use crate::error::Refusal;
use crate::image_io::Image;
use crate::selection::{Choice, Selector, ShapeFeatures};

/// The selected method.
#[derive(Debug, Clone, Copy)]
pub struct Auto {
    name: &'static str,
}

impl Auto {
    /// `auto` or `auto-all`.
    pub fn new(name: &'static str) -> Self {
        Auto { name }
    }

    /// What `selector` chooses for `image`, or why it cannot (the image's body is not found).
    pub fn choose(image: &Image, selector: &Selector) -> Result<Choice, Refusal> {
        Ok(selector.choose(&ShapeFeatures::of(image)?))
    }
}

impl Method for Auto {
    fn name(&self) -> &'static str {
        self.name
    }

    fn estimate(&self, image: &Image, ctx: &Context) -> Result<Estimate, Refusal> {
        // The image's own refusals (blank, NaN pixels, touching the border) come first.
        let features = ShapeFeatures::of(image)?;
        let selector = ctx.selector.as_ref().ok_or(Refusal::NoSelector)?;
        let choice = selector.choose(&features);
        // A loaded selector names only methods of the registry (checked when it is read).
        let method =
            by_name(&choice.method, &super::Options::default()).map_err(|_| Refusal::NoSelector)?;
        method.estimate(image, ctx)
    }
}
