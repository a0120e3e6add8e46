//! `auto` and `auto-all`: the method a [`Selector`](crate::selection::Selector) chooses for the
//! image from its shape features ([`ShapeFeatures`]), run on it. The estimate is that method's,
//! unchanged: `auto`'s CEE on an image is the CEE of the method it chose there.
//!
//! The two names differ only in a study, which trains `auto` over the paper's four methods and
//! `auto-all` over every method it runs (docs/guide/study.md, "Method selection"); given a
//! selector file (`analyze --selector FILE`), both choose among the file's candidates.

use super::{Context, Estimate, Method, by_name};
use crate::error::Refusal;
use crate::image_io::Image;
use crate::selection::{Choice, ShapeFeatures};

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

    /// The choice the context's selector makes for `image` (`None` when it makes none: the
    /// image's body is not found, or there is no selector) and the chosen method's estimate.
    pub fn choose_and_estimate(
        image: &Image,
        ctx: &Context,
    ) -> (Option<Choice>, Result<Estimate, Refusal>) {
        // The image's own refusals (blank, NaN pixels, touching the border) come first.
        let features = match ShapeFeatures::of(image) {
            Ok(f) => f,
            Err(r) => return (None, Err(r)),
        };
        let Some(selector) = ctx.selector.as_ref() else {
            return (None, Err(Refusal::NoSelector));
        };
        let choice = selector.choose(&features);
        // A loaded selector names only methods of the registry (checked when it is read).
        let estimate = by_name(&choice.method, &super::Options::default())
            .map_err(|_| Refusal::NoSelector)
            .and_then(|method| method.estimate(image, ctx));
        (Some(choice), estimate)
    }
}

impl Method for Auto {
    fn name(&self) -> &'static str {
        self.name
    }

    fn estimate(&self, image: &Image, ctx: &Context) -> Result<Estimate, Refusal> {
        Self::choose_and_estimate(image, ctx).1
    }
}
