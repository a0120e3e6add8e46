//! The study harness: the shape cube ([`cube`]) and what is built on it.
//!
//! Data flows one way: cube spec → normalised and morphed models → scenes per model and view →
//! renders (through the renderer) → the centroiding methods → tables, error cubes, plots and
//! the report. Nothing here is needed to analyse a single image.

pub mod cube;
