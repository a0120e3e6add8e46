//! The cube's record schema: one [`ModelRecord`] per model (written as `l-r-c.json` beside
//! the OBJ, and listed in `cube.json`), its [`Quality`] figures, and the [`CubeReport`] that
//! `cube.json` holds with its aggregate [`Summary`].
//!
//! Quality figures of a morph `S_w = w·S1 ⊕ (1 − w)·S2` (volumes `V` in the parents' common
//! normalised frame, before re-normalisation):
//! - volume change `V(S_w) / (w·V(S1) + (1 − w)·V(S2)) − 1`;
//! - projection volume error `V(P(S1 → S2)) / V(S2) − 1`, `P` the projection of S1 onto S2;
//! - Hausdorff distances `max(h(S_w, Sᵢ), h(Sᵢ, S_w)) / R`, `h(A, B) = max over vertices a of A
//!   of the distance from a to the surface B`, `R` the normalisation radius.

use serde::{Deserialize, Serialize};

use super::morph::MorphStats;
use super::spec::Coord;
use renderer::geometry::measures::ShapeMeasures;

/// What a record describes: a base model or a morphed intermediate (`"base"` / `"morph"` in
/// the JSON).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RecordKind {
    /// A base model, loaded (or generated) and normalised.
    Base,
    /// An intermediate, morphed from two bases.
    Morph,
}

impl RecordKind {
    /// `base` or `morph`, as in `cube.json` and the study's tables.
    pub fn name(self) -> &'static str {
        match self {
            RecordKind::Base => "base",
            RecordKind::Morph => "morph",
        }
    }
}

/// The parents of a morphed model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Parents {
    /// S1 (topology donor) name and coordinate.
    pub s1: String,
    /// S1's coordinate.
    pub s1_coords: Coord,
    /// S2 name.
    pub s2: String,
    /// S2's coordinate.
    pub s2_coords: Coord,
    /// Weight on S1.
    pub w: f64,
}

/// Quality figures of one model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quality {
    /// Every edge shared by exactly two faces.
    pub closed: bool,
    /// Edges with one face.
    pub boundary_edges: usize,
    /// Edges with more than two faces.
    pub non_manifold_edges: usize,
    /// The signed volume (normalised) is positive.
    pub volume_positive: bool,
    /// Morphs: volume in the parents' common normalised frame, before re-normalisation.
    pub volume_common_frame: Option<f64>,
    /// Morphs: `w·V(S1) + (1 − w)·V(S2)` in the common frame.
    pub volume_interpolated: Option<f64>,
    /// Morphs: `volume_common_frame / volume_interpolated − 1`. Not an error: interpolating
    /// radii linearly gives less volume than interpolating volumes (`r³` is convex), so this
    /// is negative, the more so the more the parents differ.
    pub volume_change: Option<f64>,
    /// Morphs: `V(projection of S1 onto S2) / V(S2) − 1`, the accuracy of the projection
    /// (overhangs of S2 bridged by the radial projection make it negative).
    pub projection_volume_error: Option<f64>,
    /// Morphs: symmetric vertex-sampled Hausdorff distance to S1 (common frame, in units of the
    /// normalisation radius).
    pub hausdorff_s1: Option<f64>,
    /// Morphs: the same to S2.
    pub hausdorff_s2: Option<f64>,
    /// Morphs: what the operator reported (radial misses, relaxed faces, flipped faces).
    pub morph: Option<MorphStats>,
    /// Bases: faces dropped as degenerate when loading.
    pub degenerate_faces_dropped: usize,
}

/// The record of one model (an element of `cube.json`, and `l-r-c.json` beside the OBJ).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelRecord {
    /// `(layer, row, column)`.
    pub coords: Coord,
    /// File stem `l-r-c`.
    pub stem: String,
    /// Human-readable name; analogs end in "(analog)", stand-ins say so.
    pub name: String,
    /// Built from built-in analog shapes (not real shape models).
    pub analog: bool,
    /// Base or morph.
    pub kind: RecordKind,
    /// Bases: the source file (or `analog:<key>`) and, for analogs, the dimension source.
    pub source: Option<String>,
    /// Bases: the body the file really shows when it stands in for another.
    pub stand_in: Option<String>,
    /// Morphs: the parents and the weight.
    pub parents: Option<Parents>,
    /// Vertex count.
    pub vertices: usize,
    /// Face count.
    pub faces: usize,
    /// Volume of the normalised model.
    pub volume: f64,
    /// Principal moments of the normalised model (unit density), ascending.
    pub principal_moments: [f64; 3],
    /// Shape measures (elongation, irregularity; see [`renderer::geometry::measures`]).
    pub measures: ShapeMeasures,
    /// Quality figures.
    pub quality: Quality,
    /// Bases: volume of the source model in its own units (km³ for real models).
    pub source_volume: Option<f64>,
    /// Bases: source units per normalised unit (the bounding radius of the source model).
    pub source_units_per_unit: Option<f64>,
    /// Bases: the source model's volume centroid in its own frame.
    pub source_centroid: Option<[f64; 3]>,
    /// The OBJ file name.
    pub obj: String,
    /// Its size in bytes (checked when resuming).
    pub obj_bytes: u64,
    /// Hash of everything the model depends on (checked when resuming).
    pub recipe_hash: String,
    /// Seconds spent building it.
    pub seconds: f64,
}

/// Aggregate quality figures of a cube.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Number of models.
    pub models: usize,
    /// Base models.
    pub bases: usize,
    /// Intermediates.
    pub morphs: usize,
    /// Built from analogs.
    pub analog: bool,
    /// Models that are not closed (stems).
    pub not_closed: Vec<String>,
    /// Models whose volume is not positive (stems).
    pub nonpositive_volume: Vec<String>,
    /// Smallest and largest `volume_change` over the morphs.
    pub volume_change_range: [f64; 2],
    /// Smallest and largest `projection_volume_error` over the morphs.
    pub projection_volume_error_range: [f64; 2],
    /// Smallest and largest Hausdorff distance to S1 over the morphs.
    pub hausdorff_s1_range: [f64; 2],
    /// Smallest and largest Hausdorff distance to S2 over the morphs.
    pub hausdorff_s2_range: [f64; 2],
    /// Faces relaxed, summed over the morphs.
    pub relaxed_faces: usize,
    /// Morphs in which some faces were relaxed.
    pub models_with_relaxed_faces: usize,
    /// Faces still stretched after relaxation, summed.
    pub stretched_after: usize,
    /// Radial misses (nearest-point fallbacks), summed.
    pub radial_misses: usize,
    /// Faces whose normal turned against S1's, summed.
    pub flipped_faces: usize,
}

/// What [`build_cube`](super::build::build_cube) did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CubeReport {
    /// The cube's name.
    pub name: String,
    /// The shapes directory, or `None` for analogs.
    pub shapes_dir: Option<String>,
    /// Models built in this run.
    pub built: usize,
    /// Models found up to date and kept.
    pub reused: usize,
    /// Wall-clock seconds of this run.
    pub seconds: f64,
    /// Fingerprint of what the contact sheet shows (models and tile size), if one was written;
    /// a resumed run with nothing to build keeps a sheet with the same fingerprint.
    pub contact_sheet_hash: Option<String>,
    /// Aggregate quality.
    pub summary: Summary,
    /// Every model, in plan order (bases first).
    pub models: Vec<ModelRecord>,
}

fn range(values: impl Iterator<Item = f64>) -> [f64; 2] {
    values.fold([f64::NAN, f64::NAN], |[lo, hi], v| [lo.min(v), hi.max(v)])
}

/// Summarises the records.
pub fn summarise(records: &[ModelRecord], analog: bool) -> Summary {
    let morphs: Vec<&ModelRecord> = records
        .iter()
        .filter(|r| r.kind == RecordKind::Morph)
        .collect();
    let stats: Vec<MorphStats> = morphs.iter().filter_map(|r| r.quality.morph).collect();
    Summary {
        models: records.len(),
        bases: records.len() - morphs.len(),
        morphs: morphs.len(),
        analog,
        not_closed: records
            .iter()
            .filter(|r| !r.quality.closed)
            .map(|r| r.stem.clone())
            .collect(),
        nonpositive_volume: records
            .iter()
            .filter(|r| !r.quality.volume_positive)
            .map(|r| r.stem.clone())
            .collect(),
        volume_change_range: range(morphs.iter().filter_map(|r| r.quality.volume_change)),
        projection_volume_error_range: range(
            morphs
                .iter()
                .filter_map(|r| r.quality.projection_volume_error),
        ),
        hausdorff_s1_range: range(morphs.iter().filter_map(|r| r.quality.hausdorff_s1)),
        hausdorff_s2_range: range(morphs.iter().filter_map(|r| r.quality.hausdorff_s2)),
        relaxed_faces: stats.iter().map(|s| s.relaxed_faces).sum(),
        models_with_relaxed_faces: stats.iter().filter(|s| s.relaxed_faces > 0).count(),
        stretched_after: stats.iter().map(|s| s.stretched_after).sum(),
        radial_misses: stats.iter().map(|s| s.radial_misses).sum(),
        flipped_faces: stats.iter().map(|s| s.flipped_faces).sum(),
    }
}
