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
        Self::choose_and_estimate_with(image, ctx, |_| None)
    }

    /// [`Auto::choose_and_estimate`], taking the chosen method's estimate from `known(name)`
    /// where the caller has it already (the same method run on the same image in the same
    /// context gives the same estimate), and running the method only where it returns `None`.
    pub fn choose_and_estimate_with(
        image: &Image,
        ctx: &Context,
        known: impl FnOnce(&str) -> Option<Result<Estimate, Refusal>>,
    ) -> (Option<Choice>, Result<Estimate, Refusal>) {
        let choice = match Self::choose(image, ctx) {
            Ok(c) => c,
            Err(r) => return (None, Err(r)),
        };
        let estimate = known(&choice.method).unwrap_or_else(|| {
            // A loaded selector names only methods of the registry (checked when it is read).
            by_name(&choice.method, &super::Options::default())
                .map_err(|_| Refusal::NoSelector)
                .and_then(|method| method.estimate(image, ctx))
        });
        (Some(choice), estimate)
    }

    /// The choice the context's selector makes for `image` from its shape features, or the
    /// image's refusal (blank, NaN pixels, touching the border), or [`Refusal::NoSelector`].
    pub fn choose(image: &Image, ctx: &Context) -> Result<Choice, Refusal> {
        // The image's own refusals (blank, NaN pixels, touching the border) come first.
        let features = ShapeFeatures::of(image)?;
        let selector = ctx.selector.as_ref().ok_or(Refusal::NoSelector)?;
        Ok(selector.choose(&features))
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
