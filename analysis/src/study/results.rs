//! Everything the tables, plots and report of a run are made from.

use super::cube::CubeReport;
use super::error_cubes::{ErrorCube, FinalCell};
use super::outcome::Timings;
use super::selection::SelectionEvaluation;
use super::spec::{RenderPlan, StudySpec};
use super::table::Row;
use super::view::View;

/// Everything the tables, plots and report are made from.
pub struct StudyResults<'a> {
    /// The spec.
    pub spec: &'a StudySpec,
    /// The render plan used (quick or full).
    pub plan: &'a RenderPlan,
    /// The cube's report (names, kinds, shape measures).
    pub cube: &'a CubeReport,
    /// The views run.
    pub views: &'a [View],
    /// The methods run, in order.
    pub methods: &'a [String],
    /// One row per model × view × method.
    pub rows: &'a [Row],
    /// Error cubes (per method: views, then the mean).
    pub cubes: &'a [ErrorCube],
    /// The final cube over the paper's methods.
    pub final_paper: &'a [FinalCell],
    /// The final cube over every method run.
    pub final_all: &'a [FinalCell],
    /// Images that failed.
    pub failures: &'a [(String, String)],
    /// The selection methods' evaluation (empty when the study runs none).
    pub selection: &'a [SelectionEvaluation],
    /// Stage times so far.
    pub timings: Timings,
    /// Whether this is a `--quick` run.
    pub quick: bool,
}
