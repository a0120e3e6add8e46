//! The study's shape space: the shape hyper-cube.
//!
//! Fifteen base models sit at the centre and corners of layers 1, 5 and 9 of a 9×9×9 cube
//! ([`spec`], [`layout`]); intermediates are made along lines between them with the morphing
//! operator ⊕ ([`morph`](mod@morph)): `S_w = w·S1 ⊕ (1 − w)·S2`. Every model is normalised ([`normalise`](mod@normalise)):
//! centre of mass at the origin, principal axes along x (longest) / y / z (shortest), largest
//! vertex distance 1. [`build`] writes the cube to disk (one OBJ and record per model,
//! `cube.json`, a contact sheet), resumably ([`resume`]); [`records`] is the schema of what it
//! writes.
//!
//! Base models come from a shapes directory (the project's `scenes/shapes/`), or, without one,
//! from the renderer's built-in analogs ([`renderer::geometry::analogs`]: generated shapes with
//! the bodies' published dimensions, labelled as analogs everywhere). The generic mesh
//! algorithms used here (closest points, hull, subdivision, seeded surface detail, the shape
//! measures: elongation, irregularity) live in [`renderer::geometry`].

pub mod build;
pub mod layout;
pub mod morph;
pub mod normalise;
pub mod records;
pub mod resume;
pub mod sheet;
pub mod spec;

pub use build::{BuildOptions, Progress, build_cube};
pub use layout::{Coord, LineSpec, ModelKind, ModelPlan, parse_coords, standard_lines};
pub use morph::{MorphOptions, Projection, Target, morph};
pub use normalise::normalise;
pub use records::{CubeReport, ModelRecord, Parents, Quality, RecordKind, Summary, summarise};
pub use resume::RECIPE_VERSION;
pub use spec::{CubeSpec, plan};
