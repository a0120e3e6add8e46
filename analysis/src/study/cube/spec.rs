//! The cube specification (the `[cube]` of a study spec, e.g. `scenes/studies/paper.toml`): base models with their coordinates and files,
//! the lines along which intermediates are made, the weights, and the normalisation, morphing,
//! detail and contact-sheet settings. Unknown keys are errors, so a typo never passes silently.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::layout::{ModelPlan, expand};
use super::morph::{MorphOptions, Projection};
use renderer::RenderError;
use renderer::geometry::detail::DetailSpec;

use crate::error::{AnalysisError, Result};

pub use super::layout::{Coord, LineSpec};

/// The whole cube specification.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CubeSpec {
    /// A name for the cube (recorded in `cube.json`).
    pub name: String,
    /// Seed of everything random (analog shapes, surface detail).
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Weights of the first end of each line for the intermediates, e.g. `[0.75, 0.5, 0.25]`.
    pub weights: Vec<f64>,
    /// How every model is normalised.
    #[serde(default)]
    pub normalisation: NormalisationSpec,
    /// The morphing operator's settings.
    #[serde(default)]
    pub morph: MorphSpec,
    /// Optional surface detail added to every base model.
    #[serde(default)]
    pub detail: DetailSpec,
    /// The contact sheet.
    #[serde(default)]
    pub contact_sheet: SheetSpec,
    /// The base models.
    pub bases: Vec<BaseSpec>,
    /// The lines between bases along which intermediates are made.
    pub lines: Vec<LineSpec>,
}

fn default_seed() -> u64 {
    1
}

/// Normalisation settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NormalisationSpec {
    /// Largest distance of a vertex from the centre of mass after scaling.
    #[serde(default = "one")]
    pub radius: f64,
    /// Rotate the principal axes of inertia onto x (longest), y, z (shortest).
    #[serde(default = "yes")]
    pub align_principal_axes: bool,
}

fn one() -> f64 {
    1.0
}
fn yes() -> bool {
    true
}

impl Default for NormalisationSpec {
    fn default() -> Self {
        NormalisationSpec {
            radius: 1.0,
            align_principal_axes: true,
        }
    }
}

/// Morphing settings: the operator's options plus the refinement of S1.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MorphSpec {
    /// `radial` (outermost hit along the ray from the centre of mass) or `nearest`.
    #[serde(default)]
    pub projection: Projection,
    /// S1 is refined by midpoint subdivision to about this many faces before projection
    /// (between half and twice of it), so that it can carry S2's detail. 0: no refinement.
    #[serde(default = "default_refine")]
    pub refine_faces: usize,
    /// See [`MorphOptions::stretch_limit`].
    #[serde(default = "default_stretch")]
    pub stretch_limit: f64,
    /// See [`MorphOptions::relax_iterations`].
    #[serde(default = "default_iters")]
    pub relax_iterations: u32,
    /// See [`MorphOptions::relax_rings`].
    #[serde(default = "default_rings")]
    pub relax_rings: u32,
}

fn default_refine() -> usize {
    40_000
}
fn default_stretch() -> f64 {
    MorphOptions::default().stretch_limit
}
fn default_iters() -> u32 {
    MorphOptions::default().relax_iterations
}
fn default_rings() -> u32 {
    MorphOptions::default().relax_rings
}

impl Default for MorphSpec {
    fn default() -> Self {
        MorphSpec {
            projection: Projection::Radial,
            refine_faces: default_refine(),
            stretch_limit: default_stretch(),
            relax_iterations: default_iters(),
            relax_rings: default_rings(),
        }
    }
}

impl MorphSpec {
    /// The operator's options.
    pub fn options(&self) -> MorphOptions {
        MorphOptions {
            projection: self.projection,
            stretch_limit: self.stretch_limit,
            relax_iterations: self.relax_iterations,
            relax_rings: self.relax_rings,
        }
    }
}

/// Contact-sheet settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SheetSpec {
    /// Write `contact_sheet.png`.
    #[serde(default = "yes")]
    pub enabled: bool,
    /// Size of one view in pixels (three views per model).
    #[serde(default = "default_tile")]
    pub tile_px: u32,
    /// Models per row of the sheet.
    #[serde(default = "default_columns")]
    pub columns: u32,
}

fn default_columns() -> u32 {
    9
}

fn default_tile() -> u32 {
    96
}

impl Default for SheetSpec {
    fn default() -> Self {
        SheetSpec {
            enabled: true,
            tile_px: default_tile(),
            columns: default_columns(),
        }
    }
}

/// One base model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BaseSpec {
    /// The body the cube position stands for, e.g. `"Parthenope"`.
    pub name: String,
    /// Its cube coordinate.
    pub coords: Coord,
    /// Its OBJ file, relative to the shapes directory.
    pub file: String,
    /// When the file shows another body (no model of `name` available), that body's name,
    /// e.g. `"Hebe"`; reports then say "Hebe (stand-in for Parthenope)".
    #[serde(default)]
    pub stand_in: Option<String>,
    /// Key of the built-in analog used without a shapes directory (default: `name` in lower
    /// case).
    #[serde(default)]
    pub analog: Option<String>,
}

impl BaseSpec {
    /// The name reports use for a real model: the stand-in named as such.
    pub fn display_name(&self) -> String {
        match &self.stand_in {
            Some(s) => format!("{s} (stand-in for {})", self.name),
            None => self.name.clone(),
        }
    }

    /// The built-in analog's key.
    pub fn analog_key(&self) -> String {
        self.analog
            .clone()
            .unwrap_or_else(|| self.name.to_lowercase())
    }
}

impl CubeSpec {
    /// Reads and parses a cube spec; errors name the file and the key.
    pub fn load(path: &Path) -> Result<CubeSpec> {
        let text = std::fs::read_to_string(path).map_err(|e| RenderError::io(path, e))?;
        Self::parse(&text, path)
    }

    /// Parses a cube spec from TOML text; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<CubeSpec> {
        let spec: CubeSpec = toml::from_str(text).map_err(|e| AnalysisError::SpecSyntax {
            path: PathBuf::from(path),
            message: e.to_string(),
        })?;
        spec.validate(path)?;
        Ok(spec)
    }

    /// Checks the cube embedded as `[cube]` in the study spec at `path` (keys read `cube.…`).
    pub fn check(&self, path: &Path) -> Result<()> {
        self.validate(path).map_err(|e| match e {
            AnalysisError::Spec { path, key, message } => AnalysisError::Spec {
                path,
                key: format!("cube.{key}"),
                message,
            },
            other => other,
        })
    }

    fn validate(&self, path: &Path) -> Result<()> {
        let bad = |key: &str, message: String| {
            Err(AnalysisError::Spec {
                path: path.to_path_buf(),
                key: key.to_string(),
                message,
            })
        };
        if self.weights.is_empty() {
            return bad("weights", "at least one weight is needed".into());
        }
        if let Some(w) = self.weights.iter().find(|w| !(**w > 0.0 && **w < 1.0)) {
            return bad("weights", format!("{w} is not strictly between 0 and 1"));
        }
        if !(self.normalisation.radius > 0.0 && self.normalisation.radius.is_finite()) {
            return bad("normalisation.radius", "must be positive".into());
        }
        if self.morph.stretch_limit.is_nan() || self.morph.stretch_limit < 0.0 {
            return bad("morph.stretch_limit", "must be ≥ 0 (0 disables)".into());
        }
        if self.contact_sheet.tile_px < 16 || self.contact_sheet.tile_px > 1024 {
            return bad("contact_sheet.tile_px", "must be within 16..=1024".into());
        }
        if self.contact_sheet.columns == 0 || self.contact_sheet.columns > 100 {
            return bad("contact_sheet.columns", "must be within 1..=100".into());
        }
        if self.bases.is_empty() {
            return bad("bases", "no base models".into());
        }
        for (i, b) in self.bases.iter().enumerate() {
            if b.coords.iter().any(|&c| !(1..=9).contains(&c)) {
                return bad(
                    &format!("bases[{i}].coords"),
                    format!("{:?}: each coordinate must be within 1..=9", b.coords),
                );
            }
            if b.file.trim().is_empty() {
                return bad(&format!("bases[{i}].file"), "empty file name".into());
            }
        }
        self.detail.validate(path)?;
        // The layout itself (duplicate coordinates, line ends) is checked by `plan`.
        plan(self).map_err(|message| AnalysisError::Spec {
            path: path.to_path_buf(),
            key: "lines".into(),
            message,
        })?;
        Ok(())
    }
}

/// Expands the spec into the list of models (bases first, then intermediates line by line;
/// see [`expand`] for the checks).
pub fn plan(spec: &CubeSpec) -> std::result::Result<Vec<ModelPlan>, String> {
    let bases: Vec<Coord> = spec.bases.iter().map(|b| b.coords).collect();
    expand(&bases, &spec.lines, &spec.weights)
}
