//! The file formats shapecube writes and reads, in one place: the renderer writes them and the
//! analysis (and every tool) reads them through the same code.
//!
//! * [`image`]: the single-channel f32 [`Image`](image::Image), one reader and one writer per
//!   format (PNG 8/16-bit, JPEG, OpenEXR), the renderer's radiance EXR and sensor PNG/JPEG, and
//!   the centre-of-brightness sum every crate uses.
//! * [`mesh_file`]: which reader a shape-model file gets (by extension, checked by content):
//!   [`obj`], [`ply`] (ASCII and
//!   binary), Gaskell's [`icq`] and vertex/facet [`plate_table`]s.
//! * The ground-truth sidecar is the crate's `sidecar` module (docs/conventions.md §5): one schema,
//!   written by the renderer and read leniently by everyone.

pub mod icq;
pub mod image;
pub mod mesh_file;
pub mod obj;
pub mod plate_table;
pub mod ply;
