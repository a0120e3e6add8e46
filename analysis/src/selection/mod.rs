//! On-board method selection: classify the body's shape from the image, then pick the
//! centroiding method the final cube gives for that shape (the paper's closing proposal).
//!
//! - [`features`]: dimensionless shape features of one image (elongation, solidity, limb
//!   roughness, curvature energy, ...), each with its formula;
//! - [`selector`]: a nearest-neighbour selector trained on a study's images, saved as
//!   `selector.json`, and the method it chooses for an image.
//!
//! The `auto` method ([`crate::methods::auto`]) runs the chosen method; the study evaluates it
//! honestly, image by image, with selectors trained without the image's base models
//! ([`crate::study::selection`]).

pub mod features;
pub mod selector;

pub use features::{FEATURE_NAMES, ShapeFeatures};
pub use selector::{Choice, Example, Rule, Selector, TrainedOn};
